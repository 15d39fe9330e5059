#!/usr/bin/env bash
# Replays the kept corpus of every libFuzzer target, then fuzzes each for a bounded time.
# Usage: run_fuzzers.sh BIN_DIR SOURCE_DIR SECONDS [FUZZER...]
#   BIN_DIR     holds fuzz_scene, fuzz_expression, fuzz_model, fuzz_model_edit
#   SECONDS     fuzzing time per target (0: replay only)
#   FUZZER...   a subset (default: all four)
# Environment:
#   PPM_FUZZ_KEEP=DIR     merge the inputs that add coverage into DIR/<name>/ (the
#                         benchmark tests/bench/fuzz_long.sh passes tests/fuzz/corpus)
#   PPM_FUZZ_ARTIFACTS=DIR where crash inputs are copied (default: the work directory,
#                         which is kept when something fails)
# Exit 1 on any crash, leak, timeout, out-of-memory or violated contract; the input is
# printed — add it to tests/fuzz/corpus/<name>/ as a regression once fixed.
set -uo pipefail
bin=$1 src=$2 seconds=$3
shift 3
fuzzers=("$@")
((${#fuzzers[@]})) || fuzzers=(fuzz_scene fuzz_expression fuzz_model fuzz_model_edit)
work=$(mktemp -d "${TMPDIR:-/tmp}/ppm-fuzz.XXXXXX")
failed=0
export TMPDIR=$work  # the targets' scratch files
# Every target runs strictly: any crash, leak, UB, hang past -timeout, malloc beyond
# -malloc_limit_mb (= -rss_limit_mb) or RSS beyond -rss_limit_mb fails the run. libhdf5's
# own defects on damaged files are kept from happening by the readers' screen
# (libppm/io/hdf5_file.cpp, class Screen; tests/fuzz/README.md), not tolerated here.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$src/tests/fuzz/lsan.supp:print_suppressions=0}

seeds_of() {  # the read-only seed directories of a target
  case $1 in
    fuzz_scene) echo "$src/tests/scenes/valid $src/tests/scenes/malformed $src/tests/hostile/scenes" ;;
    fuzz_model) echo "$src/tests/files $src/tests/fuzz/regressions" ;;
    *) echo "" ;;
  esac
}
dict_of() {
  case $1 in
    fuzz_scene) echo "-dict=$src/tests/fuzz/scene.dict" ;;
    fuzz_expression) echo "-dict=$src/tests/fuzz/expression.dict" ;;
    *) echo "" ;;
  esac
}

total_execs=0
for f in "${fuzzers[@]}"; do
  name=${f#fuzz_}
  exe=$bin/$f
  if [[ ! -x $exe ]]; then
    command -v clang++ >/dev/null || { echo "skipped: no clang++, $exe not built" >&2; exit 77; }
    echo "FAIL: $exe not built" >&2
    failed=1
    continue
  fi
  kept=$src/tests/fuzz/corpus/$name
  read -r -a seeds <<<"$(seeds_of "$f")"
  dirs=()
  for d in "$kept" "${seeds[@]}"; do [[ -d $d ]] && dirs+=("$d"); done
  # 1. Replay: every kept input and seed, once each (regression tests of past finds).
  mapfile -t inputs < <(find "${dirs[@]}" -maxdepth 1 -type f | sort)
  if ! "$exe" -rss_limit_mb=2048 -timeout=20 "${inputs[@]}" >"$work/$f.replay.log" 2>&1; then
    tail -n 40 "$work/$f.replay.log" >&2
    echo "FAIL: $f crashes on a kept input (${#inputs[@]} replayed; log above)" >&2
    failed=1
    continue
  fi
  echo "$f: replayed ${#inputs[@]} kept/seed inputs: ok"
  ((seconds > 0)) || continue
  # 2. Fuzz for a bounded time; new inputs go to a scratch corpus (first directory).
  mkdir -p "$work/$f.new"
  read -r -a dict <<<"$(dict_of "$f")"
  "$exe" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$work/$f-" "${dict[@]}" "$work/$f.new" "${dirs[@]}" >"$work/$f.log" 2>&1
  rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$f.log" | grep -o '[0-9]*$')
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$work/$f.log" | grep -o '[0-9]*$')
  cov=$(grep -o 'cov: [0-9]*' "$work/$f.log" | tail -n 1)
  new=$(find "$work/$f.new" -type f | wc -l)
  if ((rc != 0)); then
    tail -n 60 "$work/$f.log" >&2
    for a in "$work/$f"-*; do
      [[ -f $a ]] || continue
      dest=${PPM_FUZZ_ARTIFACTS:-$work}
      mkdir -p "$dest" && cp "$a" "$dest/" 2>/dev/null
      echo "FAIL: $f: crash input $dest/$(basename "$a") — fix, then add it to $kept/" >&2
    done
    echo "FAIL: $f exited $rc after ${execs:-?} executions" >&2
    failed=1
    continue
  fi
  total_execs=$((total_execs + ${execs:-0}))
  echo "$f: ${seconds} s, ${execs:-?} executions, ${rate:-?} exec/s, $cov, $new new inputs"
  if [[ -n ${PPM_FUZZ_KEEP:-} ]]; then
    mkdir -p "$PPM_FUZZ_KEEP/$name"
    "$exe" -merge=1 -rss_limit_mb=2048 -timeout=20 "$PPM_FUZZ_KEEP/$name" "$work/$f.new" \
      >"$work/$f.merge.log" 2>&1 || { tail -n 20 "$work/$f.merge.log" >&2; failed=1; }
    echo "$f: kept corpus $(find "$PPM_FUZZ_KEEP/$name" -type f | wc -l) inputs in $PPM_FUZZ_KEEP/$name"
  fi
done
echo "total: $total_execs executions"
if ((failed)); then
  echo "logs and inputs kept in $work" >&2
  exit 1
fi
rm -rf "$work"
echo "ok: fuzzers"
