#!/usr/bin/env bash
# Issue 3 benchmark: steady crack growth in a 3D periodic slab with the ordinary model at
# m = 2 and 3 (FractureEnergy.DISABLED_SteadyCrackGrowth3DOrdinary in
# tests/verification/test_fracture_energy.cpp: too slow for the suite). Usage:
#   tests/bench/strip3d.sh [BUILD_DIR] [THREADS]
# Measured 2026-12-22 (2 threads): m = 2 (2,160 points, 44 s): first breakage at 0.91
# Delta_c, then the crack turns at the pre-crack tip instead of running (no steady window);
# m = 3 (6,804 points, 3.1 GB): > 10 min (the LPS tangent is refactorized every iteration).
# With linear: pcg_bond, matrix-free (session 9, same machine): m = 2 in 7.1 s, m = 3 in
# 542 s at 0.82 GB; first breakage at 0.91 / 0.80 Delta_c, and at both m the crack leaves
# the mid-plane band (tip on the line at 0.26 / 0.31 L when the load reaches 1.27 / 1.25
# Delta_c): no steady window, no samples. The crack does not turn: it arrests after its
# first layer of bonds (the crossing bonds ahead carry 3/4 of w_cr at G = 1.6 G_c). The
# correspondence model on the same slab at m = 3 (run last) does run: 108 samples,
# D / (G_c da) = 1.225, bonds 1.043, running load 1.244 G_c (670 s), as the 2D m = 3 strip;
# at m = 2 it arrests too (G = 1.51 G_c).
set -euo pipefail
build=${1:-build/release}
export OMP_NUM_THREADS=${2:-2}
exec "$build/tests/verification/test_verification_long" --gtest_also_run_disabled_tests \
  --gtest_filter='FractureEnergy.DISABLED_SteadyCrackGrowth3DOrdinary'
