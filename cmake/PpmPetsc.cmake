# PETSc over MPI for distributed runs (issue 10, docs/parallel.md); optional.
#   PPM_WITH_MPI = AUTO (default: on when PETSc and MPI are found), ON (required), OFF.
# Sets PPM_MPI_ENABLED, the imported target PkgConfig::PPM_PETSC, MPI::MPI_CXX and
# PPM_MPIEXEC / PPM_MPIEXEC_PREFLAGS for the 2-rank tests (Open MPI run as root in CI
# needs --allow-run-as-root, and 2 ranks on fewer cores need --oversubscribe).
set(PPM_WITH_MPI AUTO CACHE STRING "Distributed runs with PETSc over MPI: AUTO, ON or OFF")
set_property(CACHE PPM_WITH_MPI PROPERTY STRINGS AUTO ON OFF)
set(PPM_MPI_ENABLED OFF)
if(NOT PPM_WITH_MPI STREQUAL "OFF")
  find_package(PkgConfig QUIET)
  if(PkgConfig_FOUND)
    # Debian's libpetsc-real-dev installs PETSc.pc (and petsc.pc).
    pkg_check_modules(PPM_PETSC QUIET IMPORTED_TARGET PETSc)
  endif()
  find_package(MPI QUIET COMPONENTS C CXX)
  if(PPM_PETSC_FOUND AND MPI_CXX_FOUND)
    set(PPM_MPI_ENABLED ON)
    set(PPM_MPIEXEC ${MPIEXEC_EXECUTABLE})
    set(PPM_MPIEXEC_PREFLAGS ${MPIEXEC_PREFLAGS})
    execute_process(COMMAND ${MPIEXEC_EXECUTABLE} --version OUTPUT_VARIABLE _ppm_mpiexec_version
                    ERROR_QUIET)
    if(_ppm_mpiexec_version MATCHES "Open MPI|OpenRTE")
      list(APPEND PPM_MPIEXEC_PREFLAGS --oversubscribe --allow-run-as-root)
    endif()
    message(STATUS "ppm: distributed runs with PETSc ${PPM_PETSC_VERSION} over MPI "
                   "(${MPIEXEC_EXECUTABLE})")
  elseif(PPM_WITH_MPI STREQUAL "ON")
    message(FATAL_ERROR "ppm: PPM_WITH_MPI=ON but PETSc/MPI not found. Install them with: "
                        "apt-get install libpetsc-real-dev (or run tools/install-deps)")
  else()
    message(STATUS "ppm: PETSc/MPI not found: distributed runs disabled (libpetsc-real-dev)")
  endif()
endif()
