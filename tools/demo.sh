#!/usr/bin/env bash
# `make demo`: the appliance end to end, no hardware. Usage: tools/demo.sh BUILD_DIR [OUT_DIR]
#
#  1. The simulated Kinect v1 records one person four times, as four weekly visits with rising
#     adiposity (a generated head, fat 0.30 -> 0.60; 150 frames each, the fakenect format).
#  2. facemorphd starts on those recordings (sensor replay:DIR plays one per scan, paced at
#     the sensor's 30 Hz) with a state directory and socket of its own under OUT_DIR.
#  3. facemorphctl enrols the person, scans them four times (each scan waits for the result),
#     enters a reference weight per visit, and prints the history: the four measurements and
#     their change since the first scan.
#  4. facemorphd is stopped with SIGTERM.
# OUT_DIR (default demo-out) keeps the recordings, the database and the daemon's log.
set -euo pipefail
build=${1:?usage: demo.sh BUILD_DIR [OUT_DIR]}
out=${2:-demo-out}
facemorph=$build/tools/facemorph
ctl=$build/tools/facemorphctl
daemon=$build/daemon/facemorphd
for b in "$facemorph" "$ctl" "$daemon"; do [ -x "$b" ] || { echo "demo: $b is missing (make demo builds it)"; exit 1; }; done

mkdir -p "$out"
out=$(cd "$out" && pwd)
rec=$out/recordings state=$out/state run=$out/run
# Only what this script made is replaced.
for d in "$state" "$run"; do rm -rf "$d"; done
mkdir -p "$rec" "$state" "$run"
socket=$run/facemorphd.sock
export FACEMORPH_SOCKET=$socket

echo "== 1. recording one person at four weekly visits (simulated Kinect v1, 150 frames each)"
fats=(0.30 0.40 0.50 0.60)
for i in 0 1 2 3; do
  dir=$rec/week$((i + 1))
  if [ ! -f "$dir/INDEX.txt" ]; then
    rm -rf "$dir"
    "$facemorph" simulate --out "$dir" --subject-seed 1 --sex f --fat "${fats[$i]}" --seed $((40 + i)) >/dev/null
  fi
  echo "   week $((i + 1)): adiposity ${fats[$i]} -> $dir"
done

echo "== 2. starting facemorphd (sensor replay:$rec, state $state)"
: > "$out/facemorphd.conf"
"$daemon" --config "$out/facemorphd.conf" --sensor "replay:$rec" --state-dir "$state" --socket "$socket" \
  -o socket_group= -o replay_rate_hz=30 2> "$out/facemorphd.log" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null || true' EXIT
for _ in $(seq 100); do
  "$ctl" status >/dev/null 2>&1 && break
  kill -0 $pid 2>/dev/null || { echo "demo: facemorphd exited:"; cat "$out/facemorphd.log"; exit 1; }
  sleep 0.1
done
"$ctl" status

echo "== 3. enrolling and scanning"
user=$("$ctl" add-user "Demo Person" --sex f --birth-year 1980 --height-m 1.65)
echo "   enrolled user $user"
weights=(68.0 70.5 73.0 75.5)
for i in 0 1 2 3; do
  echo "   week $((i + 1)): scanning (turn the head slowly left and right)..."
  "$ctl" scan "$user" --wait 2>&1 | sed 's/^/     /'
  "$ctl" add-reference "$user" weight "${weights[$i]}" kg >/dev/null
done
echo
"$ctl" history "$user"

echo
echo "== 4. stopping facemorphd (SIGTERM)"
kill -TERM $pid
wait $pid && echo "   facemorphd stopped cleanly" || echo "   facemorphd exited with status $?"
trap - EXIT
echo "   memory and timings: see $out/facemorphd.log; the database: $state/facemorph.db"
echo "   (the four recordings stand for four weekly visits; each scan is stamped with the time it ran)"
