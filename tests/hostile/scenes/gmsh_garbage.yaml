# hostile: a gmsh file of binary garbage (the driver creates adir.msh/ and garbage.msh next to a copy)
ppm: 1
dimension: 2
geometry:
  domain: {gmsh: garbage.msh}
  spacing: 0.002
materials:
  rock: {model: correspondence_elastic, bulk_modulus: 1.0e9, shear_modulus: 0.6e9, solid_density: 2000, porosity: 0.1}
physics: {fluid: none}
time: {end: 3, step: 1}
