#!/usr/bin/env bash
# Example 2's delta study (paper Figs. 17-19: delta = 1.5, 1.2, 0.9 mm at m = 3) and m study
# (Figs. 20-22: m = 2, 3, 4 at delta = 1.5 mm), each as three damage panels, three pressure
# panels, the overlaid loading curves and the crack paths of the three runs overlaid (Figs.
# 19, 22) on the damage of the finest. The runs load to u_x = 4e-2 mm (t = 40 s, dt = 0.5 s:
# at the paper's 3e-2 mm the crack has barely started at these sizes, README "Paper
# resolution") with bulk flow only.
# Usage: examples/02-mode-ii/studies.sh [OUT] (default out/02-mode-ii-studies); BIN=DIR for
# the tools (default build/release/tools), THREADS=N (default 2).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
source "$root/examples/common.sh"
bin=${BIN:-$root/build/release/tools}
out=${1:-$root/out/02-mode-ii-studies}
mkdir -p "$out"
run() {  # NAME SPACING M
  study_run "$1" --no-fracture-flow --set "time={end: 40, step: 0.5, beta3: 1.0}" \
    --set output.every=10 --set geometry.spacing="$2" --set geometry.horizon_ratio="$3"
}
run delta-1.5mm 5.0e-4 3  # also the m study's m = 3
run delta-1.2mm 4.0e-4 3
run delta-0.9mm 3.0e-4 3
run m2 7.5e-4 2
run m4 3.75e-4 4
figures() {  # PREFIX TITLE "LABEL1|LABEL2|LABEL3" RUN...  (the last run: the finest)
  study_draws || return 0
  study_panels "$1" "$2" "$3" "500 400" "${@:4}"
  "$bin/ppm-post" plot "${study_files[@]}" --labels "${study_labels[@]}" --y reaction/top:0 \
    --x-scale 1e-3 --y-scale 1e-3 --xlabel "u_x [mm]" --ylabel "reaction [kN/m]" \
    --title "$2: loading curves" -o "$out/$1-load.svg"
  # The paths on the finest run's damage, zoomed on the notch tip (40, 30) mm.
  "$bin/ppm-post" render "${study_files[-1]}" --field damage --size 700 700 \
    --window 0.036 0.046 0.024 0.034 --crack-paths "${study_files[@]}" \
    --crack-labels "${study_labels[@]}" --title "$2: crack paths" -o "$out/$1-paths.png"
}
figures delta "delta study, m = 3" "delta = 1.5 mm|delta = 1.2 mm|delta = 0.9 mm" \
  delta-1.5mm delta-1.2mm delta-0.9mm
figures m "m study, delta = 1.5 mm" "m = 2|m = 3|m = 4" m2 delta-1.5mm m4
for r in delta-1.5mm delta-1.2mm delta-0.9mm m2 m4; do
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(sys.argv[2], d['peak_load'], d['broken_bonds'], d.get('crack_length'), d['dissipated_energy'], d['newton_mech'], d['newton_flow'])" \
    "$out/$r/summary.json" "$r"
done
echo "figures in $out" >&2
