#!/usr/bin/env bash
# Example 3's initial-suction study (paper Figs. 27-29: 50, 100, 200 kPa, each with the
# initial effective stress of zero total stress, sigma'_0 = -S(s_0) s_0) and permeability
# study (Figs. 30-32: k = 1e-15, 1e-14, 1e-13 m^2), on the smoke run's set-up (d = 2.5 mm,
# vertical compression to 2.325 mm in 30 steps of 100 s, fracture flow on: at the scene's
# diagonal load nothing breaks, README "Why the smoke run is not the scene at lower
# resolution"). Each study as three damage panels, three pressure panels (t = 3,000 s) and
# the overlaid loading curves. The base run (50 kPa, 1e-15 m^2) is shared.
# Usage: examples/03-wing-cracks/studies.sh [OUT] (default out/03-wing-cracks-studies);
# BIN=DIR for the tools (default build/release/tools), THREADS=N (default 2).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
source "$root/examples/common.sh"
bin=${BIN:-$root/build/release/tools}
out=${1:-$root/out/03-wing-cracks-studies}
mkdir -p "$out"
run() {  # NAME KEY=VALUE...
  local name=$1 sets=()
  shift
  for kv in "$@"; do sets+=(--set "$kv"); done
  study_run "$name" --smoke "${sets[@]}"
}
run base
run suction-100kPa initial.suction=1.0e5
run suction-200kPa initial.suction=2.0e5
run k-1e-14 materials.soil.fluid.permeability=1.0e-14
run k-1e-13 materials.soil.fluid.permeability=1.0e-13
figures() {  # PREFIX TITLE "LABEL1|LABEL2|LABEL3" RUN...
  study_draws || return 0
  study_panels "$1" "$2" "$3" "350 600" "${@:4}"
  "$bin/ppm-post" plot "${study_files[@]}" --labels "${study_labels[@]}" --y reaction/top:1 \
    --x-scale 7.75e-4 --y-scale -1e-3 --xlabel "grip displacement [mm]" \
    --ylabel "compressive load [kN/m]" --title "$2: loading curves" -o "$out/$1-load.svg"
}
figures suction "initial suction study" "50 kPa|100 kPa|200 kPa" base suction-100kPa \
  suction-200kPa
figures permeability "permeability study" "k = 1e-15 m^2|k = 1e-14 m^2|k = 1e-13 m^2" base \
  k-1e-14 k-1e-13
for r in base suction-100kPa suction-200kPa k-1e-14 k-1e-13; do
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(sys.argv[2], d['peak_load'], d['broken_bonds'], d.get('crack_length'), d['dissipated_energy'], d['newton_mech'], d['newton_flow'], d['water_balance'])" \
    "$out/$r/summary.json" "$r"
done
echo "figures in $out" >&2
