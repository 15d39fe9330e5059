# expect: 3 -
# a list at the top level
- ppm
- dimension
