# Google Benchmark kernels (built, not run by ctest): see tests/bench/README.md.
add_executable(bench_mechanics bench_mechanics.cpp)
target_link_libraries(bench_mechanics PRIVATE ppm::simulation benchmark::benchmark)
if(PPM_WITH_GEOMETRY)
  add_executable(bench_geometry bench_geometry.cpp)
  target_link_libraries(bench_geometry PRIVATE ppm::geometry ppm::simulation benchmark::benchmark)
  target_compile_definitions(bench_geometry PRIVATE PPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
# Whole-run driver of run_benchmarks.sh (JSON on stdout). The peak-flop kernel needs the
# machine's vector ISA, so this one file is built with -march=native.
add_executable(bench_perf bench_perf.cpp)
target_link_libraries(bench_perf PRIVATE ppm::simulation nlohmann_json::nlohmann_json)
target_compile_options(bench_perf PRIVATE -march=native)
