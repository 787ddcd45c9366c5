#!/usr/bin/env bash
# Issue 6 study: head pose, segmentation and reconstruction in a cluttered room.
# For each subject S: a room recording (hair cap, chair, second person behind, a hand in front
# of the face over frames 60..70, the wall 2 m behind, 15 empty frames first), +-YAW deg,
# TURN left-right turns; `facemorph pose` (pose errors, detection, segmentation against the
# labels) and `facemorph reconstruct --head-finder pose` + `compare` against the true head.
# Prints one row per subject; the JSON reports stay in WORKDIR.
#
# Usage: tools/studies/clutter.sh FACEMORPH WORKDIR [YAW_DEG] [TURN_SPEED] [SUBJECTS...]
#   defaults: 40 deg, 1 turn, subjects 1 2 3 4 5
set -euo pipefail
fm=${1:?usage: clutter.sh FACEMORPH WORKDIR [YAW_DEG] [TURN_SPEED] [SUBJECTS...]}
work=${2:?usage: clutter.sh FACEMORPH WORKDIR [YAW_DEG] [TURN_SPEED] [SUBJECTS...]}
yaw=${3:-40}
turn=${4:-1}
shift $(( $# < 4 ? $# : 4 ))
subjects=("$@")
[ ${#subjects[@]} -gt 0 ] || subjects=(1 2 3 4 5)
mkdir -p "$work"
# yaw..centre: the pose estimator + Kalman filter (facemorph pose, filtered, trusted frames);
# s_yaw..s_cen: the pose during the scan (reconstruct --head-finder pose: the first pose carried by the
# reconstruction's tracking, profile key scan_pose); medians in degrees and mm. rec_m: recall over
# the face/neck pixels where the sensor measured a depth. lost: frames whose tracking was lost;
# lrun: the longest run of them (the recovery, in frames).
printf '%-4s %6s %6s %6s %7s %7s %6s %6s %6s %6s %6s %6s %6s %6s %7s %7s %7s %6s %4s %4s %6s\n' S yaw pitch roll centre found empty \
  prec recall rec_m s_yaw s_pit s_roll s_cen fused mean_mm p95_mm compl lost lrun pose_ms
for s in "${subjects[@]}"; do
  sex=f; [ $((s % 2)) -eq 0 ] && sex=m
  rec="$work/s$s"
  rm -rf "$rec"
  "$fm" simulate --out "$rec" --scene room --subject-seed "$s" --sex $sex --seed $((100 + s)) --yaw-deg "$yaw" \
    --turn-speed "$turn" --empty-frames 15 --frames 165 >/dev/null
  "$fm" pose "$rec" --json >"$work/pose$s.json"
  "$fm" reconstruct "$rec" --head-finder pose --out "$work/mesh$s.ply" --profile-json "$work/recon$s.json" >/dev/null
  "$fm" compare --mesh "$work/mesh$s.ply" --reference "$rec/groundtruth/head.ply" \
    --landmarks "$rec/groundtruth/landmarks.json" --json >"$work/compare$s.json"
  python3 - "$work" "$s" <<'PY'
import json, sys
w, s = sys.argv[1], sys.argv[2]
p = json.load(open(f"{w}/pose{s}.json"))
r = json.load(open(f"{w}/recon{s}.json"))
c = json.load(open(f"{w}/compare{s}.json"))
e = p["filtered_errors"]
seg = p.get("segmentation", {})
print(f"{s:<4} {e['yaw_deg']['median']:6.2f} {e['pitch_deg']['median']:6.2f} {e['roll_deg']['median']:6.2f} "
      f"{e['centre_mm']['median']:7.2f} {p['detection_rate']:7.3f} {p['false_detections']:6} "
      f"{seg.get('precision', float('nan')):6.3f} {seg.get('recall', float('nan')):6.3f} {seg.get('recall_measured', float('nan')):6.3f} "
      f"{r['scan_pose']['yaw_deg']['median']:6.2f} {r['scan_pose']['pitch_deg']['median']:6.2f} "
      f"{r['scan_pose']['roll_deg']['median']:6.2f} {r['scan_pose']['centre_mm']['median']:6.2f} "
      f"{r['frames_fused']:7} {c['mean_mm']:7.3f} {c['p95_mm']:7.3f} {c['completeness']:6.3f} {r['frames_lost']:4} {r['longest_lost_run']:4} "
      f"{p['timing_ms']['pose_kalman_segmentation']['median']:6.2f}")
PY
done
