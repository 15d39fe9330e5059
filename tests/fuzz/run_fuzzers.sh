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
# allocator_may_return_null: a huge malloc fails as glibc's would (libhdf5 tries some on damaged
# headers and handles NULL); the RSS limit still catches memory actually used.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$src/tests/fuzz/lsan.supp:print_suppressions=0}

seeds_of() {  # the read-only seed directories of a target
  case $1 in
    fuzz_scene) echo "$src/tests/scenes/valid $src/tests/scenes/malformed $src/tests/hostile/scenes" ;;
    fuzz_model) echo "$src/tests/files" ;;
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
  # The HDF5 targets run in fork mode and go on after a timeout, crash or OOM: libhdf5
  # 1.10.8 itself hangs, overflows buffers and asks for absurd allocations on some
  # damaged files (tests/fuzz/known_hangs/). Each crash input is classified below.
  mode=()
  [[ $f == fuzz_model* ]] && mode=(-fork=1 -ignore_timeouts=1 -ignore_crashes=1 -ignore_ooms=1)
  "$exe" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -malloc_limit_mb=1048576 \
    -print_final_stats=1 -artifact_prefix="$work/$f-" "${mode[@]}" "${dict[@]}" \
    "$work/$f.new" "${dirs[@]}" >"$work/$f.log" 2>&1
  rc=$?
  if ((${#mode[@]})); then  # fork mode: "#<execs>: cov: .. exec/s: .. oom/timeout/crash: a/b/c"
    last=$(grep -E '^#[0-9]+: cov:' "$work/$f.log" | tail -n 1)
    execs=$(sed -E 's/^#([0-9]+):.*/\1/' <<<"$last")
    rate=$((${execs:-0} / seconds))  # the status line's exec/s is the last job's
    hangs=$(grep -oE 'oom/timeout/crash: [0-9]+/[0-9]+/[0-9]+' <<<"$last" |
      grep -oE '[0-9]+/[0-9]+/[0-9]+' | cut -d/ -f2)
    if ((${hangs:-0} > 0)); then
      echo "warning: $f: $hangs inputs ran past the 20 s timeout (libhdf5 hang, known_hangs/)" >&2
      [[ -n ${PPM_FUZZ_ARTIFACTS:-} ]] && mkdir -p "$PPM_FUZZ_ARTIFACTS" &&
        cp "$work/$f"-timeout-* "$PPM_FUZZ_ARTIFACTS/" 2>/dev/null
    fi
  else
    execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$f.log" | grep -o '[0-9]*$')
    rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$work/$f.log" | grep -o '[0-9]*$')
  fi
  cov=$(grep -o 'cov: [0-9]*' "$work/$f.log" | tail -n 1)
  # Fork mode: classify each crash input by replaying it alone. A crash whose innermost
  # frame outside the sanitizer runtime is in libhdf5 is the library's defect (a
  # warning; tests/fuzz/README.md); a crash in ppm or harness code fails the run. An
  # input that does not crash alone (libhdf5 state from earlier inputs) is a warning.
  crashed=0
  for a in "$work/$f"-crash-* "$work/$f"-oom-* "$work/$f"-leak-*; do
    [[ -f $a && ${#mode[@]} -gt 0 ]] || continue
    if "$exe" -rss_limit_mb=2048 -malloc_limit_mb=1048576 "$a" >"$work/replay.log" 2>&1; then
      echo "warning: $f: $(basename "$a") does not crash when run alone" >&2
      continue
    fi
    # The innermost frame that is either libhdf5 or ppm / harness code.
    top=$(grep -E '^ +#[0-9]+ ' "$work/replay.log" | grep -E 'libhdf5|ppm::|LLVMFuzzer' | head -n 1)
    dest=${PPM_FUZZ_ARTIFACTS:-$work}
    mkdir -p "$dest" && cp "$a" "$dest/" 2>/dev/null
    if [[ $top == *libhdf5* ]]; then
      echo "warning: $f: libhdf5 defect on $(basename "$a") (kept in $dest): ${top##* in }" >&2
    else
      grep -E 'ERROR|contract|runtime error|^ +#[0-9]+ ' "$work/replay.log" | head -n 12 >&2
      echo "FAIL: $f: crash input $dest/$(basename "$a") — fix, then add it to $kept/" >&2
      crashed=1
    fi
  done
  if ((${#mode[@]})); then
    # libFuzzer's fork mode exits 70 when its last job timed out; that and the classified
    # crashes above are all it can report.
    if ((crashed || (rc != 0 && rc != 70))); then
      echo "FAIL: $f exited $rc after ${execs:-?} executions" >&2
      failed=1
      continue
    fi
  fi
  new=$(find "$work/$f.new" -type f | wc -l)
  if ((rc != 0 && ${#mode[@]} == 0)); then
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
