#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (+ LeakSanitizer),
# issue 9; docs/sanitizers.md explains the choices. One command:
#   tests/sanitize.sh [BUILD_DIR]            (default: <repo>/build-sanitize)
# Configures BUILD_DIR with PPM_SANITIZE=ON (RelWithDebInfo at -O1 -g, asserts kept;
# geometry and VTK on, benchmarks off), builds everything, runs ctest with the sanitizer
# options below, then prints a summary. Every sanitizer report of every process (the test
# executables and the ppm-pre/-solve/-post/-study they spawn) is written to
# BUILD_DIR/sanitizer-reports/<tool>.<pid>, so a report in a child whose exit code a test
# does not look at still counts. Exit 0 only when every test passed and no report was
# written; 1 otherwise (2: configure or build failed).
# Environment: PPM_SANITIZE_JOBS (parallel build and ctest jobs, default: nproc),
# PPM_SANITIZE_CTEST_ARGS (extra ctest arguments, e.g. "-R Mechanics" for a partial run),
# PPM_SANITIZE_NO_BUILD=1 (reuse an existing build), PPM_SANITIZE_TIMEOUT_SCALE (default 4:
# every test's ctest TIMEOUT is multiplied by it for this run only, see
# tests/sanitizers/scale_timeouts.cmake; tests without a TIMEOUT get 1500 s times it).
set -uo pipefail
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
build=$(realpath -m "${1:-$src/build-sanitize}")  # absolute: LD_PRELOAD and the ctest wrapper
jobs=${PPM_SANITIZE_JOBS:-$(nproc)}
scale=${PPM_SANITIZE_TIMEOUT_SCALE:-4}
[[ $scale =~ ^[1-9][0-9]*$ ]] ||
  { echo "sanitize: PPM_SANITIZE_TIMEOUT_SCALE must be a positive integer" >&2; exit 2; }
supp=$src/tests/sanitizers

# Excluded tests (docs/sanitizers.md, "What is excluded"; the MPI tests run in a second
# pass below):
# - label fuzz (fuzz.build, fuzz.*): the libFuzzer targets are a separate clang++ build
#   that is always instrumented with ASan + UBSan + libFuzzer, whatever PPM_SANITIZE says;
#   they run in the ordinary suite already, and in this tree fuzz.build would recompile
#   the whole of libppm with clang++ a second time.

start=$(date +%s)
if [[ ${PPM_SANITIZE_NO_BUILD:-0} != 1 ]]; then
  cmake -S "$src" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g" \
    -DPPM_SANITIZE=ON -DPPM_WITH_GEOMETRY=ON -DPPM_WITH_VTK=ON -DPPM_BUILD_BENCHMARKS=OFF \
    -DPPM_BUILD_FUZZERS=OFF >"$build.configure.log" 2>&1 ||
    { tail -n 40 "$build.configure.log" >&2; echo "sanitize: configure failed" >&2; exit 2; }
  cmake --build "$build" -j "$jobs" >"$build.build.log" 2>&1 ||
    { grep -B2 -A12 'error' "$build.build.log" | head -n 80 >&2; echo "sanitize: build failed" >&2; exit 2; }
fi
built=$(date +%s)

# Mesa unloads its DRI driver before the leak check, which hides the library's name from
# LeakSanitizer; this preload keeps it mapped (tests/sanitizers/keep_dri_loaded.c). It is
# not instrumented and comes before libasan, hence verify_asan_link_order=0.
keep_dri=$build/keep_dri_loaded.so
cc -shared -fPIC -O2 -Wall -Wextra -Werror "$supp/keep_dri_loaded.c" -o "$keep_dri" -ldl ||
  { echo "sanitize: cannot build $keep_dri" >&2; exit 2; }

reports=$build/sanitizer-reports
rm -rf "$reports"
mkdir -p "$reports"
# abort_on_error / halt_on_error: the first finding ends the process (a test cannot pass
# over it). Leaks are checked at every exit; third-party leaks are suppressed by library
# name in lsan.supp.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:check_initialization_order=1:verify_asan_link_order=0:log_path=$reports/asan:log_exe_name=1"
export LSAN_OPTIONS="suppressions=$supp/lsan.supp:print_suppressions=0"
# UBSan ignores log_path when it runs inside ASan (GCC 12): its reports stay on stderr.
# abort_on_error makes a finding SIGABRT (exit 134), which no tool exits with on its own.
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:abort_on_error=1:suppressions=$supp/ubsan.supp"
export LD_PRELOAD=$keep_dri${LD_PRELOAD:+:$LD_PRELOAD}

# ctest runs from a wrapper folder whose CTestTestfile.cmake scales every TIMEOUT and then
# reads the real build tree (tests/sanitizers/scale_timeouts.cmake); each test still runs
# in its own build folder.
wrap=$build/sanitize-ctest
mkdir -p "$wrap"
{
  echo "# Written by tests/sanitize.sh: the tests of $build, every TIMEOUT times $scale."
  echo "set(PPM_TIMEOUT_SCALE $scale)"
  echo "include(\"$supp/scale_timeouts.cmake\")"
  echo "subdirs(\"$build\")"
} >"$wrap/CTestTestfile.cmake"
cd "$wrap" || exit 2
log=$build/Testing/sanitize-ctest.log
mkdir -p "$build/Testing"
# Pass 1: everything but the fuzz and MPI tests.
# shellcheck disable=SC2086
ctest -j "$jobs" --output-on-failure --no-tests=error --timeout $((1500 * scale)) \
  -LE "fuzz|mpi" --output-log "$log" ${PPM_SANITIZE_CTEST_ARGS:-}
ctest_rc=$?
# Pass 2: the MPI tests (label mpi, tests/parallel, under mpirun) with ASan's slow (DWARF)
# unwinder on malloc. Open MPI and PMIx are built without frame pointers, so the fast
# unwinder stops inside them, and a block they keep at MPI_Finalize (from vasprintf) shows
# no frame that lsan.supp could name; the slow unwinder is too slow for the whole suite.
# shellcheck disable=SC2086
ASAN_OPTIONS=$ASAN_OPTIONS:fast_unwind_on_malloc=0 \
  ctest -j "$jobs" --output-on-failure --timeout $((1500 * scale)) -L mpi -LE fuzz \
  --output-log "$log.mpi" ${PPM_SANITIZE_CTEST_ARGS:-}
((ctest_rc == 0)) && ctest_rc=$?
done_at=$(date +%s)

echo
echo "==== sanitizer summary ($build)"
for l in "$log" "$log.mpi"; do
  grep -E '^[0-9]+% tests passed' "$l" 2>/dev/null || echo "ctest: no summary line in $l"
  grep -A200 -E '^The following tests FAILED' "$l" 2>/dev/null | sed -n '2,200p' |
    grep -E '^\s+[0-9]+ - ' || true
done
nrep=0
for f in "$reports"/*; do
  [[ -s $f ]] || continue
  nrep=$((nrep + 1))
  echo "---- report $(basename "$f"):"
  grep -m1 -E 'ERROR: (Address|Leak)Sanitizer|runtime error:|SUMMARY:' "$f" || head -n 3 "$f"
done
echo "sanitizer reports: $nrep (in $reports)"
echo "wall time: build $((built - start)) s, tests $((done_at - built)) s"
((ctest_rc == 0 && nrep == 0)) || { echo "sanitize: FAILED"; exit 1; }
echo "sanitize: clean"
