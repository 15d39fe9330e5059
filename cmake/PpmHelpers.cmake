# ppm_add_layer(<name> SOURCES ... [DEPENDS ...] [PRIVATE_DEPENDS ...])
# One libppm layer = one static library target ppm_<name> with alias ppm::<name>; it
# links only the layers below it (DEPENDS). Include root is libppm/ ("core/error.hpp").
function(ppm_add_layer name)
  cmake_parse_arguments(L "" "" "SOURCES;DEPENDS;PRIVATE_DEPENDS" ${ARGN})
  add_library(ppm_${name} STATIC ${L_SOURCES})
  add_library(ppm::${name} ALIAS ppm_${name})
  target_include_directories(ppm_${name} PUBLIC ${PROJECT_SOURCE_DIR}/libppm
                                                ${PROJECT_BINARY_DIR}/generated/ppm)
  target_link_libraries(ppm_${name} PUBLIC ${L_DEPENDS} PRIVATE ${L_PRIVATE_DEPENDS})
  set_target_properties(ppm_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  if(PPM_WITH_OPENMP)
    target_link_libraries(ppm_${name} PUBLIC OpenMP::OpenMP_CXX)
  endif()
endfunction()

# ppm_add_test(<name> SOURCES ... LIBS ... [LABELS unit|regression|verification|long ...]
#              [TIMEOUT s] [RUN_SERIAL])
# One GoogleTest executable; every TEST becomes a ctest test carrying the labels.
function(ppm_add_test name)
  cmake_parse_arguments(T "RUN_SERIAL" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE PPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             PPM_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  set(serial FALSE)
  if(T_RUN_SERIAL)
    set(serial TRUE)  # e.g. tests that start X servers must not race each other
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
                       RUN_SERIAL ${serial} DISCOVERY_TIMEOUT 60)
endfunction()
