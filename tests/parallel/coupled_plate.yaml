# The cracking plate made saturated (coupled flow-deformation): refused by the distributed
# path with exit 2 naming physics.fluid.
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.03, 0.03]}}
  spacing: 0.001
  horizon_ratio: 3
  cracks:
    - {name: c, polyline: [[-0.001, 0.015], [0.01, 0.015]]}
  sets:
    bottom: {box: {min: [-1, -1], max: [2, 0.00101]}}
    top: {box: {min: [-1, 0.02899], max: [2, 2]}}
materials:
  rock:
    model: correspondence_elastic
    bulk_modulus: 1.0e9
    shear_modulus: 0.6e9
    solid_density: 2000
    porosity: 0.3
    fluid: {permeability: 1.0e-15}
    fracture: {energy_release_rate: 2.0}
physics: {fluid: saturated}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {x: 0, y: "2.0e-6*t"}}
time: {end: 12, step: 1}
solver: {newton: {rtol: 1.0e-12, max_iterations: 30}}
output: {every: 3, fields: [displacement, velocity, damage, dissipated_energy, broken], checkpoint_minutes: 0}
