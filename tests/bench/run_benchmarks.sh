#!/usr/bin/env bash
# Issue 8 benchmark run: one command, JSON + table. Usage:
#   tests/bench/run_benchmarks.sh [BUILD_DIR] [OUT_DIR]
# BUILD_DIR (default build-perf) must hold tests/bench/bench_perf (configure with
# -DPPM_BUILD_BENCHMARKS=ON, build target bench_perf). LAMMPS (Debian `lammps`,
# tools/install-deps --bench) is run on the same 125k-point 3D lattice when `lmp` exists.
# Sizes can be trimmed by environment: PPM_BENCH_2D, PPM_BENCH_3D (points per axis),
# PPM_BENCH_STEP (2D step sweep), PPM_BENCH_SOLVER3D, PPM_BENCH_PRECOND
# (DIM:N:M:R,R,... per run). Every section has a time limit
# (PPM_BENCH_LIMIT seconds, default 240) so the whole run stays bounded.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-$here/../../build-perf}
out=${2:-$PWD/bench-out}
bench=$build/tests/bench/bench_perf
limit=${PPM_BENCH_LIMIT:-240}
mkdir -p "$out"
raw=$out/raw.jsonl
: >"$raw"
[[ -x $bench ]] || { echo "run_benchmarks: $bench not built" >&2; exit 2; }

emit() {  # section label, then the command; appends {"section":..,"result":..} lines
  local section=$1; shift
  local t0=$SECONDS res
  if res=$(timeout "$limit" "$@" 2>>"$out/stderr.log"); then
    echo "{\"section\": \"$section\", \"result\": $res}" >>"$raw"
  else
    echo "{\"section\": \"$section\", \"failed\": \"$* (rc $?, limit ${limit}s)\"}" >>"$raw"
  fi
  echo "run_benchmarks: $section $* ($((SECONDS - t0)) s)" >&2
}

emit machine "$bench" machine
for n in ${PPM_BENCH_2D:-100 224 316 500 708}; do
  emit residual "$bench" residual 2 "$n" correspondence
done
for n in ${PPM_BENCH_3D:-22 37 50 80}; do
  if [[ $n == 50 ]]; then
    emit residual "$bench" residual 3 "$n" correspondence ordinary
  else
    emit residual "$bench" residual 3 "$n" correspondence
  fi
done
for spec in "2 100" "2 224" "3 14"; do
  for t in 1 2; do emit tangent "$bench" tangent $spec $t; done
done
# The solve path's cost (predictor off: with it this linear ramp converges at the predicted
# state from step 2 on and the step costs a few residuals).
for n in ${PPM_BENCH_STEP:-100 141 200 283}; do
  emit step "$bench" step "$n" 2 4 auto none
done
for spec in ${PPM_BENCH_SOLVER3D:-12:1 16:0}; do
  emit solver3d "$bench" solver3d "${spec%%:*}" 2 "${spec##*:}"
done
# pcg_bond's preconditioner radius (docs/numerics.md, "Bond preconditioner"): the whole
# delta stencil against the short bonds, 3D and 2D at m = 3 and 3D at m = 5.
for spec in ${PPM_BENCH_PRECOND:-3:20:3:3,1.75,1.5 2:141:3:3,1.75 3:14:5:5,1.75}; do
  IFS=: read -r pdim pn pm pr <<<"$spec"
  emit precond "$bench" precond "$pdim" "$pn" 1 "$pm" ${pr//,/ }
done

# LAMMPS peri/lps: 50^3 = 125k points, horizon 3.05 d; one process, then two MPI ranks
# (the Debian build has no OpenMP package), Pair time per force evaluation.
if command -v lmp >/dev/null; then
  steps=${PPM_BENCH_LAMMPS_STEPS:-3}
  for np in 1 2; do
    log=$out/lammps-np$np.log
    if [[ $np == 1 ]]; then cmd=(lmp); else
      cmd=(mpirun --allow-run-as-root --oversubscribe -np 2 lmp); fi
    if timeout "$limit" "${cmd[@]}" -in "$here/lammps/peri_lps.in" -var n 50 -var steps "$steps" \
      -log none >"$log" 2>&1; then
      pair=$(awk '/^Loop time/{n++} /^Pair/{if (n==2) print $5}' "$log")
      echo "{\"section\": \"lammps\", \"result\": {\"ranks\": $np, \"steps\": $steps, \"pair_s\": ${pair:-null}, \"atoms\": ${natoms:-null}}}" >>"$raw"
    else
      echo "{\"section\": \"lammps\", \"failed\": \"lmp np $np\"}" >>"$raw"
    fi
    echo "run_benchmarks: lammps np $np" >&2
  done
fi

python3 "$here/summarize.py" "$raw" "$out/summary.json" | tee "$out/summary.txt"
