# hostile: 1000 m x 0.012 m at d = 1e-7 m: about 1.2e15 points, refused before allocation
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [1000, 0.012]}}
  spacing: 1.0e-7
  horizon_ratio: 3
  sets:
    bottom: {box: {min: [-1, -1], max: [1, 0.00202]}}
materials:
  rock: {model: correspondence_elastic, bulk_modulus: 1.0e9, shear_modulus: 0.6e9, solid_density: 2000, porosity: 0.1}
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
time: {end: 3, step: 1}
