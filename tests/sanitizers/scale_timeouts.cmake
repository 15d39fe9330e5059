# Included by the CTestTestfile.cmake that tests/sanitize.sh writes into
# BUILD/sanitize-ctest/ (docs/sanitizers.md, "Timeouts"): ctest reads that file, which
# defines the variable PPM_TIMEOUT_SCALE, includes this one and then descends into the
# real build tree with subdirs(BUILD). The override below multiplies the TIMEOUT of every
# test (add_test, set_tests_properties, and the gtest_discover_tests files alike) by
# PPM_TIMEOUT_SCALE, so the ASan+UBSan run (10-20x slower than Release) gets proportionally
# longer limits while the ordinary CI limits in the CMakeLists stay as they are.
# Every argument is passed on bracket-quoted, so test names and property values that hold
# ';' (ENVIRONMENT lists, LABELS) reach the builtin unchanged.
if(NOT PPM_TIMEOUT_SCALE MATCHES "^[1-9][0-9]*$")
  message(FATAL_ERROR "PPM_TIMEOUT_SCALE must be a positive integer, got '${PPM_TIMEOUT_SCALE}'")
endif()
function(set_tests_properties)
  set(_code "_set_tests_properties(")
  set(_timeout_next FALSE)
  math(EXPR _last "${ARGC} - 1")
  foreach(_i RANGE ${_last})
    set(_arg "${ARGV${_i}}")
    if(_timeout_next AND _arg MATCHES "^[0-9]+(\\.[0-9]*)?$")
      string(REGEX REPLACE "\\..*" "" _arg "${_arg}")
      math(EXPR _arg "${_arg} * ${PPM_TIMEOUT_SCALE}")
    endif()
    set(_timeout_next FALSE)
    if(_arg STREQUAL "TIMEOUT")
      set(_timeout_next TRUE)
    endif()
    string(APPEND _code " [==[${_arg}]==]")
  endforeach()
  string(APPEND _code ")")
  cmake_language(EVAL CODE "${_code}")
endfunction()
