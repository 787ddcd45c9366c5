#!/usr/bin/env bash
# `facemorph pose` end to end on a short simulated recording, and its refusals of bad input.
# Usage: cli_pose_test.sh [emulator...] path/to/facemorph
source "$(dirname "$0")/cli_lib.sh" "$@"

check simulate 0 simulate --out "$work/rec" --frames 16 --yaw-deg 10 --subject-seed 3 --seed 5
check pose 0 pose "$work/rec" --profile-json "$work/prof.json"
grep -q "filtered error median" "$work/out" && ok "errors printed" || bad "no errors printed: $(cat "$work/out")"
check pose-json 0 pose "$work/rec" --json
for key in detection_rate false_detections measurement_errors filtered_errors yaw_deg pitch_deg roll_deg centre_mm timing_ms; do
  grep -q "\"$key\"" "$work/out" && ok "json has $key" || bad "json lacks $key"
  grep -q "\"$key\"" "$work/prof.json" && ok "profile has $key" || bad "profile lacks $key"
done
rate=$(sed -n 's/.*"detection_rate": \([0-9.]*\).*/\1/p' "$work/out")
awk -v r="$rate" 'BEGIN { exit !(r >= 0.9) }' && ok "detection rate $rate" || bad "detection rate $rate"

# The model tool: a small model, used by pose; the same bytes twice.
check model-build 0 pose-model-build --out "$work/m.fmhm" --count 2
"${FM[@]}" pose-model-build --out "$work/m2.fmhm" --count 2 >/dev/null 2>&1
cmp -s "$work/m.fmhm" "$work/m2.fmhm" && ok "deterministic model" || bad "model differs between runs"
check pose-with-model 0 pose "$work/rec" --model "$work/m.fmhm" --frames-csv "$work/frames.csv"
[ "$(wc -l <"$work/frames.csv")" -eq 17 ] && ok "frames csv" || bad "frames csv has $(wc -l <"$work/frames.csv") lines"
head -c 200 "$work/m.fmhm" >"$work/trunc.fmhm"
check truncated-model 2 pose "$work/rec" --model "$work/trunc.fmhm"

# The Reconstructor driven by the pose stage: cli_reconstruct_test.sh (the default head finder).
check reconstruct-pose-bad-model 2 reconstruct "$work/rec" --pose-model "$work/trunc.fmhm" --out "$work/x.ply"

# Bad input.
check not-a-recording 2 pose "$work/nowhere"
cp -r "$work/rec" "$work/nosidecar"; rm "$work/nosidecar/facemorph.json"
check missing-sidecar 0 pose "$work/nosidecar"  # fakenect-record's: the defaults, and a notice
grep -q "notice: no facemorph.json" "$work/err" && ok "pose: the notice" || bad "pose: no notice"
cp -r "$work/rec" "$work/trunc"; f=$(sed -n 3p "$work/trunc/INDEX.txt"); head -c 1000 "$work/rec/$f" >"$work/trunc/$f"
check truncated-frame 0 pose "$work/trunc" --json  # skipped and counted; the ground truth stays aligned
cp -r "$work/rec" "$work/badgt"; head -n 4 "$work/rec/groundtruth/poses.csv" >"$work/badgt/groundtruth/poses.csv"
check short-ground-truth 2 pose "$work/badgt"
cp -r "$work/rec" "$work/badlabel"; mkdir -p "$work/badlabel/groundtruth/labels"; printf 'P5 10 10 255\nxx' >"$work/badlabel/groundtruth/labels/0000.pgm"
check malformed-labels 2 pose "$work/badlabel"
check bad-model 2 pose "$work/rec" --model "$work/rec/INDEX.txt"

finish
