#!/usr/bin/env bash
# `facemorph reconstruct` and `facemorph compare` end to end on a short simulated recording, and
# their refusals of broken recordings.
# Usage: cli_reconstruct_test.sh [emulator...] path/to/facemorph
set -u
FM=("$@")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
pass=0 fail=0
ok() { echo "ok   $1"; pass=$((pass+1)); }
bad() { echo "FAIL $1"; fail=$((fail+1)); }
expect_status() {  # NAME STATUS ARGS...
  local name=$1 want=$2; shift 2
  "${FM[@]}" "$@" >"$work/out" 2>"$work/err"; local got=$?
  if [ "$got" -ne "$want" ]; then bad "$name: status $got, expected $want: $(head -c 300 "$work/err")"; return; fi
  if [ "$want" -ne 0 ] && [ "$(wc -l <"$work/err")" -ne 1 ]; then bad "$name: stderr is not one line"; return; fi
  ok "$name"
}

expect_status simulate 0 simulate --out "$work/rec" --frames 24 --yaw-deg 15 --subject-seed 2 --seed 5
expect_status reconstruct 0 reconstruct "$work/rec" --out "$work/mesh.ply" --profile-json "$work/prof.json"
grep -q "(clean)" "$work/out" && ok "mesh is clean" || bad "mesh not clean: $(cat "$work/out")"
for key in frames_total frames_fused frames_lost preprocess track integrate raycast median_ms p95_ms poisson_ms total_s peak_rss_mb; do
  grep -q "\"$key\"" "$work/prof.json" && ok "profile has $key" || bad "profile lacks $key"
done
expect_status compare 0 compare --mesh "$work/mesh.ply" --reference "$work/rec/groundtruth/head.ply" \
  --landmarks "$work/rec/groundtruth/landmarks.json" --radius-factor 1.2 --json
grep -q '"completeness"' "$work/out" && ok "compare json" || bad "compare json"
# Same recording, same mesh bytes.
"${FM[@]}" reconstruct "$work/rec" --out "$work/mesh2.ply" >/dev/null 2>&1
cmp -s "$work/mesh.ply" "$work/mesh2.ply" && ok "deterministic mesh" || bad "mesh differs between runs"

# Broken recordings.
cp -r "$work/rec" "$work/nosidecar"; rm "$work/nosidecar/facemorph.json"
expect_status missing-sidecar 2 reconstruct "$work/nosidecar" --out "$work/x.ply"
cp -r "$work/rec" "$work/trunc"; f=$(sed -n 3p "$work/trunc/INDEX.txt"); head -c 1000 "$work/rec/$f" >"$work/trunc/$f"
expect_status truncated-frame 2 reconstruct "$work/trunc" --out "$work/x.ply"
expect_status not-a-recording 2 reconstruct "$work/nowhere" --out "$work/x.ply"
mkdir -p "$work/empty"
sed 's/"width": 640/"width": 320/; s/"height": 480/"height": 240/' "$work/rec/facemorph.json" >"$work/empty/facemorph.json"
cp "$work/rec"/d-*.pgm "$work/empty/"; cp "$work/rec/INDEX.txt" "$work/empty/"
expect_status wrong-frame-size 2 reconstruct "$work/empty" --out "$work/x.ply"
mkdir -p "$work/nohead"; cp "$work/rec/facemorph.json" "$work/nohead/"
for i in 0 1 2; do
  perl -e 'print "P5 640 480 65535\n", "\xff\x07" x 307200' >"$work/nohead/d-0.0$i-$i.pgm"
  echo "d-0.0$i-$i.pgm" >>"$work/nohead/INDEX.txt"
done
expect_status no-head-in-view 3 reconstruct "$work/nohead" --out "$work/x.ply"
[ ! -e "$work/x.ply" ] && ok "no mesh written on failure" || bad "a mesh was written on failure"
expect_status compare-bad-mesh 2 compare --mesh "$work/nowhere.ply" --reference "$work/mesh.ply"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
