#!/usr/bin/env bash
# `facemorph simulate --scene board` and `facemorph calibrate` end to end: a unit whose focal
# lengths are 1 % longer than the declared ones, recorded as fakenect-record writes (no sidecar),
# calibrated; the file it writes read back as --intrinsics; bad input.
# Usage: cli_calibrate_test.sh [emulator...] path/to/facemorph
source "$(dirname "$0")/cli_lib.sh" "$@"

# json_number FILE KEY: the first "KEY": number in FILE.
json_number() { grep -m1 "\"$2\":" "$1" | sed 's/.*: *\([-0-9.eE+]*\).*/\1/'; }
# near NAME A B TOL: |A - B| <= TOL.
near() {
  if awk -v a="$2" -v b="$3" -v t="$4" 'BEGIN { d = a - b; if (d < 0) d = -d; exit !(d <= t) }'; then ok "$1 ($2 vs $3)"; else bad "$1: $2 vs $3 (tolerance $4)"; fi
}

check board 0 simulate --scene board --out "$work/board" --frames 6 --focal-error 0.01 --seed 3 \
  --format fakenect-record --groundtruth-out "$work/truth"
[ ! -e "$work/board/facemorph.json" ] && ls "$work/board" | grep -q '^a-' && ls "$work/board" | grep -q '^r-' \
  && ok "board: as fakenect-record writes it (no sidecar, a- and r- files)" || bad "board: recording files"
[ -s "$work/truth/board.json" ] && ok "board: ground truth outside the recording" || bad "board: no groundtruth/board.json"

check calibrate 0 calibrate "$work/board" --out "$work/k.json"
grep -q "default intrinsics" "$work/err" && ok "calibrate: says it starts from the defaults" || bad "calibrate: no notice: $(cat "$work/err")"
expect calibrate-summary "fx .*20 of 20 holes"
has_keys "$work/k.json" intrinsics calibration fx fy cx cy width height scale_x scale_y holes_found plane_rms_mm
# The truth: fx 1 % above the defaults. The tolerance of fm_test_calib (BoardCalibration, 1e-3 of
# the scale, derived there from the holes' rim) times the focal length.
true_fx=$(sed -n '/true_intrinsics/,/}/p' "$work/truth/board.json" | grep '"fx"' | sed 's/.*: *\([0-9.]*\).*/\1/')
near calibrate-fx "$(json_number "$work/k.json" fx)" "$true_fx" 0.58
near calibrate-fy "$(json_number "$work/k.json" fy)" "$true_fx" 0.58
near calibrate-cx "$(json_number "$work/k.json" cx)" 320 0

check calibrate-again 0 calibrate "$work/board" --out "$work/k2.json"
same_bytes "calibrate: same recording, same bytes" "$work/k.json" "$work/k2.json"
# The written file is what --intrinsics reads: calibrating again from it finds nothing to change.
check calibrate-from-calibrated 0 calibrate "$work/board" --intrinsics "$work/k.json" --out "$work/k3.json" --json
expect calibrate-json '"declared_source": "given"'
near recalibrated-scale "$(json_number "$work/k3.json" scale_x)" 1 0.001

# Bad input: one line on stderr, status 2 (unreadable, bad arguments) or 3 (no board in it).
# (--intrinsics: no notice about the defaults on stderr.)
check calibrate-wrong-spacing 3 calibrate "$work/board" --intrinsics "$work/k.json" --out "$work/x.json" --spacing-mm 70
check calibrate-wrong-holes 3 calibrate "$work/board" --intrinsics "$work/k.json" --out "$work/x.json" --hole-mm 25
check simulate-head 0 simulate --out "$work/head" --frames 2 --subject-seed 4
check calibrate-a-head 3 calibrate "$work/head" --out "$work/x.json"
[ ! -e "$work/x.json" ] && ok "refused: no file written" || bad "refused calibration wrote $work/x.json"
check calibrate-missing 2 calibrate "$work/nothing" --out "$work/x.json"
check calibrate-hole-too-big 2 calibrate "$work/board" --out "$work/x.json" --hole-mm 90
check calibrate-bad-intrinsics 2 calibrate "$work/board" --out "$work/x.json" --intrinsics "$work/truth/board.json"
: >"$work/board/INDEX.txt"
check calibrate-empty-index 2 calibrate "$work/board" --out "$work/x.json"
check board-with-hand 2 simulate --scene board --out "$work/b2" --frames 4 --hand-frames 1:2
check board-mm 2 simulate --scene board --out "$work/b3" --frames 4 --depth-format mm
check board-hole-too-big 2 simulate --scene board --out "$work/b4" --frames 4 --board-hole-mm 90

finish
