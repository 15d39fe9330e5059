ppm_add_test(test_simulation SOURCES test_model_builder.cpp test_simulation.cpp
             LIBS ppm::simulation LABELS unit verification)
# Bitwise-identical runs for 1 and 2 threads (issue 9, item 2).
ppm_add_test(test_threads SOURCES test_threads.cpp LIBS ppm::simulation LABELS regression)
# Fracture flow in the time loop (issue 4, item 4).
ppm_add_test(test_fracture_flow_run SOURCES test_fracture_flow_run.cpp LIBS ppm::simulation
             LABELS unit verification)
# Fragments cut off from every support (issue 3).
ppm_add_test(test_fragments SOURCES test_fragments.cpp LIBS ppm::simulation
             LABELS unit verification)
# The limiter of the undrained predictor's step-n flux (issue 4).
ppm_add_test(test_flow_predictor SOURCES test_flow_predictor.cpp LIBS ppm::simulation
             LABELS unit verification)
# physics.storage: the conservative form balances the water, the paper's does not (issue 4).
ppm_add_test(test_storage SOURCES test_storage.cpp LIBS ppm::simulation LABELS unit verification)
# Output fields with meaning (the effective stress).
ppm_add_test(test_output_fields SOURCES test_output_fields.cpp LIBS ppm::simulation
             LABELS unit)
# Solver paths: pcg_bond against CHOLMOD on a cracked 3D block (issue 8).
ppm_add_test(test_solver_paths SOURCES test_solver_paths.cpp LIBS ppm::simulation
             LABELS unit verification)
# The zero-total-stress initial state at rest, and with a pre-cut crack (issue 4).
ppm_add_test(test_initial_state SOURCES test_initial_state.cpp LIBS ppm::simulation
             LABELS unit verification)
# physics.volume_rate: the beta3 rule is exact for an undrained step, the paper's Newmark
# velocity (64) oscillates (issue 4).
ppm_add_test(test_volume_rate SOURCES test_volume_rate.cpp LIBS ppm::simulation
             LABELS unit verification)
# time.adaptive: breakage in base steps, output steps, restarts (design §6.4).
ppm_add_test(test_adaptive SOURCES test_adaptive.cpp LIBS ppm::simulation LABELS unit verification)
