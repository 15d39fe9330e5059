#!/usr/bin/env bash
# Issue 8: example 1 at the paper's resolution (20,000 points, dt = 1 s) against the
# straightforward baseline of the same code (refactorize every Newton iteration, one
# thread, UMFPACK, no predictor and no secant memory; since 2026-12-25: before, the
# baseline kept the default predictor). Runs the first STEPS steps of each (the paper's run has 2,000: before the
# crack starts the step cost is steady, so the per-step time extrapolates), prints a
# table and writes JSON. Usage:
#   tests/bench/example1_speedup.sh [BIN_DIR] [OUT_DIR]
# Environment: PPM_EX1_STEPS (optimized run, default 40), PPM_EX1_BASE_STEPS (baseline,
# default 4), PPM_EX1_THREADS (optimized run, default all cores), PPM_EX1_FRACTURE_FLOW
# (default false: at dt = 1 s fracture flow still breaks bonds far too early, issue 4).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$here/../..
bin=${1:-$root/build/release/tools}
out=${2:-$PWD/bench-ex1}
steps=${PPM_EX1_STEPS:-40}
base_steps=${PPM_EX1_BASE_STEPS:-4}
threads=${PPM_EX1_THREADS:-$(nproc)}
mkdir -p "$out"
scene=$root/examples/01-mode-i/scene.yaml
"$bin/ppm-pre" "$scene" -o "$out/model.h5" >"$out/pre.log" 2>&1
fields="output={every: 1000000, fields: [displacement, pressure, damage]}"
physics="physics={fluid: unsaturated, fracture_flow: ${PPM_EX1_FRACTURE_FLOW:-false}, inertia: false}"
"$bin/ppm-study" override "$scene" -o "$out/optimized.yaml" \
  --set "time={end: $steps, step: 1.0, beta3: 1.0}" --set "$fields" --set "$physics"
"$bin/ppm-study" override "$scene" -o "$out/baseline.yaml" \
  --set "time={end: $base_steps, step: 1.0, beta3: 1.0}" --set "$fields" --set "$physics" \
  --set "solver={newton: {rtol: 1.0e-6, max_iterations: 25, predictor: none, secant_memory: 0}, linear: umfpack, factorization: {reuse: none}}"
run() {  # run NAME THREADS: wall seconds per step after the first (set-up excluded)
  local name=$1 t=$2
  OPENBLAS_NUM_THREADS=$t "$bin/ppm-solve" "$out/$name.yaml" --model "$out/model.h5" \
    -o "$out/$name.h5" --threads "$t" -vv >"$out/$name.log" 2>&1
  # Step lines end with the step's wall time: "... broken 0 (+0)  1.234 s".
  grep -E "^\[debug\] step [0-9]+ " "$out/$name.log" | awk '{print $(NF-1)}' >"$out/$name.steps"
}
run optimized "$threads"
run baseline 1
# Ablation (PPM_EX1_ABLATION=1): the optimized run without the predictor, and without the
# predictor and the matrix-free GMRES (the session-8 settings), same threads and steps.
if [ "${PPM_EX1_ABLATION:-0}" = 1 ]; then
  "$bin/ppm-study" override "$out/optimized.yaml" -o "$out/no_predictor.yaml" \
    --set "solver={newton: {rtol: 1.0e-6, max_iterations: 25, predictor: none}, linear: umfpack}"
  "$bin/ppm-study" override "$out/optimized.yaml" -o "$out/assembled.yaml" \
    --set "solver={newton: {rtol: 1.0e-6, max_iterations: 25, predictor: none}, linear: umfpack, factorization: {matrix_free: false}}"
  run no_predictor "$threads"
  run assembled "$threads"
  for v in no_predictor assembled; do
    awk -v name="$v" 'NR>1{s+=$1; n++} END{printf "ablation %s: %.3f s per later step (%d steps)\n", name, s/n, n}' "$out/$v.steps"
  done
fi
stats() {  # first-step seconds, mean of the rest
  awk 'NR==1{f=$1} NR>1{s+=$1; n++} END{printf "%.3f %.3f %d\n", f, (n ? s/n : f), NR}' "$1"
}
read -r o_first o_mean o_n < <(stats "$out/optimized.steps")
read -r b_first b_mean b_n < <(stats "$out/baseline.steps")
grep "done:" "$out/optimized.log" | sed 's/.*done: /optimized: /'
grep "done:" "$out/baseline.log" | sed 's/.*done: /baseline:  /'
awk -v of="$o_first" -v om="$o_mean" -v on="$o_n" -v bf="$b_first" -v bm="$b_mean" -v bn="$b_n" \
  -v th="$threads" -v out="$out/summary.json" 'BEGIN {
  o2000 = of + 1999 * om; b2000 = bf + 1999 * bm;
  printf "| run | threads | steps | first step [s] | later steps [s/step] | 2,000 steps (extrapolated) |\n";
  printf "|---|---|---|---|---|---|\n";
  printf "| baseline (reuse none) | 1 | %d | %.2f | %.2f | %.0f min |\n", bn, bf, bm, b2000 / 60;
  printf "| optimized (krylov reuse) | %d | %d | %.2f | %.2f | %.0f min |\n", th, on, of, om, o2000 / 60;
  printf "speed-up per later step: %.1fx; over 2,000 steps: %.1fx\n", bm / om, b2000 / o2000;
  printf "{\"baseline_step_s\": %.4f, \"optimized_step_s\": %.4f, \"baseline_first_s\": %.3f, \"optimized_first_s\": %.3f, \"threads\": %d, \"speedup_step\": %.3f, \"speedup_2000\": %.3f}\n", bm, om, bf, of, th, bm / om, b2000 / o2000 > out;
}'
