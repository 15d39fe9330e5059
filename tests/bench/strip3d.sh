#!/usr/bin/env bash
# Issue 3 benchmark: steady crack growth in a 3D periodic slab, the ordinary model at m = 3
# and the correspondence model at m = 3 and 4
# (FractureEnergy.DISABLED_SteadyCrackGrowth3DOrdinary in
# tests/verification/test_fracture_energy.cpp: too slow for the suite). Usage:
#   tests/bench/strip3d.sh [BUILD_DIR] [THREADS] [m5]
# (m5: the correspondence model at m = 5 instead, FractureEnergy.DISABLED_SteadyCrackGrowth3DCorrespondenceM5)
# What it measured is in the test's comment (tests/verification/test_fracture_energy.cpp):
# 2026-12-24: the ordinary model arrests with grips of one row and breaks along the grip
# edges with grips of delta (m = 3: 250 s at 1 thread); the correspondence model runs
# straight: D = 1.188 G_c da at m = 3, 1.099 at m = 4 and 1.054 at m = 5 (4m rows; 132 s,
# 1,768 s and 6,733 s).
set -euo pipefail
build=${1:-build/release}
export OMP_NUM_THREADS=${2:-2}
export PPM_TEST_THREADS=$OMP_NUM_THREADS  # SceneRun reads it (the library default is 1)
filter='FractureEnergy.DISABLED_SteadyCrackGrowth3DOrdinary'
[[ ${3:-} == m5 ]] && filter='FractureEnergy.DISABLED_SteadyCrackGrowth3DCorrespondenceM5'
exec "$build/tests/verification/test_verification_long" --gtest_also_run_disabled_tests \
  --gtest_filter="$filter"
