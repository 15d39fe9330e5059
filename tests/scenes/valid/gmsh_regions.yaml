# A CAD specimen from gmsh with physical groups for sets, a crack and two regions;
# drying from zero total stress.
ppm: 1
dimension: 2
geometry:
  domain: {gmsh: specimen.geo}
  spacing: 1.0e-3
  horizon_ratio: 4
  cracks: [{gmsh_physical: notch}]
  sets:
    clamp: {gmsh_physical: clamp}
    edge: {gmsh_physical: edge, minus: [clamp]}
  regions:
    - {material: stiff, gmsh_physical: inclusion}
    - {material: soft, box: {min: [0, 0], max: [0.01, 0.01]}}
materials:
  soft:
    bulk_modulus: 2.0e6
    shear_modulus: 1.0e6
    strain: neo_hookean
    porosity: 0.45
    fracture: {energy_release_rate: 2.5}
    fluid:
      permeability: 1.0e-16
      retention: {n: 1.6, air_entry: 5.0e4}
  stiff:
    bulk_modulus: 2.0e8
    shear_modulus: 1.0e8
    porosity: 0.2
    fluid: {permeability: 1.0e-18}
physics: {fluid: unsaturated, fracture_flow: true}
initial: {suction: 1.0e4, zero_total_stress: true}
boundary_conditions:
  - {set: clamp, displacement: {x: 0, y: 0}}
  - {set: edge, pressure: "-1.0e4 - 10*t"}
time: {end: 1000, step: 10, beta3: 0.5}
