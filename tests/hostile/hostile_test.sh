#!/usr/bin/env bash
# Hostile-file corpus driver (tests/hostile/manifest.txt documents the format).
# Usage: hostile_test.sh BIN_DIR SOURCE_DIR MAKE_HOSTILE_H5 GEOMETRY(ON|OFF)
# Builds a valid model.h5 and results.h5 from base_scene.yaml, derives the damaged files,
# then runs each manifest line: exit code 2, a message naming the file and the problem,
# nothing created, changed or left behind, no sanitizer report or internal error.
set -uo pipefail
bin=$1 src=$2 gen_h5=$3 geometry=${4:-ON}
here=$src/tests/hostile
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
gen=$work/gen out=$work/out valid=$work/valid
mkdir -p "$gen" "$out" "$valid"
base=$here/base_scene.yaml
die() { echo "FAIL: $*" >&2; exit 1; }

# ---- valid files
"$bin/ppm-pre" -q "$base" -o "$valid/model.h5" || die "ppm-pre on the base scene"
"$bin/ppm-solve" -q "$base" --model "$valid/model.h5" -o "$valid/results.h5" --threads 1 ||
  die "ppm-solve on the base scene"
"$gen_h5" "$valid/model.h5" "$valid/results.h5" "$gen" || die "make_hostile_h5"

# ---- byte-level and oversized files
bytes() { python3 -c "import random,sys; random.seed($1); sys.stdout.buffer.write(bytes(random.randrange(256) for _ in range($2)))"; }
half=$(($(stat -c %s "$valid/model.h5") / 2))
: >"$gen/model_empty.h5"
head -c "$half" "$valid/model.h5" >"$gen/model_truncated_half.h5"
head -c 200 "$valid/model.h5" >"$gen/model_truncated_superblock.h5"
bytes 1 4096 >"$gen/model_garbage.h5"
{ printf '\211HDF\r\n\032\n'; bytes 2 4096; } >"$gen/model_signature_garbage.h5"
printf 'points:\n  x: [0, 1]\n' >"$gen/model_text.h5"
mkdir "$gen/model_directory.h5"
cp "$valid/results.h5" "$gen/results_as_model.h5"
cp "$valid/model.h5" "$gen/model_as_results.h5"
: >"$gen/results_empty.h5"
head -c $(($(stat -c %s "$valid/results.h5") * 2 / 3)) "$valid/results.h5" >"$gen/results_truncated.h5"
bytes 3 8192 >"$gen/results_garbage.h5"
cp "$valid/results.h5" "$gen/results_no_checkpoint.h5"  # a completed run keeps none
printf '\n\n   \n\t\n' >"$gen/empty_lines.yaml"
{ printf 'ppm: 1\ndimension: 2\x00\ngeometry: {spacing: 0.1}\n'; } >"$gen/nul_bytes.yaml"
{ printf 'ppm: 1\ndimension: 2\ngeom\xff\xfetry: {spacing: 0.1}\nmaterials: {r\xc3\x28ock: {}}\n'; } >"$gen/invalid_utf8.yaml"
{ printf '\xef\xbb\xbf'; bytes 4 2048; } >"$gen/utf8_bom_garbage.yaml"
bytes 5 4096 >"$gen/binary_garbage.yaml"
python3 - "$gen" <<'PY'
import sys
g = sys.argv[1]
head = "ppm: 1\ndimension: 2\n"
open(g + "/long_line.yaml", "w").write(head + "k" * (10 << 20) + ": 1\n")
open(g + "/long_value.yaml", "w").write(
    head + "materials:\n  rock: {model: " + "m" * (10 << 20) + "}\n")
open(g + "/deep_flow.yaml", "w").write(head + "geometry: " + "[" * 100000 + "]" * 100000 + "\n")
open(g + "/deep_block.yaml", "w").write(
    head + "".join("  " * k + "k%d:\n" % k for k in range(5000)) + "  " * 5000 + "v\n")
open(g + "/deep_expression.yaml", "w").write(
    head + "boundary_conditions:\n  - {set: s, displacement: {x: \"" + "(" * 5000 + "t"
    + ")" * 5000 + "\"}}\n")
open(g + "/curve_long_line.csv", "w").write("u,f\n0,0\n1," + "9" * (10 << 20) + "x\n")
PY
mkdir "$gen/scene_directory.yaml" "$gen/curve_directory.csv" "$gen/path_directory.csv"
bytes 6 3000 >"$gen/curve_garbage.csv"
bytes 7 3000 >"$gen/path_garbage.csv"
for k in missing directory garbage; do cp "$here/scenes/gmsh_$k.yaml" "$gen/"; done
mkdir "$gen/adir.msh"
bytes 8 5000 >"$gen/garbage.msh"

