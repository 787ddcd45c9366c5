#!/usr/bin/env bash
# Times the three parts of `make test` step by step (issue 19, section 3), from the current
# checkout (run it in a clean clone: `git clone . /tmp/ci && cd /tmp/ci && tools/ci/measure.sh OUT`).
# For each step it records wall, user and sys seconds (user+sys is the stable figure on a shared
# machine) in OUT/steps.txt, the ctest output in OUT/<part>-test.log and, with FM_TIME_TU=1, the
# per-object compile times in OUT/<part>-tu.log (tools/ci/time_tu.sh as compiler launcher).
# Parts: host asan cross (default: all three, in the order `make test` runs them).
set -uo pipefail
out=$(realpath -m "${1:?usage: measure.sh OUTDIR [host|asan|cross ...]}"); shift
parts=${*:-host asan cross}
mkdir -p "$out"
here=$(pwd)
launcher=
[ "${FM_TIME_TU:-0}" = 1 ] && launcher="-DCMAKE_CXX_COMPILER_LAUNCHER=$here/tools/ci/time_tu.sh"
step() {  # step NAME LOG command...
  local name=$1 log=$2; shift 2
  local t0; t0=$(date +%s)
  /usr/bin/time -f "%e %U %S" -o "$out/.t" "$@" >"$log" 2>&1
  local rc=$?
  read -r wall user sys < <(tail -n 1 "$out/.t")  # after "Command exited with non-zero status N"
  printf '%-14s rc=%d wall=%7.1f s user=%7.1f s sys=%6.1f s cpu=%7.1f s load=%s\n' \
    "$name" "$rc" "$wall" "$user" "$sys" "$(awk "BEGIN{print $user + $sys}")" \
    "$(cut -d' ' -f1-3 /proc/loadavg)" | tee -a "$out/steps.txt"
  return $rc
}
make deps >/dev/null
for p in $parts; do
  export FM_TU_LOG=$out/$p-tu.log
  case $p in
    host)  step host-build  "$out/host-build.log"  make build "CMAKE_ARGS=$launcher"
           step host-test   "$out/host-test.log"   make test-host "CMAKE_ARGS=$launcher" ;;
    asan)  step asan-build  "$out/asan-build.log"  make build-asan "CMAKE_ARGS=$launcher"
           step asan-test   "$out/asan-test.log"   make test-asan "CMAKE_ARGS=$launcher" ;;
    cross) step cross-build "$out/cross-build.log" make cross-build "CROSS_CMAKE_ARGS=$launcher"
           step cross-test  "$out/cross-test.log"  make cross-test "CROSS_CMAKE_ARGS=$launcher" ;;
  esac
done
