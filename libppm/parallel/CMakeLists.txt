# Distributed runs over MPI with PETSc (issue 10, docs/parallel.md). Added by the top-level
# CMakeLists only when cmake/PpmPetsc.cmake found PETSc and MPI (PPM_MPI_ENABLED).
ppm_add_layer(parallel
  SOURCES partition.cpp environment.cpp distributed.cpp parallel_simulation.cpp
  DEPENDS ppm::simulation ppm::io ppm::solver ppm::physics ppm::linalg ppm::discretization
          ppm::core PkgConfig::PPM_PETSC MPI::MPI_CXX)
target_compile_definitions(ppm_parallel PUBLIC PPM_WITH_MPI=1)

# ppm-solve dispatches to the distributed driver when started with more than one rank.
target_link_libraries(ppm-solve PRIVATE ppm::parallel)

if(PPM_BUILD_TESTS)
  add_subdirectory(${PROJECT_SOURCE_DIR}/tests/parallel ${PROJECT_BINARY_DIR}/tests/parallel)
endif()
