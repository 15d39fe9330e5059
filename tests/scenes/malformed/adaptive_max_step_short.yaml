# expect: 21 time.adaptive.max_step
# adaptive max_step shorter than the base step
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
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {y: "-1e-6*t"}}
time:
  end: 10
  step: 1
  adaptive: {max_step: 0.5}
