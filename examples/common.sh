# Shared by examples/NN-*/run.sh: option parsing and the pre -> solve -> post pipeline.
# A run.sh sets `here`, defines smoke_overrides/paper_overrides (arrays of KEY=VALUE
# scene overrides, applied with `ppm-study override`) and calls `main "$@"`.
#   run.sh [--smoke | --paper] [--no-fracture-flow] [--split NAME] [--rule tensile|paper]
#          [--out DIR] [--bin DIR] [--threads N] [--set KEY=VALUE ...]
# --smoke      seconds to a minute (the tests run it); --paper the paper's resolution.
# Without either: the base scene as written (the paper's parameters).
# Fracture flow is on (the paper's model, as the scenes); --no-fracture-flow turns it off
# (bulk flow only; fracture_pressure/aperture leave output.fields). --split sets
# physics.split (undrained, fixed_stress, drained); --rule the breakage rule.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)

run_pipeline() {  # run_pipeline SCENE OUT: pre, solve, post, summary.json
  local scene=$1 out=$2
  mkdir -p "$out"
  "$bin/ppm-pre" "$scene" -o "$out/model.h5" > "$out/pre.log" 2>&1
  "$bin/ppm-solve" "$scene" --model "$out/model.h5" -o "$out/results.h5" \
    ${threads:+--threads "$threads"} 2>&1 | tee "$out/solve.log" | grep -E "done:|error" >&2 || true
  [[ -f "$out/results.h5" ]] || { echo "run.sh: ppm-solve failed, see $out/solve.log" >&2; return 1; }
  "$bin/ppm-post" history "$out/results.h5" -o "$out/history.csv"
  "$bin/ppm-post" energy "$out/results.h5" -o "$out/energy.csv"
  if "$bin/ppm-post" info "$out/results.h5" | grep -q "reaction/"; then
    "$bin/ppm-post" load-curve "$out/results.h5" -o "$out/load_curve.csv"
  fi
  "$bin/ppm-post" crack-path "$out/results.h5" -o "$out/cracks.json" --tips "$out/tips.csv"
  "$bin/ppm-study" summary "$out/results.h5" --cracks "$out/cracks.json" -o "$out/summary.json"
  if "$bin/ppm-post" --help | grep -q '^  render'; then
    "$bin/ppm-post" render "$out/results.h5" --field damage --deformed --scale 50 \
      -o "$out/damage.png" || true
    "$bin/ppm-post" render "$out/results.h5" --field pressure --units kPa --deformed \
      --scale 50 -o "$out/pressure.png" || true
  fi
}

# Studies (NN-name/studies.sh, which set `here`, `out` and `bin`): study_run NAME ARGS...
# runs run.sh ARGS into $out/NAME unless that case has a summary.json already;
# study_panels PREFIX TITLE "L1|L2|L3" "W H" RUN... draws the runs' last steps as labelled
# damage and pressure panels ($out/PREFIX-damage.png, -pressure.png) and leaves the files
# and labels in study_files / study_labels for the study's own plots; study_draws tells
# whether the build can draw at all (without VTK the studies only run).
study_run() {
  local name=$1
  shift
  [[ -f $out/$name/summary.json ]] && return 0
  "$here/run.sh" --out "$out/$name" --bin "$bin" --threads "${THREADS:-2}" "$@" > /dev/null
}
study_draws() {  # whether this build's ppm-post draws (render and plot need VTK)
  "$bin/ppm-post" --help | grep -q '^  render'
}
study_panels() {
  local prefix=$1 title=$2 size=$4
  IFS='|' read -r -a study_labels <<< "$3"
  shift 4
  study_files=()
  for r in "$@"; do study_files+=("$out/$r/results.h5"); done
  # shellcheck disable=SC2086 # size is "W H"
  "$bin/ppm-post" render "${study_files[@]}" --labels "${study_labels[@]}" --field damage \
    --size $size --title "$title: damage" -o "$out/$prefix-damage.png"
  # shellcheck disable=SC2086
  "$bin/ppm-post" render "${study_files[@]}" --labels "${study_labels[@]}" --field pressure \
    --units kPa --size $size --title "$title: pressure" -o "$out/$prefix-pressure.png"
}

main() {
  local mode=base fracture_flow=true rule= split= extra=()
  out= bin=${PPM_BIN:-$root/build/release/tools} threads=
  while [[ $# -gt 0 ]]; do
    case $1 in
      --smoke) mode=smoke ;;
      --paper) mode=paper ;;
      --fracture-flow) fracture_flow=true ;;
      --no-fracture-flow) fracture_flow=false ;;
      --split) split=$2; shift ;;
      --rule) rule=$2; shift ;;
      --out) out=$2; shift ;;
      --bin) bin=$2; shift ;;
      --threads) threads=$2; shift ;;
      --set) extra+=("$2"); shift ;;
      -h|--help) sed -n '2,10p' "$root/examples/common.sh" | sed 's/^# \{0,1\}//'; return 0 ;;
      *) echo "run.sh: unknown option '$1'" >&2; return 2 ;;
    esac
    shift
  done
  out=${out:-$root/out/$(basename "$here")-$mode}
  local o=()
  case $mode in
    smoke) o+=("${smoke_overrides[@]}") ;;
    paper) o+=("${paper_overrides[@]}") ;;
  esac
  if [[ $fracture_flow == false ]]; then
    o+=(physics.fracture_flow=false
        "output.fields=[displacement, pressure, saturation, damage, dissipated_energy, broken]")
  fi
  [[ -n $split ]] && o+=("physics.split=$split")
  [[ -n $rule ]] && o+=("materials.soil.fracture.rule=$rule")
  o+=("${extra[@]}")
  mkdir -p "$out"
  local args=()
  for kv in "${o[@]}"; do args+=(--set "$kv"); done
  "$bin/ppm-study" override "$here/scene.yaml" "${args[@]}" -o "$out/scene.yaml"
  local t0=$SECONDS
  run_pipeline "$out/scene.yaml" "$out"
  echo "== $(basename "$here") ($mode): $((SECONDS - t0)) s; outputs in $out" >&2
  cat "$out/summary.json"
}
