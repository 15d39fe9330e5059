ppm_add_test(test_solver SOURCES test_newton.cpp test_predictor.cpp LIBS ppm::solver LABELS unit)
