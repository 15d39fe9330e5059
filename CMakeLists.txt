cmake_minimum_required(VERSION 3.25)
# C is needed because VTK's MPI target links MPI::MPI_C (dependency-notes.md).
project(ppm VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Periporomechanics: peridynamic deformation, unsaturated flow and cracking")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(PPM_WITH_GEOMETRY "Build geometry/ (gmsh + CGAL) for CAD domains in ppm-pre" ON)
option(PPM_WITH_VTK "Build VTK output and off-screen rendering in ppm-post" ON)
option(PPM_WITH_OPENMP "Thread bond loops and assembly with OpenMP" ON)
option(PPM_BUILD_TESTS "Build the test suite" ON)
option(PPM_BUILD_BENCHMARKS "Build the Google Benchmark suite in tests/bench" ON)
option(PPM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(PpmDependencies)
include(PpmHelpers)
include(GoogleTest)

if(PPM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

configure_file(cmake/config.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/ppm/config.hpp @ONLY)

add_subdirectory(libppm)
if(PPM_WITH_GEOMETRY)
  add_subdirectory(geometry)
endif()
add_subdirectory(tools)
if(PPM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
