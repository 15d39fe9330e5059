#!/usr/bin/env bash
# Builds examples/01-mode-i/probe_tip_energy.cpp by hand against a build tree and runs it on
# example 1 with scene overrides (README "Why the crack starts later than in the paper").
# Needs BUILD_DIR's libraries and tools: cmake --build BUILD_DIR --target ppm-solve ppm-pre
# ppm-study. Rebuilds the probe when its source or a library is newer (a probe linked
# against libraries built from other headers crashes at exit).
#   probe.sh BUILD_DIR OUT_DIR DT T_END EVERY THREADS [KEY=VALUE ...]
# e.g. probe.sh build/h-frac /tmp/p5 20 4000 5 2 geometry.spacing=5e-3
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
b=$(cd "$1" && pwd) out=$2 dt=$3 tend=$4 every=$5 threads=$6
shift 6
mkdir -p "$out"
probe=$b/probe_tip_energy
L=$b/libppm
if [[ ! -x $probe || $root/examples/01-mode-i/probe_tip_energy.cpp -nt $probe ||
      -n $(find "$L" -name '*.a' -newer "$probe") ]]; then
  g++ -O2 -std=c++20 -fopenmp -I"$root/libppm" -I"$b/generated/ppm" -isystem /usr/include/eigen3 \
    "$root/examples/01-mode-i/probe_tip_energy.cpp" -o "$probe" \
    -Wl,-rpath,/usr/lib/x86_64-linux-gnu/hdf5/serial \
    $L/simulation/libppm_simulation.a $L/io/libppm_io.a $L/solver/libppm_solver.a \
    $L/physics/libppm_physics.a $L/material/libppm_material.a \
    $L/discretization/libppm_discretization.a $L/linalg/libppm_linalg.a $L/core/libppm_core.a \
    /usr/lib/x86_64-linux-gnu/libyaml-cpp.so.0.7.0 /usr/lib/x86_64-linux-gnu/hdf5/serial/libhdf5.so \
    -lcholmod -lumfpack -lamd -lcolamd -lcamd -lccolamd -lsuitesparseconfig -ldl -lpthread
fi
args=(physics.fracture_flow=false "output.fields=[displacement, pressure, damage, broken]")
for kv in "$@"; do args+=("$kv"); done
sets=()
for kv in "${args[@]}"; do sets+=(--set "$kv"); done
"$b/tools/ppm-study" override "$here/scene.yaml" "${sets[@]}" -o "$out/scene.yaml"
cp "$here/plate.geo" "$out/" 2>/dev/null || true
"$b/tools/ppm-pre" "$out/scene.yaml" -o "$out/model.h5" > "$out/pre.log" 2>&1
"$probe" "$out/scene.yaml" "$out/model.h5" "$dt" "$tend" "$every" "$threads" | tee "$out/probe.txt"
