#!/usr/bin/env bash
# End-to-end checks of `facemorph landmarks` and `facemorph scan` (issue 7) on real files, with
# the shape model found next to the binary (the build copies data/ssm/face_model.fmssm there).
# Usage: cli_landmarks_test.sh [emulator...] path/to/facemorph
source "$(dirname "$0")/cli_lib.sh" "$@"

check head 0 head --subject-seed 7 --sex m --fat 0.4 --out "$work/head.ply" --landmarks-out "$work/true.json"
check landmarks 0 landmarks --mesh "$work/head.ply" --out "$work/auto.json"
check landmarks-json 0 landmarks --mesh "$work/head.ply" --out "$work/auto.json" --json
has_keys "$work/out" trusted landmarks d_eye_mm fit rms_mm inlier_share shape_sd modes_at_limit confidence
# The automatic landmarks are usable by `features` as they are (on the surface).
check features-on-auto 0 features --mesh "$work/head.ply" --landmarks "$work/auto.json"

# Bad input: exit status 2, one line.
check missing-mesh 2 landmarks --mesh "$work/nope.ply" --out "$work/x.json"
check missing-model 2 landmarks --mesh "$work/head.ply" --out "$work/x.json" --model "$work/nope.fmssm"
printf 'FMSSM\r\n\032garbage' >"$work/bad.fmssm"
check malformed-model 2 landmarks --mesh "$work/head.ply" --out "$work/x.json" --model "$work/bad.fmssm"
FACEMORPH_SSM_MODEL="$work/bad.fmssm" "${FM[@]}" landmarks --mesh "$work/head.ply" --out "$work/x.json" 2>"$work/err" >/dev/null
[ $? -eq 2 ] && ok "FACEMORPH_SSM_MODEL honoured" || bad "FACEMORPH_SSM_MODEL not honoured"
check no-args 2 landmarks

# Not a face: exit status 3 with the reason.
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n5 5 5\n5.01 5 5\n5 5.01 5\n3 0 1 2\n' >"$work/tri.ply"
check not-a-face 3 landmarks --mesh "$work/tri.ply" --out "$work/x.json"

# A face outside the model's span (a foreign head, never in the model's training; issue 14) whose
# eyes are not found on its own geometry (seed 9: deep-set eyes): refused as out of span, with
# the fit's figures and what was found on the geometry in the JSON. (A foreign head whose four
# landmarks are found there is measured: fm_test_ssm, FindsTheEyesOfForeignHeadsOnTheirOwnGeometry.)
check foreign-head 0 head --family foreign --subject-seed 9 --sex f --fat 0.5 --out "$work/foreign.ply" \
      --landmarks-out "$work/foreign_true.json"
check foreign-refused 3 landmarks --mesh "$work/foreign.ply" --out "$work/x.json" --json
grep -q "outside the shape model's span" "$work/err" && ok "foreign head: out of span" || bad "foreign head: $(cat "$work/err")"
has_keys "$work/out" trusted reasons shape_sd modes_at_limit on_geometry eye_dome_mm refinement_mm nonrigid

# The full chain on a short recording.
check simulate 0 simulate --out "$work/rec" --subject-seed 7 --sex m --fat 0.4 --frames 40
check scan-json 0 scan "$work/rec" --json --mesh-out "$work/scan.ply" --landmarks-out "$work/scan_lm.json" \
      --profile-json "$work/prof.json"
has_keys "$work/out" d_eye_mm morpho_e_mm morpho_g_mm annuli_mm2 ab_mm morpho_e morpho_g annuli ab landmarks \
         landmarks_fitted quality frames_fused frames_lost fit trusted
has_keys "$work/prof.json" landmarks_ms measure_ms after_last_frame_ms
[ -s "$work/scan.ply" ] && [ -s "$work/scan_lm.json" ] && ok "scan outputs" || bad "scan outputs missing"
check scan-bad-model 2 scan "$work/rec" --model "$work/bad.fmssm"
check scan-missing-dir 2 scan "$work/nope"

# The landmark study (issue 14): a subject whose true head cannot be measured (the foreign
# generator's seed 38 puts its left eye 11 mm from its own mesh) is listed with the reason and
# left out of the summary, and the study goes on (it used to end there, writing nothing).
check study 0 landmark-study --subjects 2 --families foreign --foreign-seed-base 38 --frames 10 \
      --work "$work/study" --out-csv "$work/study.csv" --json-out "$work/study.json"
grep -q '^foreign,38,.*excluded: the true head cannot be measured' "$work/study.csv" \
  && ok "study: subject 38 listed as excluded" || bad "study: subject 38: $(grep '^foreign,38' "$work/study.csv" | head -c 300)"
grep -q '^foreign,39,' "$work/study.csv" && ok "study: went on to subject 39" || bad "study: no row for subject 39"
grep -q '"subjects": 1,' "$work/study.json" && grep -q '"seed": 38' "$work/study.json" \
  && ok "study: summary of 1 subject, 38 excluded" || bad "study: summary $(head -c 300 "$work/study.json")"

finish
