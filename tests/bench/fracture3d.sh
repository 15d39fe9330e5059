#!/usr/bin/env bash
# 3D fracture with the correspondence model at a size the tests cannot afford (issue 3):
# a block of N x N/2 x N points (d = 1 mm, horizon m d) with an edge crack through its
# thickness on the mid-height plane, to a third of its length; the bottom layer clamped,
# the top layer pulled up (mode I, x and y held), quasi-static, energy-based breakage with
# the lattice-calibrated w_cr and staggered re-solves, the bond-preconditioned CG
# (`linear: pcg_bond`: the 2 delta correspondence tangent is too dense to factor in 3D).
# The top displacement is ramped through the opening at which a long crack's energy
# release rate reaches G_c (clamped block: G = M Delta^2 / (2 H), M = K + 4G/3).
# Usage: tests/bench/fracture3d.sh [BUILD_DIR] [OUT_DIR] [N] [M] [THREADS] [MODEL]
#   defaults: build-perf (any build with tools/ppm-solve), ./bench-out, 24, 3, 2,
#   correspondence_elastic (or ordinary_elastic).
# Writes OUT_DIR/fracture3d-N<N>-m<M>/{scene.yaml,results.h5,history.csv,summary.json};
# the summary: points, bonds, steps, Newton / linear iterations, factorizations, broken
# pairs, the peak reaction and the opening at it (in units of the critical opening), and,
# once the block has separated, the dissipated energy D against G_c times the ligament
# area; wall time, time per step and the peak resident memory (/usr/bin/time).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(realpath -m "${1:-$here/../../build-perf}")
out=$(realpath -m "${2:-$PWD/bench-out}")
n=${3:-24}
m=${4:-3}
threads=${5:-2}
model=${6:-correspondence_elastic}
solve=$build/tools/ppm-solve
post=$build/tools/ppm-post
[[ -x $solve && -x $post ]] || { echo "fracture3d: $solve or $post not built" >&2; exit 2; }
[[ $n =~ ^[0-9]+$ && $n -ge 8 && $m =~ ^[0-9]+$ && $m -ge 2 ]] ||
  { echo "fracture3d: N must be an integer >= 8 and M >= 2" >&2; exit 2; }
dir=$out/fracture3d-N$n-m$m-$model
mkdir -p "$dir"
cd "$dir"

read -r lx ly lz a0 dc zc yhi ztop <<<"$(python3 - "$n" <<'EOF'
import math, sys
n = int(sys.argv[1]); d = 1e-3
lx, ly, lz = n * d, (n // 2) * d, n * d
K, G, Gc = 1.0e9, 0.6e9, 1.0
M = K + 4 * G / 3
span = lz - d  # between the cell centres of the top and bottom layers
dc = span * math.sqrt(2 * Gc / (M * lz))
print(lx, ly, lz, lx / 3, dc, lz / 2, ly + d, lz - 1.01 * d)
EOF
)"
cat >scene.yaml <<EOF
# Written by tests/bench/fracture3d.sh (N = $n, m = $m, $model).
ppm: 1
dimension: 3
geometry:
  domain: {box: {min: [0, 0, 0], max: [$lx, $ly, $lz]}}
  spacing: 0.001
  horizon_ratio: $m
  cracks:
    - {name: notch, polygon: [[-0.001, -0.001, $zc], [$a0, -0.001, $zc], [$a0, $yhi, $zc], [-0.001, $yhi, $zc]]}
  sets:
    bottom: {box: {min: [-1, -1, -1], max: [2, 2, 0.00101]}}
    top: {box: {min: [-1, -1, $ztop], max: [2, 2, 2]}}
materials:
  rock:
    model: $model
    bulk_modulus: 1.0e9
    shear_modulus: 0.6e9
    solid_density: 2000
    porosity: 0.0
    fracture: {energy_release_rate: 1.0, calibrate_on_lattice: true}
physics: {fluid: none, inertia: false}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0, z: 0}}
  - {set: top, displacement: {x: 0, y: 0, z: "$dc*t"}}
time: {end: 1.6, step: 0.05, staggered: true}
solver: {newton: {rtol: 1.0e-8, max_iterations: 30}, linear: pcg_bond, threads: $threads}
output: {every: 4, fields: [displacement, damage, dissipated_energy, broken], checkpoint_minutes: 0}
EOF

t0=$(date +%s.%N)
/usr/bin/time -v -o time.txt "$solve" scene.yaml -o results.h5 --threads "$threads" >solve.log 2>&1 ||
  { tail -n 20 solve.log >&2; echo "fracture3d: ppm-solve failed" >&2; exit 1; }
t1=$(date +%s.%N)
"$post" history results.h5 -o history.csv
"$post" info results.h5 >info.txt
python3 - "$n" "$m" "$threads" "$t0" "$t1" "$model" <<'EOF' | tee summary.json
import csv, json, re, sys
n, m, threads = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
wall = float(sys.argv[5]) - float(sys.argv[4])
rows = list(csv.DictReader(open("history.csv")))
col = lambda k: [float(r[k]) for r in rows]
rss = None
for line in open("time.txt"):
    if "Maximum resident set size" in line:
        rss = int(line.split(":")[1]) / 1024.0
info = open("info.txt").read()
def grab(pattern):
    g = re.search(pattern, info)
    return int(g.group(1)) if g else None
d, gc = 1e-3, 1.0
lx, ly = n * d, (n // 2) * d
t, fz = col("time"), col("reaction_top_z")
peak = max(range(len(fz)), key=lambda k: fz[k])
D = col("dissipated_energy_total")
# Separated when the top's reaction has fallen to 1e-6 of its peak: the crack has cut the
# whole ligament (lx - a0) x ly, and D / (G_c ligament) is the fracture energy's check.
separated = abs(fz[-1]) < 1e-6 * fz[peak]
ligament = (lx - lx / 3) * ly
out = {
    "benchmark": "fracture3d", "points": grab(r"points\D*(\d+)"), "bonds": grab(r"bonds\D*(\d+)"),
    "n": n, "m": m, "model": sys.argv[6], "threads": threads, "steps": len(rows),
    "newton_iterations": sum(col("newton_iterations_mech")),
    "linear_iterations": sum(col("linear_iterations")),
    "factorizations": sum(col("factorizations")),
    "broken_pairs": col("broken_bonds")[-1],
    "peak_reaction_N": fz[peak], "opening_at_peak_over_critical": t[peak],
    "separated": separated, "dissipated_energy_J": D[-1],
    "dissipated_over_gc_ligament": D[-1] / (gc * ligament) if separated else None,
    "wall_s": wall, "s_per_step": wall / max(len(rows), 1), "peak_rss_mib": rss,
}
print(json.dumps(out, indent=1))
EOF
