#!/usr/bin/env bash
# A pure fakenect-record recording (no sidecar, accelerometer and RGB files) scans exactly like
# its twin in our format (sidecar, the same accelerometer dumps): the same frames, the same
# gravity, the same result. And the twin without the accelerometer gives a result of its own
# (the mesh levelled by gravity, or not).
# Usage: cli_record_scan_test.sh path/to/facemorph
source "$(dirname "$0")/cli_lib.sh" "$@"
args=(--frames 50 --subject-seed 6 --sex f --fat 0.4 --seed 21)
check simulate-record 0 simulate --out "$work/raw" --format fakenect-record --groundtruth-out "$work/gt" "${args[@]}"
check simulate-twin 0 simulate --out "$work/twin" --accel "${args[@]}"
check simulate-noaccel 0 simulate --out "$work/plain" "${args[@]}"
check scan-record 0 scan "$work/raw" --json --profile-json "$work/raw.prof.json"
mv "$work/out" "$work/raw.json"
grep -q "notice: no facemorph.json" "$work/err" && ok "the no-sidecar notice" || bad "no notice: $(cat "$work/err")"
check scan-twin 0 scan "$work/twin" --json
mv "$work/out" "$work/twin.json"
same_bytes "fakenect-record recording = its sidecar twin" "$work/raw.json" "$work/twin.json"
has_keys "$work/raw.json" morpho_e morpho_g annuli ab landmarks_fitted quality
# AB's parameters stored with it (the Figure-6 defaults) and its own trust flag (issue 14.5).
has_keys "$work/raw.json" ab_lambda ab_path_below_chin ab_trusted
tr -d ' \n' < "$work/raw.json" | grep -q '"ab_lambda":{"nose":1.7,"chin":1.4}' && ok "AB lambdas 1.7 / 1.4 by default" || bad "ab_lambda: $(grep -A3 '"ab_lambda"' "$work/raw.json")"
grep -q '"sensor_pitch_deg"' "$work/raw.prof.json" && ok "profile: the sensor tilt from the accelerometer" || bad "no tilt in the profile"
grep -A3 '"listed"' "$work/raw.prof.json" | grep -q '"rgb": 9' && ok "profile: the RGB frames listed" || bad "rgb count: $(grep -A4 '"listed"' "$work/raw.prof.json")"
check scan-plain 0 scan "$work/plain" --json
mv "$work/out" "$work/plain.json"
cmp -s "$work/plain.json" "$work/twin.json" && bad "levelling by gravity changed nothing" || ok "levelled and unlevelled scans differ"
finish
