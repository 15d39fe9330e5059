ppm_add_test(test_linalg SOURCES test_csr_matrix.cpp test_linear_solver.cpp LIBS ppm::linalg
             LABELS unit)
