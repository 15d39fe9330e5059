# expect: 21 time.adaptive
# adaptive steps control a quasi-static scene's pressure error only
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.1, 0.1]}}
  spacing: 0.005
  sets:
    bottom: {box: {min: [0, 0], max: [0.1, 0.005]}}
materials:
  soil:
    bulk_modulus: 1.0e9
    shear_modulus: 0.6e9
    solid_density: 2000
physics: {fluid: none, inertia: true}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: "1e-6*t"}}
time:
  end: 10
  step: 1
  adaptive:
    max_step: 4
