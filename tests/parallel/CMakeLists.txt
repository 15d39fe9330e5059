# Distributed runs (issue 10, docs/parallel.md). Added from libppm/parallel only when
# PETSc and MPI were found (cmake/PpmPetsc.cmake): without them nothing is registered.
ppm_add_test(test_partition SOURCES test_partition.cpp LIBS ppm::parallel ppm::simulation
             LABELS unit)

# Serial vs distributed on the same scenes: one executable run by mpirun with 1 and 2 ranks
# (every rank also runs the serial Simulation as the reference).
add_executable(test_parallel test_parallel.cpp)
target_include_directories(test_parallel PRIVATE ${PROJECT_SOURCE_DIR}/tests/simulation)
target_link_libraries(test_parallel PRIVATE ppm::parallel ppm::simulation GTest::gtest)
target_compile_definitions(test_parallel PRIVATE PPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                 PPM_BINARY_DIR="${PROJECT_BINARY_DIR}")
foreach(np 1 2)
  add_test(NAME parallel.serial_equivalence.np${np}
           COMMAND ${PPM_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} ${np} ${PPM_MPIEXEC_PREFLAGS}
                   $<TARGET_FILE:test_parallel> --gtest_filter=-ParallelRestart.*)
  set_tests_properties(parallel.serial_equivalence.np${np} PROPERTIES
                       LABELS "regression;mpi" TIMEOUT 180 RUN_SERIAL TRUE
                       ENVIRONMENT "OMP_NUM_THREADS=1")
endforeach()

# Checkpoints and --restart of distributed runs (ParallelRestart.*): interrupted and
# restarted on 2 ranks against the uninterrupted run, restarted serially and from a
# serial checkpoint; periodic checkpoints (checkpoint_every, checkpoint_minutes).
foreach(np 1 2)
  add_test(NAME parallel.restart.np${np}
           COMMAND ${PPM_MPIEXEC} ${MPIEXEC_NUMPROC_FLAG} ${np} ${PPM_MPIEXEC_PREFLAGS}
                   $<TARGET_FILE:test_parallel> --gtest_filter=ParallelRestart.*)
  set_tests_properties(parallel.restart.np${np} PROPERTIES LABELS "regression;mpi" TIMEOUT 240
                       RUN_SERIAL TRUE ENVIRONMENT "OMP_NUM_THREADS=1")
endforeach()

# ppm-solve under mpirun: the results file against the serial run's.
add_test(NAME parallel.ppm_solve.np2
         COMMAND ${CMAKE_COMMAND} -DMPIEXEC=${PPM_MPIEXEC} "-DPREFLAGS=${PPM_MPIEXEC_PREFLAGS}"
                 -DNPFLAG=${MPIEXEC_NUMPROC_FLAG} -DSOLVE=$<TARGET_FILE:ppm-solve>
                 -DCHECK=$<TARGET_FILE:test_parallel>
                 -DSCENE=${CMAKE_CURRENT_SOURCE_DIR}/crack_plate.yaml
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/ppm_solve_np2
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_ppm_solve.cmake)
set_tests_properties(parallel.ppm_solve.np2 PROPERTIES LABELS "regression;mpi" TIMEOUT 180
                     RUN_SERIAL TRUE ENVIRONMENT "OMP_NUM_THREADS=1")

# Weak-scaling driver (not a test): tests/parallel/weak_scaling.sh runs it.
add_executable(bench_weak bench_weak.cpp)
target_link_libraries(bench_weak PRIVATE ppm::parallel ppm::simulation)
