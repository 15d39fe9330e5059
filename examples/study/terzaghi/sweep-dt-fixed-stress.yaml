# ppm-study sweep: as sweep-dt.yaml with the fixed-stress split (physics.split:
# fixed_stress, docs/numerics.md): mechanics and flow iterated to solver.coupling.rtol in
# every step, i.e. the fully implicit step, first order in dt.
scene: scene.yaml
name: terzaghi-dt-fixed-stress
parameters:
  time.step: [0.00703125, 0.003515625, 0.0017578125, 0.00087890625]
refine: time.step
threads: 1
set: {physics.split: fixed_stress}
error:  # against the series (spatial + temporal error) and against the finest dt (temporal)
  - {kind: terzaghi, load: 1.0e4, drained_set: drain}
  - {kind: field_finest, name: pressure_vs_finest, field: pressure, exclude_set: drain}
