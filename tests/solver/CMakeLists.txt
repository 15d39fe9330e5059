ppm_add_test(test_solver SOURCES test_newton.cpp LIBS ppm::solver LABELS unit)
