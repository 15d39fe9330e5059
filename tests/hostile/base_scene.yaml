# The valid scene the hostile-file driver builds its base model.h5 and results.h5 from:
# a 2D plate (12 x 6 points) pulled at the top, a checkpoint every step.
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.024, 0.012]}}
  spacing: 0.002
  horizon_ratio: 3
  cracks: [{name: notch, polyline: [[-0.001, 0.006], [0.008, 0.006]]}]
  sets:
    bottom: {box: {min: [-1, -1], max: [1, 0.00202]}}
    top: {box: {min: [-1, 0.00998], max: [1, 1]}}
materials:
  rock: {model: correspondence_elastic, bulk_modulus: 1.0e9, shear_modulus: 0.6e9, solid_density: 2000, porosity: 0.1}
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {y: "1.0e-6*t"}}
time: {end: 3, step: 1}
output: {every: 1, fields: [displacement, damage, broken], checkpoint_every: 1}
