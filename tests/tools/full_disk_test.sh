#!/usr/bin/env bash
# A full disk during output (issue 9, item 5): ppm-solve writes into a 256 KiB tmpfs that
# the run cannot fit in. Asserted: exit code 1 or 2 (never a crash, never 0), a message
# that names the output file and says the disk is full, an earlier results file in the
# same directory (and at the same output path) byte-for-byte intact and readable by
# ppm-post, and no .tmp/.part left behind. Needs root for mount; exits 77 (ctest: skipped)
# where mounting is not permitted.
# Usage: full_disk_test.sh BIN_DIR
set -uo pipefail
bin=$1
work=$(mktemp -d)
mnt=$work/disk
cleanup() {
  mountpoint -q "$mnt" 2>/dev/null && umount "$mnt"
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
mkdir "$mnt"
if ! mount -t tmpfs -o size=256k tmpfs "$mnt" 2>"$work/mount.err"; then
  echo "skipped: cannot mount a tmpfs ($(cat "$work/mount.err"))"
  exit 77
fi

scene() {  # NX NY STEPS CHECKPOINT_EVERY -> a dry elastic plate, every step written
  cat <<YAML
ppm: 1
dimension: 2
geometry:
  domain: {box: {min: [0, 0], max: [$(awk "BEGIN{print $1*0.001}"), $(awk "BEGIN{print $2*0.001}")]}}
  spacing: 0.001
  horizon_ratio: 3
  sets:
    bottom: {box: {min: [-1, -1], max: [1, 0.00101]}}
    top: {box: {min: [-1, $(awk "BEGIN{print $2*0.001-0.00101}")], max: [1, 1]}}
materials:
  rock: {bulk_modulus: 1.0e9, shear_modulus: 0.6e9}
physics: {fluid: none}
boundary_conditions:
  - {set: bottom, displacement: {x: 0, y: 0}}
  - {set: top, displacement: {y: "1.0e-6*t"}}
time: {end: $3, step: 1}
output: {every: 1, fields: [displacement, damage, stress], checkpoint_every: $4, checkpoint_minutes: 0}
YAML
}
scene 10 10 2 0 >"$work/small.yaml"
scene 60 60 20 0 >"$work/big.yaml"
scene 60 60 20 2 >"$work/big_ck.yaml"

# The earlier results: a small run that fits.
"$bin/ppm-solve" "$work/small.yaml" -o "$mnt/results.h5" --threads 1 >"$work/out" 2>&1 ||
  { cat "$work/out" >&2; fail "the small run does not fit into 256 KiB"; }
cp "$mnt/results.h5" "$mnt/earlier.h5"
sum_before=$(sha256sum "$mnt/results.h5" "$mnt/earlier.h5" | awk '{print $1}')
"$bin/ppm-post" info "$mnt/earlier.h5" >"$work/info_before" 2>&1 || fail "ppm-post info fails on the earlier results"
"$bin/ppm-post" info "$mnt/results.h5" >"$work/info_results_before" 2>&1 || fail "ppm-post info fails on results.h5"

check_full_disk_run() {  # SCENE: must fail cleanly, leaving the earlier files intact
  local scene=$1
  "$bin/ppm-solve" "$scene" -o "$mnt/results.h5" --threads 1 >"$work/out" 2>"$work/err"
  local rc=$?
  echo "ppm-solve $(basename "$scene") on a full disk: exit $rc: $(head -c 400 "$work/err" | tr '\n' ' ')"
  ((rc == 1 || rc == 2)) || { cat "$work/err" >&2; fail "$(basename "$scene"): exit code $rc, expected 1 or 2"; }
  grep -qE 'AddressSanitizer|runtime error:|internal error|terminate called|Segmentation' "$work/err" &&
    fail "$(basename "$scene"): crash or internal error"
  grep -qF "results.h5" "$work/err" || fail "$(basename "$scene"): the message does not name the output file"
  grep -qiE 'no space|disk.*full|full.*disk|space left' "$work/err" ||
    fail "$(basename "$scene"): the message does not say the disk is full"
  # Whatever survived at the output path must be readable: the earlier file, or a
  # checkpoint of the new run (the last good state).
  if cmp -s "$mnt/results.h5" "$mnt/earlier.h5"; then
    :
  else
    "$bin/ppm-post" info "$mnt/results.h5" >"$work/info" 2>&1 ||
      fail "$(basename "$scene"): results.h5 changed and is not readable: $(head -c 300 "$work/info")"
    grep -qi checkpoint "$work/info" ||
      fail "$(basename "$scene"): results.h5 was replaced by something that is neither the earlier file nor a checkpoint"
    echo "  results.h5 now holds the new run's last good checkpoint (readable)"
  fi
  leftovers=$(cd "$mnt" && ls -A | grep -vxE 'results.h5|earlier.h5')
  [[ -z $leftovers ]] || fail "$(basename "$scene"): left behind: $leftovers"
}

# Without checkpoints: the run dies while writing its steps; the earlier results at the
# same output path are untouched (outputs are written to a temporary name).
check_full_disk_run "$work/big.yaml"
sum_after=$(sha256sum "$mnt/results.h5" "$mnt/earlier.h5" | awk '{print $1}')
[[ $sum_after == "$sum_before" ]] || fail "big.yaml: an earlier results file was changed"
"$bin/ppm-post" info "$mnt/results.h5" >"$work/info_after" 2>&1 || fail "results.h5 unreadable after the failed run"
cmp -s "$work/info_results_before" "$work/info_after" || fail "ppm-post info of the earlier results changed"

# With checkpoints every 2 steps: a checkpoint copy may fail on the full disk too.
check_full_disk_run "$work/big_ck.yaml"
[[ $(sha256sum "$mnt/earlier.h5" | awk '{print $1}') == $(sed -n 2p <<<"$sum_before") ]] ||
  fail "big_ck.yaml: earlier.h5 was changed"
"$bin/ppm-post" info "$mnt/earlier.h5" >"$work/info_after" 2>&1 || fail "earlier.h5 unreadable after the checkpointing run"
cmp -s "$work/info_before" "$work/info_after" || fail "earlier.h5 changed by the checkpointing run"
echo "ok: full disk"
