# expect: 9 geometry.cracks[0].polyline
# 2D crack kind in a 3D scene
ppm: 1
dimension: 3
geometry:
  domain: {box: {min: [0, 0, 0], max: [0.1, 0.1, 0.1]}}
  spacing: 0.005
  cracks:
    - polyline: [[0, 0.05, 0], [0.05, 0.05, 0]]
materials:
  rock: {bulk_modulus: 1.0e9, shear_modulus: 0.6e9}
time: {end: 10, step: 1}
