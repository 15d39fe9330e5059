#!/usr/bin/env bash
# Benchmark, not a test: runs every libFuzzer target for a long time (default 10 minutes
# each, issue 9: "each fuzzer runs >= 10 minutes without a crash") and keeps the inputs
# that add coverage in tests/fuzz/corpus/<name>/, where every ctest run replays them.
# Usage: tests/bench/fuzz_long.sh [BUILD_DIR]   (default: build-fuzz-long in the repo)
# Environment: PPM_FUZZ_SECONDS (600), PPM_FUZZ_JOBS (number of cores: targets run side
# by side). Crash inputs are copied to BUILD_DIR/artifacts; the summary lists executions,
# executions per second and coverage per target. Commit the corpus changes it makes.
set -uo pipefail
src=$(cd "$(dirname "$0")/../.." && pwd)
build=${1:-$src/build-fuzz-long}
seconds=${PPM_FUZZ_SECONDS:-600}
jobs=${PPM_FUZZ_JOBS:-$(nproc)}
bash "$src/tests/fuzz/build_standalone.sh" "$src" "$build" || exit $?
export PPM_FUZZ_KEEP=$src/tests/fuzz/corpus PPM_FUZZ_ARTIFACTS=$build/artifacts
mkdir -p "$build/logs"
pids=() names=()
for f in fuzz_scene fuzz_expression fuzz_model fuzz_model_edit; do
  while (($(jobs -rp | wc -l) >= jobs)); do sleep 5; done
  bash "$src/tests/fuzz/run_fuzzers.sh" "$build" "$src" "$seconds" "$f" >"$build/logs/$f.log" 2>&1 &
  pids+=($!) names+=("$f")
done
rc=0
for k in "${!pids[@]}"; do
  wait "${pids[$k]}" || rc=1
  grep -E "^fuzz_|^warning|^FAIL" "$build/logs/${names[$k]}.log"
done
echo "logs: $build/logs; crash inputs (if any): $build/artifacts"
exit $rc
