#!/usr/bin/env bash
# Configures and builds tests/fuzz/standalone with clang++ (libFuzzer + ASan + UBSan) for
# a project built with another compiler. Usage: build_standalone.sh SOURCE_DIR BUILD_DIR
# Exit 77 (ctest: skipped) when clang++ is not installed; the build is incremental.
set -euo pipefail
src=$1 build=$2
clangxx=$(command -v clang++ || true)
clangc=$(command -v clang || true)
if [[ -z $clangxx || -z $clangc ]]; then
  echo "clang++ not found: the libFuzzer targets are skipped (apt-get install clang)" >&2
  exit 77
fi
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
if [[ ! -f $build/CMakeCache.txt ]]; then
  cmake -S "$src/tests/fuzz/standalone" -B "$build" "${gen[@]}" -DCMAKE_BUILD_TYPE= \
    -DCMAKE_CXX_COMPILER="$clangxx" -DCMAKE_C_COMPILER="$clangc" >"$build.configure.log" 2>&1 ||
    { cat "$build.configure.log" >&2; exit 1; }
fi
start=$(date +%s)
cmake --build "$build" -j "$(nproc)" >"$build.build.log" 2>&1 || { tail -n 60 "$build.build.log" >&2; exit 1; }
echo "fuzzers built with $clangxx in $build ($(($(date +%s) - start)) s)"
