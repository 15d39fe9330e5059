ppm_add_test(test_simulation SOURCES test_model_builder.cpp test_simulation.cpp
             LIBS ppm::simulation LABELS unit verification)
# Fracture flow in the time loop (issue 4, item 4).
ppm_add_test(test_fracture_flow_run SOURCES test_fracture_flow_run.cpp LIBS ppm::simulation
             LABELS unit verification)
