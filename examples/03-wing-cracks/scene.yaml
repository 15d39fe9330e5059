# Example 3 of the paper (§4.3): wing cracks from an inclined flaw in an unsaturated
# specimen, the paper's parameters in SI. Geometry in specimen.geo (README.md).
# Base run: d = 1 mm, m = 3.05, 20,000 points, dt = 1 s, t = 3000 s. Initial suction
# 50 kPa with zero total stress: sigma'_0 = -S(s0) s0 derived from (16) (design §6.3).
# The top grip moves along the diagonal (u_x = -u_y, |u_dot| = 1.41e-5 mm/s).
# run.sh rewrites spacing/time/suction/permeability/rule (fracture_flow with
# --no-fracture-flow) for its runs.
ppm: 1
dimension: 2
geometry:
  domain: {gmsh: specimen.geo}
  spacing: 1.0e-3
  horizon_ratio: 3.05
  cracks: [{name: flaw, gmsh_physical: flaw}]
  sets:
    top: {gmsh_physical: top_grip}
    bottom: {gmsh_physical: bottom_grip}
materials:
  soil:
    model: correspondence_elastic
    bulk_modulus: 7.0e8         # K = 70e4 kPa
    shear_modulus: 1.5e8        # mu_s = 15e4 kPa
    stabilization: 1.0
    influence: constant
    solid_density: 2000
    porosity: 0.33
    fracture: {energy_release_rate: 95, rule: tensile}
    fluid:
      density: 1000
      viscosity: 1.0e-3
      permeability: 1.0e-15
      retention: {model: van_genuchten, n: 1.5, air_entry: 5.0e5}
physics: {fluid: unsaturated, fracture_flow: true, inertia: false}
initial: {suction: 5.0e4, zero_total_stress: true}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {x: "1.0e-8*t", y: "-1.0e-8*t"}}
time: {end: 3000, step: 1.0, beta3: 1.0}
# flow_linear: the short-bond conductance preconditioner (docs/numerics.md, "Flow
# preconditioner"); in 2D the default factorizes the 2 delta flow tangent, which example 1
# at the paper's size solves 2.6x slower (the flow stage of its first 100 steps).
solver: {newton: {rtol: 1.0e-6, max_iterations: 25}, linear: auto, flow_linear: conductance}
output:
  every: 50
  fields: [displacement, pressure, saturation, damage, dissipated_energy, broken,
           fracture_pressure, aperture]
