# hostile: horizon_ratio .inf
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.024, 0.012]}}
  spacing: 0.002
  horizon_ratio: .inf
  sets:
    bottom: {box: {min: [-1, -1], max: [1, 0.00202]}}
materials:
  rock: {model: correspondence_elastic, bulk_modulus: 1.0e9, shear_modulus: 0.6e9, solid_density: 2000, porosity: 0.1}
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
time: {end: 3, step: 1}
