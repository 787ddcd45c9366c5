#!/usr/bin/env bash
# Repeatability of the reconstruction, as in the paper's Table 1: five simulated recordings of
# the same generated head with different noise seeds and start poses, each reconstructed and
# compared with the first one's reconstruction (`facemorph compare`: rigid ICP, then distances
# within radius-factor x D_eye of the nose tip). Prints one row per recording and the mean of
# the per-recording mean distances and standard deviations (the paper: 0.4 mm mean, 2.2 mm sd).
#
# Usage: tools/studies/repeatability.sh FACEMORPH WORKDIR [SUBJECT_SEED]
set -euo pipefail
fm=${1:?usage: repeatability.sh FACEMORPH WORKDIR [SUBJECT_SEED]}
work=${2:?usage: repeatability.sh FACEMORPH WORKDIR [SUBJECT_SEED]}
subject=${3:-7}
phases=(0 0.02 -0.02 0.04 -0.04)   # start yaw 0, +-5, +-9.6 deg of the +-40 deg turn
mkdir -p "$work"
for i in 0 1 2 3 4; do
  rec="$work/rec$i"
  rm -rf "$rec"
  "$fm" simulate --out "$rec" --subject-seed "$subject" --seed $((100 + i)) --start-phase "${phases[$i]}" >/dev/null
  "$fm" reconstruct "$rec" --out "$work/mesh$i.ply" --profile-json "$work/profile$i.json" >/dev/null
done
# The region around the nose tip needs the landmarks in the frame of the first reconstruction:
# align it to its true head (compare prints x_true = R x_mesh + t) and carry the true landmarks
# back with x_mesh = R^T (x_true - t).
"$fm" compare --mesh "$work/mesh0.ply" --reference "$work/rec0/groundtruth/head.ply" \
  --landmarks "$work/rec0/groundtruth/landmarks.json" --json > "$work/compare0_truth.json"
python3 - "$work" <<'PY'
import json, sys
w = sys.argv[1]
icp = json.load(open(f"{w}/compare0_truth.json"))["icp"]
R, t = icp["R"], icp["t_m"]
lm = json.load(open(f"{w}/rec0/groundtruth/landmarks.json"))
def back(p):
    d = [p[i] - t[i] for i in range(3)]
    return [sum(R[r][c] * d[r] for r in range(3)) for c in range(3)]
for k, v in lm.items():
    if isinstance(v, list) and len(v) == 3:
        lm[k] = back(v)
json.dump(lm, open(f"{w}/landmarks0.json", "w"), indent=2)
PY
printf "%-10s %10s %10s %10s %10s\n" recording mean_mm sd_mm p95_mm complete
for i in 1 2 3 4; do
  "$fm" compare --mesh "$work/mesh$i.ply" --reference "$work/mesh0.ply" \
    --landmarks "$work/landmarks0.json" --json > "$work/compare$i.json"
  python3 - "$work/compare$i.json" "$i" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
print(f"{'rec'+sys.argv[2]:<10} {d['mean_mm']:10.3f} {d['sd_mm']:10.3f} {d['p95_mm']:10.3f} {d['completeness']:10.3f}")
PY
done
python3 - "$work" <<'PY'
import json, sys, statistics
w = sys.argv[1]
rows = [json.load(open(f"{w}/compare{i}.json")) for i in range(1, 5)]
print(f"{'mean':<10} {statistics.mean(r['mean_mm'] for r in rows):10.3f} {statistics.mean(r['sd_mm'] for r in rows):10.3f}")
PY
