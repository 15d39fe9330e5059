# Finds every dependency and wraps those without a CMake config in imported targets.
# Solver library: Eigen, SuiteSparse, HDF5, yaml-cpp. Geometry: gmsh, CGAL. Post: VTK.
# Each find failure names the Debian package to install (tools/install-deps does it all).

macro(ppm_require found what package)
  if(NOT ${found})
    message(FATAL_ERROR "ppm: ${what} not found. Install it with: apt-get install ${package} "
                        "(or run tools/install-deps)")
  endif()
endmacro()

find_package(Eigen3 3.4 NO_MODULE QUIET)
ppm_require(Eigen3_FOUND "Eigen 3.4" libeigen3-dev)

set(HDF5_PREFER_PARALLEL OFF)
find_package(HDF5 COMPONENTS C QUIET)
ppm_require(HDF5_FOUND "HDF5 (serial)" libhdf5-dev)
if(NOT TARGET hdf5::hdf5)
  add_library(hdf5::hdf5 INTERFACE IMPORTED)
  target_include_directories(hdf5::hdf5 INTERFACE ${HDF5_C_INCLUDE_DIRS})
  target_link_libraries(hdf5::hdf5 INTERFACE ${HDF5_C_LIBRARIES})
  target_compile_definitions(hdf5::hdf5 INTERFACE ${HDF5_C_DEFINITIONS})
endif()

find_package(yaml-cpp QUIET)
ppm_require(yaml-cpp_FOUND "yaml-cpp" libyaml-cpp-dev)

# SuiteSparse 5.12 ships no CMake config.
find_path(SUITESPARSE_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
set(_ss_libs)
foreach(lib cholmod umfpack amd colamd camd ccolamd suitesparseconfig)
  find_library(SUITESPARSE_${lib}_LIBRARY ${lib})
  ppm_require(SUITESPARSE_${lib}_LIBRARY "SuiteSparse library ${lib}" libsuitesparse-dev)
  list(APPEND _ss_libs ${SUITESPARSE_${lib}_LIBRARY})
endforeach()
ppm_require(SUITESPARSE_INCLUDE_DIR "SuiteSparse headers (cholmod.h)" libsuitesparse-dev)
add_library(ppm_suitesparse INTERFACE IMPORTED)
target_include_directories(ppm_suitesparse INTERFACE ${SUITESPARSE_INCLUDE_DIR})
target_link_libraries(ppm_suitesparse INTERFACE ${_ss_libs})

if(PPM_WITH_OPENMP)
  find_package(OpenMP QUIET)
  ppm_require(OpenMP_CXX_FOUND "OpenMP" libgomp1)
endif()

find_package(CLI11 QUIET)
ppm_require(CLI11_FOUND "CLI11" libcli11-dev)
find_package(nlohmann_json QUIET)
ppm_require(nlohmann_json_FOUND "nlohmann-json" nlohmann-json3-dev)
find_package(spdlog QUIET)
ppm_require(spdlog_FOUND "spdlog" libspdlog-dev)

if(PPM_WITH_GEOMETRY)
  find_path(GMSH_INCLUDE_DIR gmsh.h)
  find_library(GMSH_LIBRARY gmsh)
  ppm_require(GMSH_LIBRARY "gmsh library" libgmsh-dev)
  ppm_require(GMSH_INCLUDE_DIR "gmsh.h" libgmsh-dev)
  add_library(ppm_gmsh INTERFACE IMPORTED)
  target_include_directories(ppm_gmsh INTERFACE ${GMSH_INCLUDE_DIR})
  target_link_libraries(ppm_gmsh INTERFACE ${GMSH_LIBRARY})
  find_package(CGAL 5.5 QUIET)
  ppm_require(CGAL_FOUND "CGAL 5.5" libcgal-dev)
endif()

if(PPM_WITH_VTK)
  find_package(VTK QUIET COMPONENTS CommonCore CommonDataModel IOXML IOImage FiltersCore
               FiltersGeneral RenderingCore RenderingOpenGL2 RenderingFreeType
               RenderingAnnotation ChartsCore ViewsContext2D RenderingContextOpenGL2
               IOExportGL2PS RenderingGL2PSOpenGL2 InteractionStyle)
  ppm_require(VTK_FOUND "VTK 9" libvtk9-dev)
endif()

if(PPM_BUILD_TESTS)
  find_package(GTest QUIET)
  ppm_require(GTest_FOUND "GoogleTest" libgtest-dev)
endif()
if(PPM_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  ppm_require(benchmark_FOUND "Google Benchmark" libbenchmark-dev)
endif()