# ---- the corpus
printf 'previous results\n' >"$out/results.h5"
printf 'previous model\n' >"$out/model.h5"
printf '{"previous": true}\n' >"$out/compare.json"
snapshot() { (cd "$out" && find . -printf '%p %s\n' | sort && sha256sum ./*) 2>/dev/null; }
before=$(snapshot)
sum_of() { [[ -f $1 ]] && sha256sum <"$1" || echo "-"; }

n=0 bad=0 xfails=0
asan=0
grep -qa __asan_init "$bin/ppm-solve" && asan=1
while read -r kind file keyword rest; do
  [[ -z $kind || $kind == \#* ]] && continue
  names="" xfail=0
  for opt in $rest; do
    case $opt in
      names=*) names=${opt#names=} ;;
      xfail) xfail=1 ;;
      *) die "manifest: unknown option '$opt'" ;;
    esac
  done
  if [[ $file == gen:* ]]; then path=$gen/${file#gen:}; else path=$here/$file; fi
  [[ -n $names ]] || names=$(basename "$path")
  keyword=${keyword//%/ }
  case $kind in
    check) cmd=("$bin/ppm-solve" --check "$path") ;;
    pre) cmd=("$bin/ppm-pre" "$path" -o "$out/model.h5") ;;
    solve) cmd=("$bin/ppm-solve" "$path" -o "$out/results.h5" --threads 1) ;;
    gmsh)
      cmd=("$bin/ppm-pre" "$path" -o "$out/model.h5")
      if [[ $geometry != ON ]]; then keyword=PPM_WITH_GEOMETRY names=$(basename "$path"); fi
      ;;
    model) cmd=("$bin/ppm-solve" "$base" --model "$path" -o "$out/results.h5" --threads 1) ;;
    info) cmd=("$bin/ppm-post" info "$path") ;;
    diff) cmd=("$bin/ppm-post" diff "$path" "$valid/results.h5") ;;
    restart) cmd=("$bin/ppm-solve" "$base" --restart "$path" --threads 1) ;;
    curve) cmd=("$bin/ppm-post" compare "$valid/results.h5" --load-curve "$path" -o "$out/compare.json") ;;
    path) cmd=("$bin/ppm-post" compare "$valid/results.h5" --reference "$path" -o "$out/compare.json") ;;
    *) die "manifest: unknown kind '$kind'" ;;
  esac
  n=$((n + 1))
  input_sum=$(sum_of "$path")
  # Bounded: a hostile file must fail fast and small, not by exhausting the machine.
  # AddressSanitizer reserves terabytes of shadow address space at start, so under it
  # (tests/sanitize.sh) the bound is ASan's own 8 GB resident limit instead of ulimit -v.
  if ((asan)); then
    (ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}hard_rss_limit_mb=8000 timeout 120 "${cmd[@]}")
  else
    (ulimit -v 8000000; timeout 120 "${cmd[@]}")
  fi >"$work/stdout" 2>"$work/stderr"
  rc=$?
  problems=()
  ((rc == 2)) || problems+=("exit code $rc, expected 2")
  grep -qF -- "$names" "$work/stderr" || problems+=("message does not name '$names'")
  # The keyword must come from the message, not from the file's name or path.
  msg=$(head -c 1000000 "$work/stderr")
  msg=${msg//"$path"/} msg=${msg//"$names"/}
  grep -qiF -- "$keyword" <<<"$msg" || problems+=("message lacks '$keyword'")
  grep -qE 'AddressSanitizer|runtime error:|internal error|terminate called' "$work/stderr" &&
    problems+=("crash or internal error")
  # Numbers are printed readably (std::to_string(1e308) has 309 digits); quoted excerpts of
  # the input ('...') are the file's own text and are exempt.
  sed "s/'[^']*'//g" <<<"$msg" | grep -qE '[0-9]{40}' &&
    problems+=("the message prints a number of 40+ digits")
  [[ $(snapshot) == "$before" ]] || problems+=("an output file was created, changed or left behind")
  [[ $(sum_of "$path") == "$input_sum" ]] || problems+=("the input file was modified")
  if ((${#problems[@]} == 0)); then
    ((xfail)) && { echo "UNEXPECTED PASS: $kind $file (remove its xfail mark)" >&2; bad=$((bad + 1)); }
  elif ((xfail)); then
    echo "xfail: $kind $file: ${problems[*]}"
    xfails=$((xfails + 1))
  else
    echo "FAIL: $kind $file: $(IFS=';'; echo "${problems[*]}")" >&2
    head -c 1500 "$work/stderr" | head -n 8 >&2
    bad=$((bad + 1))
  fi
  # Restore the output directory for the next case if this one broke it.
  if [[ $(snapshot) != "$before" ]]; then
    rm -rf "${out:?}"/* "$out"/.[!.]* 2>/dev/null
    printf 'previous results\n' >"$out/results.h5"
    printf 'previous model\n' >"$out/model.h5"
    printf '{"previous": true}\n' >"$out/compare.json"
  fi
done <"$here/manifest.txt"
echo "hostile files: $n run, $((n - bad - xfails)) ok, $xfails known failures (xfail), $bad failed"
((n >= 40)) || die "only $n hostile files"
((bad == 0)) || exit 1
echo "ok: hostile"
