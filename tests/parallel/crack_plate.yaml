# A 30 x 30 mm plate with an edge crack to x = 10 mm, pulled at the top (the cracking plate
# of tests/simulation/test_threads.cpp). With 2 ranks the bisection cuts at x = 15 mm, so
# the crack grows across the partition boundary. Newton to 1e-12 so that the serial and
# distributed runs agree to round-off, whatever each linear solver's error.
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.03, 0.03]}}
  spacing: 0.001
  horizon_ratio: 3
  cracks:
    - {name: c, polyline: [[-0.001, 0.015], [0.01, 0.015]]}
  sets:
    bottom: {box: {min: [-1, -1], max: [2, 0.00101]}}
    top: {box: {min: [-1, 0.02899], max: [2, 2]}}
materials:
  rock:
    model: correspondence_elastic
    bulk_modulus: 1.0e9
    shear_modulus: 0.6e9
    solid_density: 2000
    porosity: 0.0
    fracture: {energy_release_rate: 2.0}
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {x: 0, y: "2.0e-6*t"}}
time: {end: 12, step: 1}
solver: {newton: {rtol: 1.0e-12, max_iterations: 30}}
output: {every: 3, fields: [displacement, velocity, damage, dissipated_energy, broken, stress], checkpoint_minutes: 0}
