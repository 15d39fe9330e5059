# Saturated 2D column under a surface load (Terzaghi-like), drained at the top.
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.02, 0.2]}}
  spacing: 2.0e-3
  horizon: 6.0e-3
  periodic: [x]
  sets:
    top: {box: {min: [0, 0.198], max: [0.02, 0.2]}}
    base: {box: {min: [0, 0], max: [0.02, 0.002]}}
materials:
  clay:
    bulk_modulus: 1.0e7
    shear_modulus: 6.0e6
    porosity: 0.4
    solid_density: 2650
    fluid: {permeability: 1.0e-14, viscosity: 1.0e-3, stabilization: 0.5}
physics: {fluid: saturated, split: undrained}
boundary_conditions:
  - {set: base, displacement: {x: 0, y: 0}}
  - {set: top, force_density: {y: "-1.0e4 * step(t) / 2.0e-3"}, pressure: 0}
time: {end: 500, step: 5, adaptive: {max_step: 50, pressure_tolerance: 200}}
output: {every: 2}
