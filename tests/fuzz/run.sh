#!/usr/bin/env bash
# Runs the libFuzzer targets of tests/fuzz one after another (make fuzz; README "Fuzzing").
#   tests/fuzz/run.sh BUILD_DIR [TARGET...]      (default: every fm_fuzz_* of BUILD_DIR/tests/fuzz)
# FUZZ_SECONDS (default 30) per target. Each runs nice'd, on a fresh copy of its seed corpus
# (tests/fuzz/corpus/<target>, with dict/<target>.dict where there is one) in
# BUILD_DIR/fuzz-work/<target>/ (FUZZ_WORK= another directory), with -timeout=10
# -rss_limit_mb=2048 and a -max_len of its own. Prints per target: seconds, executions, exec/s,
# cov and ft (libFuzzer's final line), corpus size, peak RSS, and the crash/leak/timeout/oom
# artifacts; exits 1 if any target found one (the input is then in the work directory: copy it
# to tests/fuzz/regressions/<target>/ with the parser's fix).
set -u
build=$(cd "${1:?usage: run.sh BUILD_DIR [TARGET...]}" && pwd) || exit 2
shift
seconds=${FUZZ_SECONDS:-30}
here=$(cd "$(dirname "$0")" && pwd)
bin=$build/tests/fuzz
work=${FUZZ_WORK:-$build/fuzz-work}

max_len() {
  case $1 in
    protocol) echo 70000 ;;   # past kMaxLineBytes (64 KiB), for the too_large path
    ply|fakenect|config|face_model|shape_model) echo 8192 ;;
    *) echo 4096 ;;
  esac
}

targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for f in "$bin"/fm_fuzz_*; do [ -x "$f" ] && targets+=("${f##*/fm_fuzz_}"); done
fi
[ ${#targets[@]} -gt 0 ] || { echo "run.sh: no fm_fuzz_* in $bin (build with FM_FUZZ=ON)" >&2; exit 2; }

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
failed=0
summary=()
for t in "${targets[@]}"; do
  exe=$bin/fm_fuzz_$t
  [ -x "$exe" ] || { echo "run.sh: $exe is missing" >&2; failed=1; continue; }
  dir=$work/$t
  rm -rf "$dir"
  mkdir -p "$dir/corpus"
  [ -d "$here/corpus/$t" ] && cp "$here/corpus/$t"/* "$dir/corpus/" 2>/dev/null
  dict=()
  [ -f "$here/dict/$t.dict" ] && dict=(-dict="$here/dict/$t.dict")
  echo "== $t: ${seconds}s, -max_len=$(max_len "$t") (log $dir/fuzz.log)"
  start=$(date +%s)
  (cd "$dir" && nice -n 10 "$exe" -max_len="$(max_len "$t")" -timeout=10 -rss_limit_mb=2048 \
     -max_total_time="$seconds" -print_final_stats=1 -artifact_prefix="$dir/" "${dict[@]}" corpus \
     >fuzz.log 2>&1)
  rc=$?
  took=$(( $(date +%s) - start ))
  log=$dir/fuzz.log
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$log" | tail -1)
  last=$(grep -E '^#[0-9]+.*cov: ' "$log" | tail -1)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
  corp=$(sed -n 's/.* corp: \([0-9]*\/[0-9A-Za-z]*\).*/\1/p' <<<"$last")
  artifacts=$(cd "$dir" && ls -d crash-* leak-* timeout-* oom-* slow-unit-* 2>/dev/null | tr '\n' ' ')
  crashes=$(cd "$dir" && ls -d crash-* 2>/dev/null | wc -l)
  leaks=$(cd "$dir" && ls -d leak-* 2>/dev/null | wc -l)
  timeouts=$(cd "$dir" && ls -d timeout-* 2>/dev/null | wc -l)
  ooms=$(cd "$dir" && ls -d oom-* 2>/dev/null | wc -l)
  status=ok
  if [ $rc -ne 0 ] || [ -n "$artifacts" ]; then
    status="FAILED (exit $rc) $artifacts"
    failed=1
    grep -E -m 20 'ERROR|SUMMARY|fuzz check failed|runtime error|#[0-9]+ 0x' "$log" | head -20
  fi
  line=$(printf '%-12s %5ss  execs %-10s exec/s %-7s cov %-6s ft %-6s corpus %-10s rss %sMB  crashes %s leaks %s timeouts %s ooms %s  %s' \
    "$t" "$took" "${execs:-?}" "${rate:-?}" "${cov:-?}" "${ft:-?}" "${corp:-?}" "${rss:-?}" "$crashes" "$leaks" "$timeouts" "$ooms" "$status")
  echo "$line"
  summary+=("$line")
done
echo "== fuzz summary (FUZZ_SECONDS=$seconds)"
printf '%s\n' "${summary[@]}"
exit $failed
