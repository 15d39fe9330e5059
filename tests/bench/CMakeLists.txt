# Google Benchmark kernels (built, not run by ctest): see tests/bench/README.md.
add_executable(bench_mechanics bench_mechanics.cpp)
target_link_libraries(bench_mechanics PRIVATE ppm::simulation benchmark::benchmark)
if(PPM_WITH_GEOMETRY)
  add_executable(bench_geometry bench_geometry.cpp)
  target_link_libraries(bench_geometry PRIVATE ppm::geometry ppm::simulation benchmark::benchmark)
  target_compile_definitions(bench_geometry PRIVATE PPM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
