ppm_add_test(test_simulation SOURCES test_model_builder.cpp test_simulation.cpp
             LIBS ppm::simulation LABELS unit verification)
