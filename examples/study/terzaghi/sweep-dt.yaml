# ppm-study sweep: Terzaghi pressure error at T_v = 0.5 against the time step
# (dt = 0.05, 0.025, 0.0125, 0.00625 t_c) with the default (undrained) split. Measured
# 2026-12-12: not monotone in dt on this column (series error 0.178, 0.144, 0.204, 0.066;
# against the finest run 0.51, 0.43, 0.59); sweep-dt-fixed-stress.yaml converges.
scene: scene.yaml
name: terzaghi-dt
parameters:
  time.step: [0.00703125, 0.003515625, 0.0017578125, 0.00087890625]
refine: time.step
threads: 1
error:  # against the series (spatial + temporal error) and against the finest dt (temporal)
  - {kind: terzaghi, load: 1.0e4, drained_set: drain}
  - {kind: field_finest, name: pressure_vs_finest, field: pressure, exclude_set: drain}
