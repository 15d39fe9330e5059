ppm_add_test(test_physics SOURCES test_mechanics.cpp test_flow.cpp LIBS ppm::physics LABELS unit verification)
