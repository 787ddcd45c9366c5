# Shared helpers of the CLI end-to-end scripts (sourced, not run).
# Usage, at the top of a script: source "$(dirname "$0")/cli_lib.sh" [emulator...] path/to/facemorph
# Sets FM (the command to run, emulator first), work (a temporary directory removed on exit),
# and the pass/fail counters that `finish` reports.
set -u
FM=("$@")
# Run through an emulator (the cross build's qemu-aarch64): the scripts leave out there what
# repeats the same arithmetic on other inputs, saying so (skip NAME WHY).
emulated=false
[ "$#" -gt 1 ] && emulated=true
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
pass=0 fail=0

ok() { echo "ok   $1"; pass=$((pass+1)); }
bad() { echo "FAIL $1"; fail=$((fail+1)); }

# check NAME EXPECTED_STATUS ARGS...: runs facemorph ARGS (stdout in $work/out, stderr in
# $work/err); a failure must explain itself on exactly one line of stderr.
check() {
  local name=$1 want=$2; shift 2
  "${FM[@]}" "$@" >"$work/out" 2>"$work/err"
  local got=$?
  local lines; lines=$(wc -l <"$work/err")
  if [ "$got" -ne "$want" ]; then bad "$name: status $got, expected $want; stderr: $(head -c 300 "$work/err")"; return; fi
  if [ "$want" -ne 0 ] && [ "$lines" -ne 1 ]; then bad "$name: expected one line on stderr, got $lines: $(head -c 300 "$work/err")"; return; fi
  if [ "$want" -ne 0 ]; then ok "$name $(cat "$work/err")"; else ok "$name"; fi
}

# has_keys FILE KEY...: each "KEY": appears in FILE (a JSON document).
has_keys() {
  local f=$1; shift
  for key in "$@"; do
    if grep -q "\"$key\":" "$f"; then pass=$((pass+1)); else bad "json key $key missing in $(basename "$f")"; fi
  done
}

# expect NAME PATTERN: the last output ($work/out) matches PATTERN (grep).
expect() {
  if grep -q -- "$2" "$work/out"; then pass=$((pass+1)); else bad "$1: no match for $2"; fi
}

# skip NAME WHY: a check left out of the emulated run, said in the output.
skip() { echo "skip $1 (under the emulator: $2)"; }

# same_bytes NAME A B
same_bytes() { if cmp -s "$2" "$3"; then ok "$1"; else bad "$1: $2 and $3 differ"; fi; }

finish() {
  echo "$pass passed, $fail failed"
  [ "$fail" -eq 0 ]
}
