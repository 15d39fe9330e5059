# Terzaghi consolidation for ppm-study (oracles.md): a saturated column, oedometric
# (periodic in x), loaded at t = 0 by a total stress q = 1e4 Pa on its top row (force
# density -q/d), drained on the top 3 rows (p = 0), impermeable base. 40 rows of
# d = 1 cm: h = (40 - 3 + 1/2) d = 0.375 m from the base to the first drained row.
# K = 1e7, G = 6e6 (K_v = 1.8e7), phi = 0.3, K_w = 2.2e9 (M = 7.33e9), k/mu chosen for a
# consolidation coefficient c = 1 m^2/s: t_c = h^2/c = 0.140625 s. End: T_v = 0.5.
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.08, 0.4]}}
  spacing: 0.01
  horizon_ratio: 3
  periodic: [x]
  sets:
    base: {box: {min: [-1, -1], max: [1, 0.0301]}}
    top: {box: {min: [-1, 0.3899], max: [1, 1000]}}
    drain: {box: {min: [-1, 0.3699], max: [1, 1000]}}
materials:
  soil:
    model: correspondence_elastic
    bulk_modulus: 1.0e7
    shear_modulus: 6.0e6
    porosity: 0.3
    fluid: {density: 1000, viscosity: 1.0e-3, permeability: 5.569191919191919e-11,
            bulk_modulus: 2.2e9}
physics: {fluid: saturated, inertia: false}
boundary_conditions:
  - {set: base, displacement: {x: 0, y: 0}}
  - {set: top, force_density: {y: -1.0e6}}
  - {set: drain, pressure: 0}
time: {end: 0.0703125, step: 0.00703125, beta3: 1.0}
solver: {newton: {rtol: 1.0e-8}}
output: {every: 1000, fields: [displacement, pressure]}
