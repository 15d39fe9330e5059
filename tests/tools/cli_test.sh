#!/usr/bin/env bash
# Command-line contract tests of ppm-pre / ppm-solve / ppm-post (design §3).
# Usage: cli_test.sh BIN_DIR SOURCE_DIR CASE
set -uo pipefail
bin=$1 src=$2 case=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

expect_code() {  # expected-code command...
  local want=$1; shift
  "$@" >"$work/out" 2>"$work/err"
  local got=$?
  [[ $got == "$want" ]] || { cat "$work/err" >&2; fail "$* exited $got, expected $want"; }
}

case "$case" in
  help)
    for t in ppm-pre ppm-solve ppm-post; do
      expect_code 0 "$bin/$t" --help
      grep -qi "usage" "$work/out" || fail "$t --help prints no usage"
      expect_code 0 "$bin/$t" --version
      grep -q "^$t [0-9]" "$work/out" || fail "$t --version prints '$(cat "$work/out")'"
    done
    expect_code 2 "$bin/ppm-solve" --no-such-flag x.yaml
    ;;
  malformed)
    # Every malformed scene: exit 2 and each expected "line key" pair in the messages.
    n=0
    for f in "$src"/tests/scenes/malformed/*.yaml; do
      expect_code 2 "$bin/ppm-solve" --check "$f"
      while read -r _ _ line key; do
        pattern=": $key: "
        [[ $key == "-" ]] && pattern=": "  # a problem without a key (empty file, bad YAML)
        grep -F "$(basename "$f"):$line:" "$work/err" | grep -qF "$pattern" ||
          { cat "$work/err" >&2; fail "$f: no diagnostic for line $line key $key"; }
      done < <(grep '^# expect:' "$f")
      n=$((n + 1))
    done
    ((n >= 30)) || fail "only $n malformed scenes"
    ;;
  check-roundtrip)
    # --check prints the resolved scene; that text is a valid scene again, unchanged.
    for f in "$src"/tests/scenes/valid/*.yaml; do
      expect_code 0 "$bin/ppm-solve" --check "$f"
      cp "$work/out" "$work/resolved.yaml"
      (cd "$(dirname "$f")" && "$bin/ppm-solve" --check "$work/resolved.yaml" >"$work/out2" 2>"$work/err") ||
        { cat "$work/err" >&2; fail "resolved scene of $f does not validate"; }
      cmp -s "$work/resolved.yaml" "$work/out2" || fail "resolved scene of $f is not a fixed point"
    done
    ;;
  pipeline)
    # pre -> solve -> post on a small linear elastic plate; the load curve is linear.
    cat >"$work/scene.yaml" <<'YAML'
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.04, 0.02]}}
  spacing: 0.002
  horizon_ratio: 3
  sets:
    bottom: {box: {min: [-1, -1], max: [1, 0.00202]}}
    top: {box: {min: [-1, 0.01798], max: [1, 1]}}
materials:
  rock: {model: correspondence_elastic, bulk_modulus: 1.0e9, shear_modulus: 0.6e9, solid_density: 2000, porosity: 0.1}
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {y: "1.0e-6*t"}}
time: {end: 4, step: 1}
output: {every: 2, fields: [displacement, damage]}
YAML
    expect_code 0 "$bin/ppm-pre" "$work/scene.yaml" -o "$work/model.h5"
    grep -q "points: 200" "$work/err" || { cat "$work/err" >&2; fail "ppm-pre did not report 200 points"; }
    expect_code 0 "$bin/ppm-solve" "$work/scene.yaml" --model "$work/model.h5" -o "$work/results.h5" --threads 2
    [[ -f "$work/results.h5" && ! -e "$work/results.h5.tmp" ]] || fail "results.h5 not in place"
    expect_code 0 "$bin/ppm-post" info "$work/results.h5"
    grep -q "output steps: 3" "$work/out" || { cat "$work/out" >&2; fail "expected steps 0, 2, 4"; }
    expect_code 0 "$bin/ppm-post" load-curve "$work/results.h5" --set top -o "$work/lc.csv"
    python3 - "$work/lc.csv" <<'PY' || fail "load curve is not linear"
import sys
rows = [l.strip().split(',') for l in open(sys.argv[1])][1:]
assert len(rows) == 4, rows
k = [float(r[2]) / float(r[1]) for r in rows]
assert k[0] > 0 and all(abs(x / k[0] - 1) < 1e-6 for x in k), k
assert abs(float(rows[-1][1]) - 4e-6) < 1e-15, rows[-1]
PY
    ;;
  bad-files)
    # A missing model, a garbage model and a missing scene: exit 2, nothing written.
    printf 'not an hdf5 file' >"$work/garbage.h5"
    cp "$src/examples/default/scene.yaml" "$work/scene.yaml"
    expect_code 2 "$bin/ppm-solve" "$work/scene.yaml" --model "$work/missing.h5" -o "$work/r.h5"
    grep -q "missing.h5" "$work/err" || fail "message does not name the missing model"
    expect_code 2 "$bin/ppm-solve" "$work/scene.yaml" --model "$work/garbage.h5" -o "$work/r.h5"
    grep -q "garbage.h5" "$work/err" || fail "message does not name the garbage model"
    expect_code 2 "$bin/ppm-solve" "$work/nope.yaml"
    grep -q "nope.yaml" "$work/err" || fail "message does not name the missing scene"
    expect_code 2 "$bin/ppm-post" info "$work/garbage.h5"
    [[ ! -e "$work/r.h5" && ! -e "$work/r.h5.tmp" ]] || fail "a results file was written"
    ;;
  too-big)
    # A 3D scene of ~1e10 points is refused before allocation, with the estimate shown.
    cat >"$work/big.yaml" <<'YAML'
ppm: 1
dimension: 3
geometry:
  domain: {box: {min: [0, 0, 0], max: [2.0, 2.0, 2.0]}}
  spacing: 1.0e-3
  horizon_ratio: 3
  sets:
    bottom: {box: {min: [-1, -1, -1], max: [3, 0.0011, 3]}}
materials:
  rock: {model: correspondence_elastic, bulk_modulus: 1.0e9, shear_modulus: 0.6e9}
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0, z: 0}}
time: {end: 1, step: 1}
YAML
    expect_code 0 "$bin/ppm-solve" --check "$work/big.yaml"
    expect_code 2 "$bin/ppm-solve" "$work/big.yaml" -o "$work/r.h5"
    grep -q "would need about" "$work/err" || { cat "$work/err" >&2; fail "no memory estimate in the message"; }
    grep -q "GiB" "$work/err" || fail "estimate not in GiB"
    expect_code 2 "$bin/ppm-pre" "$work/big.yaml" -o "$work/m.h5"
    [[ ! -e "$work/r.h5" && ! -e "$work/m.h5" ]] || fail "a file was written"
    ;;
  kill-restart)
    # Killed with SIGKILL at three different moments (checkpoints every step, so some
    # kills land inside a checkpoint write), restarted with --restart: results equal the
    # uninterrupted run bitwise. SIGTERM: checkpoint written, exit 1, restartable.
    cat >"$work/scene.yaml" <<'YAML'
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [0.04, 0.04]}}
  spacing: 0.001
  horizon_ratio: 3
  cracks: [{name: c, polyline: [[-0.001, 0.02], [0.012, 0.02]]}]
  sets:
    bottom: {box: {min: [-1, -1], max: [1, 0.00101]}}
    top: {box: {min: [-1, 0.03899], max: [1, 1]}}
materials:
  rock: {model: correspondence_elastic, bulk_modulus: 1.0e9, shear_modulus: 0.6e9, solid_density: 2000, porosity: 0.1, fracture: {energy_release_rate: 2.0}}
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {x: 0, y: "2.0e-6*t"}}
time: {end: 30, step: 1}
output: {every: 5, fields: [displacement, damage, dissipated_energy], checkpoint_every: 1, checkpoint_minutes: 0}
YAML
    expect_code 0 "$bin/ppm-solve" "$work/scene.yaml" -o "$work/full.h5" --threads 1
    for delay in 0.3 0.9 1.7; do
      rm -f "$work/run.h5" "$work/run.h5.tmp" "$work/run.h5.part"
      "$bin/ppm-solve" "$work/scene.yaml" -o "$work/run.h5" --threads 1 >/dev/null 2>&1 &
      pid=$!
      for _ in $(seq 1 200); do [[ -f "$work/run.h5" ]] && break; sleep 0.02; done
      sleep "$delay"
      kill -9 "$pid" 2>/dev/null
      wait "$pid" 2>/dev/null
      [[ -f "$work/run.h5" ]] || fail "no checkpoint before the kill at +$delay s"
      if "$bin/ppm-post" diff "$work/full.h5" "$work/run.h5" >/dev/null 2>&1; then
        echo "note: run finished before the kill at +$delay s" >&2
      else
        expect_code 0 "$bin/ppm-solve" "$work/scene.yaml" --restart "$work/run.h5" --threads 1
      fi
      expect_code 0 "$bin/ppm-post" diff "$work/full.h5" "$work/run.h5"
      grep -q "identical (bitwise)" "$work/out" || fail "restart after kill at +$delay s differs"
    done
    # SIGTERM: a checkpoint and exit code 1 with a clear message.
    rm -f "$work/run.h5"
    "$bin/ppm-solve" "$work/scene.yaml" -o "$work/run.h5" --threads 1 >"$work/out" 2>"$work/err" &
    pid=$!
    for _ in $(seq 1 200); do [[ -f "$work/run.h5" ]] && break; sleep 0.02; done
    kill -TERM "$pid"
    wait "$pid"
    rc=$?
    if [[ $rc == 1 ]]; then
      grep -q "interrupted" "$work/err" || fail "SIGTERM message missing"
      expect_code 0 "$bin/ppm-solve" "$work/scene.yaml" --restart "$work/run.h5" --threads 1
    else
      [[ $rc == 0 ]] || { cat "$work/err" >&2; fail "SIGTERM exit code $rc"; }
    fi
    expect_code 0 "$bin/ppm-post" diff "$work/full.h5" "$work/run.h5"
    ;;
  *)
    fail "unknown case $case"
    ;;
esac
echo "ok: $case"
