# expect: 7 -
# bad indentation
ppm: 1
dimension: 2
geometry:
  spacing: 0.005
    horizon_ratio: 3
