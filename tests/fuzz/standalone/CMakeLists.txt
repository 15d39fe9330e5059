# Standalone build of the libFuzzer targets with clang++, for a project configured with
# another compiler (g++): the ctest test fuzz.clang (tests/fuzz/CMakeLists.txt) configures
# and builds this with -DCMAKE_CXX_COMPILER=clang++, then runs every fuzzer for a bounded
# time (tests/fuzz/run_fuzzers.sh). Needs only yaml-cpp and serial HDF5.
cmake_minimum_required(VERSION 3.25)
get_filename_component(PPM_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../../.. ABSOLUTE)
file(STRINGS ${PPM_ROOT}/CMakeLists.txt _ppm_project REGEX "^project\\(ppm VERSION")
string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" _ppm_version "${_ppm_project}")
project(ppm_fuzz VERSION ${_ppm_version} LANGUAGES C CXX)
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "tests/fuzz/standalone needs Clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

set(HDF5_PREFER_PARALLEL OFF)
find_package(HDF5 COMPONENTS C REQUIRED)
if(NOT TARGET hdf5::hdf5)
  add_library(hdf5::hdf5 INTERFACE IMPORTED)
  target_include_directories(hdf5::hdf5 INTERFACE ${HDF5_C_INCLUDE_DIRS})
  target_link_libraries(hdf5::hdf5 INTERFACE ${HDF5_C_LIBRARIES})
  target_compile_definitions(hdf5::hdf5 INTERFACE ${HDF5_C_DEFINITIONS})
endif()
find_package(yaml-cpp REQUIRED)

# The generated config header of the main project, for this build alone (no OpenMP,
# no optional components: the readers do not depend on them).
set(PPM_WITH_GEOMETRY OFF)
set(PPM_WITH_VTK OFF)
set(PPM_WITH_OPENMP OFF)
set(PROJECT_VERSION ${_ppm_version})
configure_file(${PPM_ROOT}/cmake/config.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/ppm/config.hpp
               @ONLY)

include(${PPM_ROOT}/tests/fuzz/fuzzers.cmake)
ppm_add_fuzzers(ROOT ${PPM_ROOT} GENERATED ${CMAKE_CURRENT_BINARY_DIR}/generated/ppm)
