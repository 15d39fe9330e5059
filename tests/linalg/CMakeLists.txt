ppm_add_test(test_linalg SOURCES test_csr_matrix.cpp test_linear_solver.cpp test_krylov.cpp
             LIBS ppm::linalg
             LABELS unit)
ppm_add_test(test_preconditioned_cg SOURCES test_preconditioned_cg.cpp LIBS ppm::linalg
             LABELS unit)
