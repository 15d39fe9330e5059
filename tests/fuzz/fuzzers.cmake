# The libFuzzer targets (tests/fuzz/README.md), shared by the in-tree build (Clang as the
# project's compiler, PPM_BUILD_FUZZERS) and the standalone project tests/fuzz/standalone
# that the g++ build compiles with clang++ for its ctest test.
#
# ppm_add_fuzzers(ROOT <source root> GENERATED <dir holding config.hpp>)
# builds an instrumented copy of the layers the readers need (core, discretization,
# material, io; no linalg/physics, no CGAL/VTK) as ppm_fuzz_io, and one executable per
# target: fuzz_scene, fuzz_expression, fuzz_model, fuzz_model_edit. Needs the targets
# yaml-cpp and hdf5::hdf5.
set(PPM_FUZZERS fuzz_scene fuzz_expression fuzz_model fuzz_model_edit)

function(ppm_add_fuzzers)
  cmake_parse_arguments(F "" "ROOT;GENERATED" "" ${ARGN})
  set(lib ${F_ROOT}/libppm)
  set(instrument -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
                 -fno-omit-frame-pointer -g -O1)
  set(link_flags -fsanitize=fuzzer,address,undefined)
  # Keep in step with libppm/{core,discretization,material,io}/CMakeLists.txt.
  add_library(ppm_fuzz_io STATIC
    ${lib}/core/error.cpp ${lib}/core/expression.cpp
    ${lib}/discretization/family.cpp ${lib}/discretization/crack.cpp
    ${lib}/discretization/domain.cpp ${lib}/discretization/selector.cpp
    ${lib}/material/elastic.cpp ${lib}/material/retention.cpp
    ${lib}/io/scene.cpp ${lib}/io/scene_schema.cpp ${lib}/io/model_file.cpp
    ${lib}/io/results_file.cpp ${lib}/io/hdf5_file.cpp)
  target_include_directories(ppm_fuzz_io PUBLIC ${lib} ${F_GENERATED})
  target_compile_options(ppm_fuzz_io PUBLIC ${instrument} -Wno-unknown-pragmas)
  target_link_libraries(ppm_fuzz_io PUBLIC yaml-cpp hdf5::hdf5)
  target_compile_features(ppm_fuzz_io PUBLIC cxx_std_20)
  foreach(f ${PPM_FUZZERS})
    add_executable(${f} ${F_ROOT}/tests/fuzz/${f}.cpp)
    target_link_libraries(${f} PRIVATE ppm_fuzz_io)
    target_link_options(${f} PRIVATE ${link_flags})
    target_compile_definitions(${f} PRIVATE PPM_FUZZ_DATA_DIR="${F_ROOT}/tests/files")
  endforeach()
endfunction()
