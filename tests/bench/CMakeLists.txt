# Google Benchmark kernels (built, not run by ctest): see tests/bench/README.md.
add_executable(bench_mechanics bench_mechanics.cpp)
target_link_libraries(bench_mechanics PRIVATE ppm::simulation benchmark::benchmark)
