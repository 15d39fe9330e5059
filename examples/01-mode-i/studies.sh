#!/usr/bin/env bash
# Example 1's delta study (paper Figs. 8-10: delta = 11.3, 7.5, 6 mm at m = 3) and m study
# (Figs. 11-13: m = 2, 3, 4 at delta = 7.5 mm), each as one figure of three damage panels,
# one of three pressure panels and the overlaid loading curves. The runs use the smoke
# run's loading schedule (dt = 50 s to t = 4,000 s, u_y = 9.4e-2 mm: the crack starts near
# 3,000 s at these sizes, README "Why the crack starts later") and bulk flow only.
# Usage: examples/01-mode-i/studies.sh [OUT] (default out/01-mode-i-studies); BIN=DIR for
# the tools (default build/release/tools), THREADS=N (default 2).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
source "$root/examples/common.sh"
bin=${BIN:-$root/build/release/tools}
out=${1:-$root/out/01-mode-i-studies}
mkdir -p "$out"
run() {  # NAME SPACING M
  study_run "$1" --no-fracture-flow --set time.end=4000 --set time.step=50 \
    --set output.every=10 --set geometry.spacing="$2" --set geometry.horizon_ratio="$3"
}
run delta-11.3mm 3.77e-3 3
run delta-7.5mm 2.5e-3 3  # also the m study's m = 3
run delta-6mm 2.0e-3 3
run m2 3.75e-3 2
run m4 1.875e-3 4
figures() {  # PREFIX TITLE "LABEL1|LABEL2|LABEL3" RUN...
  study_draws || return 0
  study_panels "$1" "$2" "$3" "500 500" "${@:4}"
  "$bin/ppm-post" plot "${study_files[@]}" --labels "${study_labels[@]}" --y reaction/top:1 \
    --x-scale 2.35e-5 --y-scale 1e-3 --xlabel "u_y [mm]" --ylabel "reaction [kN/m]" \
    --title "$2: loading curves" -o "$out/$1-load.svg"
}
figures delta "delta study, m = 3" "delta = 11.3 mm|delta = 7.5 mm|delta = 6 mm" \
  delta-11.3mm delta-7.5mm delta-6mm
figures m "m study, delta = 7.5 mm" "m = 2|m = 3|m = 4" m2 delta-7.5mm m4
for r in delta-11.3mm delta-7.5mm delta-6mm m2 m4; do
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(sys.argv[2], d['peak_load'], d['broken_bonds'], d.get('crack_length'), d['dissipated_energy'], d['newton_mech'], d['newton_flow'])" \
    "$out/$r/summary.json" "$r"
done
echo "figures in $out" >&2
