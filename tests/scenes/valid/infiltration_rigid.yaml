# Flow only (rigid skeleton): rain infiltrating an unsaturated polygonal slope with a
# circular void, Gardner retention for verification, gravity on.
ppm: 1
dimension: 2
geometry:
  domain:
    polygon: [[0, 0], [1.0, 0], [1.0, 0.6], [0, 0.3]]
    holes: [{circle: {center: [0.5, 0.2], radius: 0.05}}]
  spacing: 0.02
  sets:
    surface: {plane: {point: [0, 0.3], normal: [-0.3, 1.0], tolerance: 0.015}}
  layers: [{side: y_max, thickness: 0.04, set: rain_layer}]
materials:
  silt:
    bulk_modulus: 5.0e7
    shear_modulus: 3.0e7
    porosity: 0.35
    fluid:
      permeability: 1.0e-13
      retention: {model: gardner, alpha: 1.0e-4, residual_saturation: 0.05}
physics: {fluid: unsaturated, rigid_skeleton: true, gravity: [0, -9.81]}
initial: {suction: 2.0e4}
boundary_conditions:
  - {set: rain_layer, water_flux: "2.0e-3 * (1 - step(t - 3600))"}
time: {end: 7200, step: 60}
output: {fields: [pressure, saturation]}
