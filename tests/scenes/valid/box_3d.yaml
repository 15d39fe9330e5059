# A dry 3D block with a penny-shaped (square) pre-crack, ordinary state-based model,
# loaded in tension on z; sets built from planes, a union and a difference.
ppm: 1
dimension: 3
geometry:
  domain: {box: {min: [0, 0, 0], max: [0.05, 0.05, 0.1]}}
  spacing: 2.5e-3
  horizon_ratio: 3.05
  periodic: [x]
  cracks:
    - name: square
      polygon: [[0.015, 0.015, 0.05], [0.035, 0.015, 0.05], [0.035, 0.035, 0.05], [0.015, 0.035, 0.05]]
  sets:
    bottom: {plane: {point: [0, 0, 0], normal: [0, 0, 1], tolerance: 1.25e-3}}
    top: {plane: {point: [0, 0, 0.1], normal: [0, 0, 1]}}
    ends: {union: [bottom, top]}
    corner: {sphere: {center: [0, 0, 0], radius: 4.0e-3}}
    bottom_free: {difference: [bottom, corner]}
materials:
  rock:
    model: ordinary_elastic
    young_modulus: 30.0e9
    poisson_ratio: 0.25
    influence: gaussian
    solid_density: 2600
    fracture: {toughness: 1.0e6, calibrate_on_lattice: true, rule: paper, damage_threshold: 0.3}
boundary_conditions:
  - {set: corner, displacement: {x: 0, y: 0, z: 0}}
  - {set: bottom_free, displacement: {z: 0}}
  - set: top
    displacement: {z: "1.0e-7 * min(t, 50)"}
time: {end: 100, step: 0.5, max_cutbacks: 4, staggered: true, max_staggered: 20}
solver:
  newton: {rtol: 1.0e-8, atol: 1.0e-12, max_iterations: 30, line_search: false}
  linear: cg
  linear_rtol: 1.0e-9
  threads: 2
output: {every: 5, fields: [displacement, damage, broken, stress], checkpoint_every: 50}
