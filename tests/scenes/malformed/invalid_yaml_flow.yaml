# expect: 6 -
# unclosed flow sequence
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.1, 0.1}}
  spacing: 0.005
