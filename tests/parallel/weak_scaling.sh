#!/usr/bin/env bash
# Weak scaling of the distributed path (docs/parallel.md): the same number of points per
# rank on 1 and 2 ranks, time per step, ghost points, and bytes received per step per rank
# by the ghost refreshes (our VecScatters) and in all of PETSc's messages (-log_view).
# Usage: tests/parallel/weak_scaling.sh [BUILD_DIR] [COLUMNS_PER_RANK] [ROWS] [STEPS]
set -euo pipefail
build=${1:-build}
cols=${2:-100}
rows=${3:-100}
steps=${4:-3}
bench="$build/tests/parallel/bench_weak"
[[ -x "$bench" ]] || { echo "no $bench (configure with PETSc: PPM_WITH_MPI)" >&2; exit 2; }
flags=(--oversubscribe --allow-run-as-root)
export OMP_NUM_THREADS=1
for linear in direct cg; do
  for np in 1 2; do
    log=$(mktemp)
    line=$(PETSC_OPTIONS="-log_view :$log" mpirun -np "$np" "${flags[@]}" "$bench" \
      "$cols" "$rows" "$steps" "$linear")
    # -log_view: "MPI Msg Len (bytes):  max  ratio  avg  total" over the run (setup, the
    # factorization or GAMG setup and every solve included), per rank.
    msg=$(awk -v s="$steps" '/^MPI Msg Len/ {printf "%.0f", $5 / s; exit}' "$log")
    rm -f "$log"
    echo "$line petsc_bytes_per_step_rank=${msg:-0}"
  done
done
