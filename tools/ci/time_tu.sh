#!/usr/bin/env bash
# Compiler launcher that logs the cost of each translation unit (issue 19, section 3):
#   cmake -DCMAKE_CXX_COMPILER_LAUNCHER=$PWD/tools/ci/time_tu.sh ...   (measure.sh does it with FM_TIME_TU=1)
# Appends "<wall s> <user s> <sys s> <object>" to $FM_TU_LOG (default: tu_times.log in the
# directory the build tool runs the compiler from). No cache: it measures, it does not speed up.
# Summary: sort -k2,2nr "$FM_TU_LOG" | head   (user seconds = the figure a loaded machine keeps).
log=${FM_TU_LOG:-tu_times.log}
obj=?
prev=
for a in "$@"; do
  [ "$prev" = -o ] && obj=$a
  prev=$a
done
TIMEFORMAT='%R %U %S'
{ time "$@" 2>&4; } 4>&2 2>"$log.$$"
rc=$?
# The time keyword reports on the last line of the group's stderr (the compiler's stderr goes to fd 4).
printf '%s %s\n' "$(tail -n1 "$log.$$")" "$obj" >>"$log"
rm -f "$log.$$"
exit $rc
