# Google Benchmark kernels (built, not run by ctest): see tests/bench/README.md.
