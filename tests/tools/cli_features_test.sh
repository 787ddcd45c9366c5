#!/usr/bin/env bash
# End-to-end checks of `facemorph demo` and `facemorph features` on real files.
# Usage: cli_features_test.sh [emulator...] path/to/facemorph
source "$(dirname "$0")/cli_lib.sh" "$@"

mkdir -p "$work/demo"
check head 0 head --subject-seed 1 --fat 0.5 --out "$work/demo/head.ply" --landmarks-out "$work/demo/landmarks.json"
mesh="$work/demo/head.ply" lm="$work/demo/landmarks.json"
check features 0 features --mesh "$mesh" --landmarks "$lm"
check features-json 0 features --mesh "$mesh" --landmarks "$lm" --json
has_keys "$work/out" d_eye_mm morpho_e_mm morpho_g_mm annuli_mm2 ab_mm morpho_e morpho_g annuli ab \
           morpho_e_curve_mm morpho_g_curve_mm ab_points geodesic_method
check features-dijkstra 0 features --mesh "$mesh" --landmarks "$lm" --geodesic dijkstra --json
expect "dijkstra reported" '"geodesic_method": "dijkstra"'

# Same input, same bytes.
"${FM[@]}" features --mesh "$mesh" --landmarks "$lm" --json >"$work/a.json" 2>/dev/null
"${FM[@]}" features --mesh "$mesh" --landmarks "$lm" --json >"$work/b.json" 2>/dev/null
same_bytes "deterministic output" "$work/a.json" "$work/b.json"

# Bad input: exit status 2, one line.
check missing-mesh 2 features --mesh "$work/nope.ply" --landmarks "$lm"
printf 'not a ply\n' >"$work/bad.ply"
check not-ply 2 features --mesh "$work/bad.ply" --landmarks "$lm"
head -c 2000 "$mesh" >"$work/trunc.ply"
check truncated-ply 2 features --mesh "$work/trunc.ply" --landmarks "$lm"
printf '{"left_eye":[0,0,0]' >"$work/bad.json"
check bad-json 2 features --mesh "$mesh" --landmarks "$work/bad.json"
printf '{"left_eye":[0,0,0],"right_eye":[1,0,0],"nose_tip":[0,0,0]}' >"$work/missing.json"
check missing-landmark 2 features --mesh "$mesh" --landmarks "$work/missing.json"
printf '{"left_eye":[0,0,0],"right_eye":[0.06,0,0],"nose_tip":[0,0,0],"chin":[0,-0.07,0]}' >"$work/inside.json"
check landmark-inside-head 2 features --mesh "$mesh" --landmarks "$work/inside.json"
check bad-method 2 features --mesh "$mesh" --landmarks "$lm" --geodesic heat
check no-args 2 features

# A scan too small for the spheres: exit status 3 with the reason.
check too-large-lambda 3 features --mesh "$mesh" --landmarks "$lm" --lambda-nose 4.5

finish
