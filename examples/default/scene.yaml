# Default example of `tools/ppm run`: the paper's example 1 (mode-I crack, §4.1) on a
# coarse lattice and without the fluid, so it finishes in about a minute. It runs twice
# the paper's loading time so that the crack grows on this geometry (see README).
# Plate 0.25 m x 0.5 m (x by y), pre-crack from the left edge along y = 0.25 m to
# x = 0.05 m; the top edge is pulled up at 2.35e-8 m/s (2.35e-5 mm/s), the bottom
# edge held. Material of §4.1 in SI.
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0.0, 0.0], max: [0.25, 0.5]}}
  spacing: 5.0e-3
  horizon_ratio: 3.05
  cracks:
    - {name: precrack, polyline: [[-0.001, 0.25], [0.05, 0.25]]}
  sets:
    top: {box: {min: [-1.0, 0.485], max: [1.0, 1.0]}}
    bottom: {box: {min: [-1.0, -1.0], max: [1.0, 0.015]}}
materials:
  soil:
    model: correspondence_elastic
    bulk_modulus: 13.46e9
    shear_modulus: 10.95e9
    stabilization: 1.0
    influence: constant
    solid_density: 2000
    porosity: 0.25
    fracture: {energy_release_rate: 95}
physics: {fluid: none, inertia: false}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {x: 0, y: "2.35e-8*t"}}
time: {end: 4000, step: 20}
solver: {newton: {rtol: 1.0e-6, max_iterations: 25}, linear: cholmod}
output: {every: 20, fields: [displacement, damage, dissipated_energy]}
