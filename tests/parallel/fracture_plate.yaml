# The saturated coupled crack of coupled_plate.yaml with fracture flow (physics.fracture_flow,
# the implicit fracture predictor, the paper's fracture force set explicitly): the
# pre-crack's 28 fracture points from the start, the crack growing across the partition cut
# at x = 15 mm (2 ranks) by t = 3 s (with the unlimited flow predictor, flow_predictor: paper,
# whose explicit flux pumps the drained edges; the default limiter breaks no bond by then).
# factorization.reuse: exact so
# that the serial flow Newton solves directly as the distributed one (with the Krylov reuse
# its GMRES forcing term leaves p_f ~4e-9 apart on this ill-conditioned fracture system).
# ppm-solve serially and under mpirun -np 2 must write the same results (run_ppm_solve.cmake).
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.03, 0.03]}}
  spacing: 0.001
  horizon_ratio: 3
  cracks:
    - {name: c, polyline: [[-0.001, 0.015], [0.0145, 0.015]]}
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
    fluid: {permeability: 1.0e-14}
    fracture: {energy_release_rate: 2.0}
physics: {fluid: saturated, fracture_flow: true, fracture_force: paper, flow_predictor: paper}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}, pressure: 0}
  - {set: top, displacement: {x: 0, y: "2.0e-6*t"}, pressure: 0}
time: {end: 3, step: 1}
solver: {newton: {rtol: 1.0e-11, max_iterations: 30}, factorization: {reuse: exact}}
output:
  every: 2
  fields: [displacement, pressure, fracture_pressure, aperture, damage, dissipated_energy, broken]
  checkpoint_minutes: 0
