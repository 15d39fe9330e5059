# libFuzzer targets of the readers of hostile input (tests/fuzz/README.md): the scene
# parser, expressions, model.h5 / results.h5 (raw bytes and structure-aware edits of a
# valid file). Every ctest run first replays the kept corpus (tests/fuzz/corpus/<name>,
# every past find is a regression test), then fuzzes each target for PPM_FUZZ_SECONDS.
# With Clang as the project's compiler the targets are built in this tree
# (PPM_BUILD_FUZZERS); with g++ the test fuzz.build compiles the standalone project
# tests/fuzz/standalone with clang++ first. Labels: fuzz, regression.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  set(_ppm_fuzz_default ON)
else()
  set(_ppm_fuzz_default OFF)
endif()
option(PPM_BUILD_FUZZERS "Build the libFuzzer targets in this tree (needs Clang)"
       ${_ppm_fuzz_default})
set(PPM_FUZZ_SECONDS 20 CACHE STRING "Seconds each fuzzer runs in its ctest test")
# The HDF5 readers' fuzzers only replay their corpus (and tests/fuzz/regressions) in ctest:
# the readers' screen keeps libhdf5 1.10.8 off the code paths it crashes on (README.md), but
# a path the screen does not cover yet should show up in the strict benchmark run
# tests/bench/fuzz_long.sh rather than as a flaky CI failure.
set(PPM_FUZZ_HDF5_SECONDS 0 CACHE STRING "Seconds the HDF5 fuzzers run in ctest (0: replay)")

include(${CMAKE_CURRENT_SOURCE_DIR}/fuzzers.cmake)
if(PPM_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "PPM_BUILD_FUZZERS needs Clang; with ${CMAKE_CXX_COMPILER_ID} the "
                        "test fuzz.build compiles the fuzzers with clang++ on its own")
  endif()
  ppm_add_fuzzers(ROOT ${PROJECT_SOURCE_DIR} GENERATED ${PROJECT_BINARY_DIR}/generated/ppm)
  set(_ppm_fuzz_bin $<TARGET_FILE_DIR:fuzz_scene>)
  set(_ppm_fuzz_fixture "")
else()
  set(_ppm_fuzz_bin ${CMAKE_CURRENT_BINARY_DIR}/clang)
  set(_ppm_fuzz_fixture ppm_fuzz_clang)
  add_test(NAME fuzz.build
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/build_standalone.sh ${PROJECT_SOURCE_DIR}
                   ${_ppm_fuzz_bin})
  set_tests_properties(fuzz.build PROPERTIES LABELS "fuzz;regression" TIMEOUT 900
                       SKIP_RETURN_CODE 77 FIXTURES_SETUP ppm_fuzz_clang)
endif()

foreach(f ${PPM_FUZZERS})
  string(REPLACE "fuzz_" "" _name ${f})
  set(_seconds ${PPM_FUZZ_SECONDS})
  if(f MATCHES "^fuzz_model")
    set(_seconds ${PPM_FUZZ_HDF5_SECONDS})
  endif()
  add_test(NAME fuzz.${_name}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_fuzzers.sh ${_ppm_fuzz_bin}
                   ${PROJECT_SOURCE_DIR} ${_seconds} ${f})
  set_tests_properties(fuzz.${_name} PROPERTIES LABELS "fuzz;regression" TIMEOUT 300 SKIP_RETURN_CODE 77)
  if(_ppm_fuzz_fixture)
    set_tests_properties(fuzz.${_name} PROPERTIES FIXTURES_REQUIRED ${_ppm_fuzz_fixture})
  endif()
endforeach()
