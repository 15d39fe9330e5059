# hostile: 1 m x 1 m at d = 3e-5 m: about 1.1e9 points (the memory estimate refuses it)
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [1, 1]}}
  spacing: 3.0e-5
  horizon_ratio: 3
  sets:
    bottom: {box: {min: [-1, -1], max: [1, 0.00202]}}
materials:
  rock: {model: correspondence_elastic, bulk_modulus: 1.0e9, shear_modulus: 0.6e9, solid_density: 2000, porosity: 0.1}
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
time: {end: 3, step: 1}
