# Example 4 of the paper (§4.4): non-planar drying cracks in an unsaturated
# parallelepiped, the paper's parameters in SI. Geometry in specimen.geo (README.md).
# Base run: d = 1.8 mm, m = 3.05, 20,000 points (+ the boundary layer), dt = 1 s,
# t = 3 h. Initial suction 50 kPa with zero total stress (sigma'_0 = -S(s0) s0 from
# (16)); water leaves through a fictitious layer of thickness delta on top at
# 1.5 kg/(m^3 s) (outflow: the paper gives no sign; drying needs outflow).
ppm: 1
dimension: 3
geometry:
  domain: {gmsh: specimen.geo}
  spacing: 1.8e-3
  horizon_ratio: 3.05
  sets:
    base: {gmsh_physical: base}
  layers: [{side: top, thickness: horizon, set: top_layer}]
materials:
  soil:
    model: correspondence_elastic
    bulk_modulus: 5.0e6         # K = 5e3 kPa
    shear_modulus: 2.1e6        # mu_s = 2.1e3 kPa
    stabilization: 1.0
    influence: constant
    solid_density: 2000
    porosity: 0.1
    fracture: {energy_release_rate: 0.5, rule: tensile}
    fluid:
      density: 1000
      viscosity: 1.0e-3
      permeability: 1.0e-14
      retention: {model: van_genuchten, n: 1.25, air_entry: 1.0e5}
physics: {fluid: unsaturated, fracture_flow: true, inertia: false}
initial: {suction: 5.0e4, zero_total_stress: true}
boundary_conditions:
  - {set: base, displacement: {x: 0, y: 0, z: 0}}
  - {set: top_layer, water_flux: -1.5}
time: {end: 10800, step: 1.0, beta3: 1.0}
solver: {newton: {rtol: 1.0e-6, max_iterations: 25}, linear: auto}
output:
  every: 300
  fields: [displacement, pressure, saturation, damage, dissipated_energy, broken,
           fracture_pressure, aperture]
