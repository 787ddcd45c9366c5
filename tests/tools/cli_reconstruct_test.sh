#!/usr/bin/env bash
# `facemorph reconstruct` and `facemorph compare` end to end on a short simulated recording, and
# their refusals of broken recordings.
# Usage: cli_reconstruct_test.sh [emulator...] path/to/facemorph
source "$(dirname "$0")/cli_lib.sh" "$@"

check simulate 0 simulate --out "$work/rec" --frames 24 --yaw-deg 15 --subject-seed 2 --seed 5
check reconstruct 0 reconstruct "$work/rec" --out "$work/mesh.ply" --profile-json "$work/prof.json" --frames-csv "$work/frames.csv"
grep -q "(clean)" "$work/out" && ok "mesh is clean" || bad "mesh not clean: $(cat "$work/out")"
has_keys "$work/prof.json" head scan_pose yaw_deg pitch_deg roll_deg centre_mm trajectory  # the pose head finder's
check reconstruct-roi 0 reconstruct "$work/rec" --head-finder roi --out "$work/mesh_roi.ply"
grep -q "(clean)" "$work/out" && ok "roi mesh is clean" || bad "roi mesh not clean: $(cat "$work/out")"
check bad-head-finder 2 reconstruct "$work/rec" --head-finder nose --out "$work/x.ply"
for key in frames_total frames_fused frames_lost lost_runs longest_lost_run longest_unfused_run preprocess track integrate raycast median_ms p95_ms poisson_ms total_s peak_rss_mb; do
  grep -q "\"$key\"" "$work/prof.json" && ok "profile has $key" || bad "profile lacks $key"
done
# One line per frame plus the header; the fused count matches the profile's.
lines=$(wc -l <"$work/frames.csv")
[ "$lines" -eq 25 ] && ok "frames csv: 24 frames" || bad "frames csv has $lines lines"
head -1 "$work/frames.csv" | grep -q '^frame,time_s,head_found,trusted,fused,quality,reseeded,mask_pixels,pose,yaw_deg,pitch_deg,roll_deg,x_m,y_m,z_m$' && ok "frames csv header" || bad "frames csv header: $(head -1 "$work/frames.csv")"
pf=$(grep -o '"frames_fused": [0-9]*' "$work/prof.json" | grep -o '[0-9]*$')
cf=$(awk -F, 'NR > 1 && $5 == 1' "$work/frames.csv" | wc -l)
# Every fused frame has the pose finder's head pose (no ground truth needed), a head about 0.8 m away.
nopose=$(awk -F, 'NR > 1 && $5 == 1 && ($9 == "" || $15 < 0.6 || $15 > 1.1)' "$work/frames.csv" | wc -l)
[ "$nopose" -eq 0 ] && ok "frames csv: a head pose for every fused frame" || bad "$nopose fused frames without a plausible pose"
[ -n "$pf" ] && [ "$pf" -eq "$cf" ] && ok "frames csv fused = profile ($cf)" || bad "fused: profile $pf, csv $cf"
check compare 0 compare --mesh "$work/mesh.ply" --reference "$work/rec/groundtruth/head.ply" \
  --landmarks "$work/rec/groundtruth/landmarks.json" --radius-factor 1.2 --json
grep -q '"completeness"' "$work/out" && ok "compare json" || bad "compare json"
# Same recording, same mesh bytes.
"${FM[@]}" reconstruct "$work/rec" --out "$work/mesh2.ply" >/dev/null 2>&1
same_bytes "deterministic mesh" "$work/mesh.ply" "$work/mesh2.ply"

# Recordings as the world writes them: no sidecar (the Kinect v1 defaults, one notice), a frame
# cut short (skipped and counted), a calibrated sensor's intrinsics. Under the emulator the
# three whole reconstructions are left out: they repeat the arithmetic above on the same
# frames; what differs is reading the recording, which fm_test_drivers checks there.
cp -r "$work/rec" "$work/nosidecar"; rm "$work/nosidecar/facemorph.json"
if $emulated; then
  skip "missing-sidecar, truncated-frame, given-intrinsics" "three more reconstructions of the same frames"
else
check missing-sidecar 0 reconstruct "$work/nosidecar" --out "$work/ns.ply"
grep -q "notice: no facemorph.json" "$work/err" && ok "the notice says so" || bad "no notice: $(cat "$work/err")"
[ "$(grep -c . "$work/err")" -eq 1 ] && ok "one notice line" || bad "stderr: $(cat "$work/err")"
same_bytes "no sidecar, default intrinsics: the same mesh" "$work/mesh.ply" "$work/ns.ply"
cp -r "$work/rec" "$work/trunc"; f=$(sed -n 3p "$work/trunc/INDEX.txt"); head -c 1000 "$work/rec/$f" >"$work/trunc/$f"
check truncated-frame 0 reconstruct "$work/trunc" --out "$work/trunc.ply" --profile-json "$work/trunc.json"
grep -A6 '"skipped"' "$work/trunc.json" | grep -q '"truncated": 1' && ok "the cut frame is counted" || bad "truncated not counted"
printf '{"fx": 580.0, "fy": 580.0, "cx": 318.5, "cy": 241.0, "width": 640, "height": 480}\n' >"$work/calib.json"
check given-intrinsics 0 reconstruct "$work/nosidecar" --intrinsics "$work/calib.json" --out "$work/gi.ply" --profile-json "$work/gi.json"
grep -q '"intrinsics_source": "given"' "$work/gi.json" && ok "given intrinsics used" || bad "intrinsics source"
fi
printf '{"fx": 580.0, "fy": 580.0, "cx": 318.5, "cy": 241.0, "width": 642, "height": 480}\n' >"$work/badcalib.json"
check bad-intrinsics 2 reconstruct "$work/nosidecar" --intrinsics "$work/badcalib.json" --out "$work/x.ply"
check missing-intrinsics-file 2 reconstruct "$work/nosidecar" --intrinsics "$work/none.json" --out "$work/x.ply"
check not-a-recording 2 reconstruct "$work/nowhere" --out "$work/x.ply"
mkdir -p "$work/empty"
sed 's/"width": 640/"width": 320/; s/"height": 480/"height": 240/' "$work/rec/facemorph.json" >"$work/empty/facemorph.json"
cp "$work/rec"/d-*.pgm "$work/empty/"; cp "$work/rec/INDEX.txt" "$work/empty/"
check wrong-frame-size 2 reconstruct "$work/empty" --out "$work/x.ply"
mkdir -p "$work/nohead"; cp "$work/rec/facemorph.json" "$work/nohead/"
for i in 0 1 2; do
  perl -e 'print "P5 640 480 65535\n", "\xff\x07" x 307200' >"$work/nohead/d-0.0$i-$i.pgm"
  echo "d-0.0$i-$i.pgm" >>"$work/nohead/INDEX.txt"
done
check no-head-in-view 3 reconstruct "$work/nohead" --out "$work/x.ply"
[ ! -e "$work/x.ply" ] && ok "no mesh written on failure" || bad "a mesh was written on failure"
check compare-bad-mesh 2 compare --mesh "$work/nowhere.ply" --reference "$work/mesh.ply"

finish
