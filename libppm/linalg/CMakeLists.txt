# Only linear_solver_suitesparse.cpp includes SuiteSparse.
ppm_add_layer(linalg SOURCES csr_matrix.cpp linear_solver.cpp linear_solver_suitesparse.cpp
              linear_solver_iterative.cpp preconditioned_cg.cpp krylov.cpp DEPENDS ppm::core Eigen3::Eigen
              PRIVATE_DEPENDS ppm_suitesparse ${CMAKE_DL_LIBS})
