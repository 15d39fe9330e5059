#!/usr/bin/env bash
# Issue 3 benchmark: steady crack growth in a 3D periodic slab with the ordinary model at
# m = 2 and 3 (FractureEnergy.DISABLED_SteadyCrackGrowth3DOrdinary in
# tests/verification/test_fracture_energy.cpp: too slow for the suite). Usage:
#   tests/bench/strip3d.sh [BUILD_DIR] [THREADS]
# What it measured is in the test's comment (tests/verification/test_fracture_energy.cpp):
# 2026-12-24: the ordinary model arrests with grips of one row and breaks along the grip
# edges with grips of delta (m = 2, 3; pcg_bond, matrix-free: m = 2 in 8 s, m = 3 in 250 s
# at 1 thread); the correspondence model runs straight at m = 3 (D = 1.225 G_c da, 670 s).
set -euo pipefail
build=${1:-build/release}
export OMP_NUM_THREADS=${2:-2}
exec "$build/tests/verification/test_verification_long" --gtest_also_run_disabled_tests \
  --gtest_filter='FractureEnergy.DISABLED_SteadyCrackGrowth3DOrdinary'
