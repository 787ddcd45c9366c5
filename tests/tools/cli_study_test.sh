#!/usr/bin/env bash
# End-to-end checks of `facemorph study` on the committed R reference tables, and its errors.
# Usage: cli_study_test.sh REFERENCE_DIR [emulator...] path/to/facemorph
ref=$1; shift
source "$(dirname "$0")/cli_lib.sh" "$@"

hs_model="visual =~ x1 + x2 + x3; textual =~ x4 + x5 + x6; speed =~ x7 + x8 + x9"
check hs-json 0 study --csv "$ref/hs.csv" --model "$hs_model" --outcomes ageyr,grade --json
for key in n descriptives normality pearson spearman icc sem chi2 cfi tli rmsea rmsea_ci_low rmsea_ci_high srmr \
           loadings residual_variances factor_variances factor_scores factor_score_correlations; do
  expect "json key $key" "\"$key\":"
done
expect chi2-85.3055 '"chi2": 85.3055296'
expect grade-missing 'grade: 1 missing value'
check face-text 0 study --csv "$ref/face.csv" --model "face =~ morpho_e + morpho_g + annuli + ab" \
      --icc morpho_e:morpho_e_2 --icc ab:ab_2
expect icc-table 'ICC morpho_e : morpho_e_2'
check face-report 0 study --csv "$ref/face.csv" --features morpho_e,ab --outcomes weight,bmi --report "$work/rep"
if grep -q '<svg' "$work/rep/index.html" && ! grep -qE '(src|href)=.(http|//)' "$work/rep/index.html"; then
  ok "self-contained report"; else bad "report not self-contained or has no svg"; fi

# Same input, same bytes.
"${FM[@]}" study --csv "$ref/hs.csv" --model "$hs_model" --json >"$work/a.json" 2>/dev/null
"${FM[@]}" study --csv "$ref/hs.csv" --model "$hs_model" --json >"$work/b.json" 2>/dev/null
same_bytes "deterministic output" "$work/a.json" "$work/b.json"

# Bad input: exit status 2, one line.
check missing-file 2 study --csv "$work/nope.csv"
printf 'a,b\n1,2\n3\n' >"$work/ragged.csv"
check ragged-row 2 study --csv "$work/ragged.csv" --features a --outcomes b
printf 'a,b\n1,2\n3,x\n4,5\n' >"$work/text.csv"
check text-in-numeric 2 study --csv "$work/text.csv" --features a --outcomes b
check unknown-model-column 2 study --csv "$ref/face.csv" --model "face =~ morpho_e + nose + ab"
check unknown-feature 2 study --csv "$ref/face.csv" --features nose
check bad-model-syntax 2 study --csv "$ref/face.csv" --model "face ~ morpho_e"
check bad-icc-pair 2 study --csv "$ref/face.csv" --icc morpho_e
head -5 "$ref/face.csv" >"$work/few.csv"
check too-few-rows 2 study --csv "$work/few.csv" --model "face =~ morpho_e + morpho_g + annuli + ab + weight"
check not-identified 2 study --csv "$ref/face.csv" --model "f =~ morpho_e + morpho_g"
printf '' >"$work/empty.csv"
check empty-csv 2 study --csv "$work/empty.csv"
check no-args 2 study

finish
