ppm_add_test(test_core SOURCES test_error.cpp test_expression.cpp LIBS ppm::core LABELS unit)
