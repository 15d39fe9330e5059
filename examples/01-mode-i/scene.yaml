# Example 1 of the paper (§4.1): mode-I crack in an unsaturated plate, the paper's
# parameters in SI. Geometry and the pre-crack in plate.geo (assumptions in README.md).
# Base run: d = 2.5 mm, m = 3.05 (delta = 7.6 mm), 20,000 points, dt = 1 s, t = 2000 s.
# run.sh rewrites spacing/horizon/time for --smoke and the studies (fracture_flow with
# --no-fracture-flow).
ppm: 1
dimension: 2
geometry:
  domain: {gmsh: plate.geo}
  spacing: 2.5e-3
  horizon_ratio: 3.05
  cracks: [{name: notch, gmsh_physical: notch}]
  sets:
    top: {gmsh_physical: top_grip}
    bottom: {gmsh_physical: bottom_grip}
materials:
  soil:
    model: correspondence_elastic
    bulk_modulus: 13.46e9       # K = 13.46e6 kPa
    shear_modulus: 10.95e9      # mu_s = 10.95e6 kPa
    stabilization: 1.0          # dimensionless G_s of design §6.1 (not the paper's G)
    influence: constant
    solid_density: 2000
    porosity: 0.25
    fracture: {energy_release_rate: 95, rule: tensile}
    fluid:
      density: 1000
      viscosity: 1.0e-3
      permeability: 6.0e-21
      retention: {model: van_genuchten, n: 1.7844, air_entry: 18.6e6}
physics: {fluid: unsaturated, fracture_flow: true, inertia: false}
initial: {effective_stress: 0, pore_pressure: 0}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {x: 0, y: "2.35e-8*t"}}
time: {end: 2000, step: 1.0, beta3: 1.0}
# flow_linear: the short-bond conductance preconditioner (docs/numerics.md, "Flow
# preconditioner"); in 2D the default factorizes the 2 delta flow tangent, which example 1
# at the paper's size solves 2.6x slower (the flow stage of its first 100 steps).
solver: {newton: {rtol: 1.0e-6, max_iterations: 25}, linear: auto, flow_linear: conductance}
output:
  every: 20
  fields: [displacement, pressure, saturation, damage, dissipated_energy, broken,
           fracture_pressure, aperture]
