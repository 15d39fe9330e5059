# The design §4 example in SI units: a 2D pre-notched specimen of unsaturated soil
# pulled at its top, with water flux through a fictitious layer and fracture flow.
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.1, 0.25]}}
  spacing: 2.5e-3
  horizon_ratio: 3.0
  cracks: [{name: notch, polyline: [[0, 0.125], [0.05, 0.125]]}]
  sets:
    top: {box: {min: [0, 0.2475], max: [0.1, 0.25]}}
    bottom: {box: {min: [0, 0], max: [0.1, 0.0025]}}
  layers: [{side: top, thickness: horizon, set: top_layer}]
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
    fluid:
      density: 1000
      viscosity: 1.0e-3
      permeability: 6.0e-21
      bulk_modulus: 2.2e9
      retention: {model: van_genuchten, n: 1.7844, air_entry: 18.6e6}
physics: {fluid: unsaturated, fracture_flow: true, inertia: true, gravity: [0, 0]}
initial: {effective_stress: 0.0, pore_pressure: 0.0}
boundary_conditions:
  - {set: bottom, displacement: {y: 0}}
  - {set: top, displacement: {y: "2.35e-8*t"}}
  - {set: top_layer, water_flux: -1.5}
time: {end: 2000, step: 1.0, newmark: {beta1: 0.6, beta2: 0.6}, beta3: 1.0}
solver: {newton: {rtol: 1.0e-6, max_iterations: 25}, linear: cholmod}
output: {every: 10, fields: [displacement, pressure, damage, saturation, dissipated_energy]}
