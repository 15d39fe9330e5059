# expect: 15 boundary_conditions
# boundary_conditions given as a mapping
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.1, 0.1]}}
  spacing: 0.005
  sets:
    top: {box: {min: [0, 0.095], max: [0.1, 0.1]}}
    bottom: {box: {min: [0, 0], max: [0.1, 0.005]}}
materials:
  soil:
    bulk_modulus: 1.0e9
    shear_modulus: 0.6e9
boundary_conditions: {set: top, displacement: {y: 0}}
time: {end: 10, step: 1}
