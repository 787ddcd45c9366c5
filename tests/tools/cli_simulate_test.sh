#!/usr/bin/env bash
# `facemorph head` and `facemorph simulate` end to end: outputs, determinism, bad input.
# Usage: cli_simulate_test.sh [emulator...] path/to/facemorph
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

expect_status head 0 head --subject-seed 4 --sex m --fat 0.3 --out "$work/h.ply" --landmarks-out "$work/h.json" --png "$work/h.png"
[ -s "$work/h.ply" ] && [ -s "$work/h.json" ] && [ -s "$work/h.png" ] && ok "head files" || bad "head files missing"
expect_status features-on-generated-head 0 features --mesh "$work/h.ply" --landmarks "$work/h.json" --json

expect_status simulate 0 simulate --out "$work/a" --frames 3 --subject-seed 4 --sex m --seed 11 --preview-png "$work/p.png"
expect_status simulate-again 0 simulate --out "$work/b" --frames 3 --subject-seed 4 --sex m --seed 11
diff -r "$work/a" "$work/b" >/dev/null && ok "same seed, same bytes" || bad "recordings differ for the same seed"
expect_status simulate-other-seed 0 simulate --out "$work/c" --frames 3 --subject-seed 4 --sex m --seed 12
cmp -s "$work/a/$(sed -n 2p "$work/a/INDEX.txt")" "$work/c/$(sed -n 2p "$work/c/INDEX.txt")" && bad "other seed gave the same noise" || ok "other seed, other noise"
[ "$(wc -l <"$work/a/INDEX.txt")" -eq 3 ] && ok "three frames indexed" || bad "INDEX.txt"
for f in facemorph.json groundtruth/head.ply groundtruth/landmarks.json groundtruth/poses.csv; do
  [ -s "$work/a/$f" ] && ok "has $f" || bad "missing $f"
done
[ "$(wc -l <"$work/a/groundtruth/poses.csv")" -eq 4 ] && ok "poses.csv rows" || bad "poses.csv rows"
expect_status simulate-own-head 0 simulate --out "$work/d" --frames 2 --head "$work/h.ply" --landmarks "$work/h.json" --noise none --background none

expect_status simulate-existing 2 simulate --out "$work/a" --frames 2
expect_status simulate-bad-noise 2 simulate --out "$work/e" --noise kinect2
expect_status simulate-head-without-landmarks 2 simulate --out "$work/f" --head "$work/h.ply"
printf 'ply\nformat ascii 1.0\nelement vertex 1\n' >"$work/bad.ply"
expect_status simulate-bad-head 2 simulate --out "$work/g" --head "$work/bad.ply" --landmarks "$work/h.json"
expect_status head-bad-fat 2 head --fat 2 --out "$work/x.ply" --landmarks-out "$work/x.json"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
