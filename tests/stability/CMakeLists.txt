# Stability on stiff and extreme cases (issue 7): one process runs every case so that the
# verdict table it prints (and writes to tests/stability/stability.md) is complete.
add_executable(test_stability test_stability.cpp)
target_link_libraries(test_stability PRIVATE ppm::simulation GTest::gtest GTest::gtest_main)
target_compile_definitions(test_stability PRIVATE PPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                  PPM_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_test(NAME stability.suite COMMAND test_stability)
set_tests_properties(stability.suite PROPERTIES LABELS "verification" TIMEOUT 300)
