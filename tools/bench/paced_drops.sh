#!/usr/bin/env bash
# Frames facemorphd drops on a replayed sensor paced at the Kinect's 30 Hz (issue 19 section 2,
# issue 17): SCANS scans of one simulated 150-frame recording, the daemon pinned to one core
# (taskset -c CPU) and, with EMULATOR set, run through it (the cross build's daemon under
# qemu-aarch64). A frame the pipeline has no free buffer for when its tick comes is dropped and
# counted (daemon/service.cpp, feed_frames); the script prints each scan's frames read and
# dropped, its outcome, and the totals.
#
# Usage: tools/bench/paced_drops.sh BUILD_DIR OUT_DIR [SCANS]
#   BUILD_DIR  a host build (its facemorph simulates, its facemorphctl scans)
#   DAEMON     the facemorphd to run (default BUILD_DIR/daemon/facemorphd)
#   EMULATOR   e.g. "qemu-aarch64 -L /usr/aarch64-linux-gnu -E LD_LIBRARY_PATH=/usr/aarch64-linux-gnu/lib
#              -cpu cortex-a72", the cross toolchain's CMAKE_CROSSCOMPILING_EMULATOR (default: none).
#              Without that LD_LIBRARY_PATH the board daemon under qemu-user spun at 100 % after
#              "listening" and never got ready (12 min, 2026-12-23; with it: ready in seconds);
#              the cause is not established (two arm64 C libraries on the search path, likely).
#   CPU        the core the daemon (and the emulator) is pinned to (default 1)
set -euo pipefail
build=${1:?usage: paced_drops.sh BUILD_DIR OUT_DIR [SCANS]}
out=${2:?usage: paced_drops.sh BUILD_DIR OUT_DIR [SCANS]}
scans=${3:-20}
daemon=${DAEMON:-$build/daemon/facemorphd}
cpu=${CPU:-1}
read -r -a emulator <<<"${EMULATOR:-}"
facemorph=$build/tools/facemorph ctl=$build/tools/facemorphctl
for b in "$facemorph" "$ctl" "$daemon"; do [ -x "$b" ] || { echo "paced_drops: $b is missing" >&2; exit 1; }; done
models=$(cd "$(dirname "$0")/../../data" && pwd)

mkdir -p "$out"
out=$(cd "$out" && pwd)
rec=$out/recording state=$out/state
rm -rf "$state" "$out/sock"
[ -f "$rec/INDEX.txt" ] || "$facemorph" simulate --out "$rec" --subject-seed 2 --seed 7 >/dev/null
export FACEMORPH_SOCKET=$out/sock
: >"$out/empty.conf"
taskset -c "$cpu" "${emulator[@]}" "$daemon" --config "$out/empty.conf" --sensor "replay:$rec" --state-dir "$state" \
  --socket "$FACEMORPH_SOCKET" -o socket_group= -o replay_rate_hz=30 \
  -o shape_model="$models/ssm/face_model.fmssm" -o pose_model="$models/pose/head_model.fmhm" 2>"$out/facemorphd.log" &
pid=$!
trap 'kill -TERM $pid 2>/dev/null || true; wait $pid 2>/dev/null || true' EXIT
for _ in $(seq 600); do
  "$ctl" status >/dev/null 2>&1 && break
  kill -0 $pid 2>/dev/null || { echo "paced_drops: facemorphd exited:" >&2; cat "$out/facemorphd.log" >&2; exit 1; }
  sleep 0.1
done
user=$("$ctl" add-user "Paced")
echo "daemon: ${EMULATOR:+$EMULATOR }$daemon on core $cpu, replay at 30 Hz, $scans scans of $rec"
# field NAME JSON: the first value of "NAME" in JSON (a number or a bare string).
field() { { grep -o "\"$1\": *[^,}]*" <<<"$2" || true; } | head -1 | sed 's/.*: *//; s/"//g'; }
dropped_before=0 total_frames=0 stored=0
for i in $(seq "$scans"); do
  # A stored scan prints its record (frames_total, the frames the pipeline took); the drops
  # are the daemon's count (status frames_dropped_total) since the scan before.
  r=$("$ctl" --json scan "$user" --wait --timeout 900 2>&1 || true)
  dropped_now=$(field frames_dropped_total "$("$ctl" --json status)")
  frames=$(field frames_total "$r") oc=$(field outcome "$r")
  [ -n "$oc" ] || { grep -q '"measurements"' <<<"$r" && oc=stored || oc="failed: $r"; }
  printf 'scan %2d: %s frames taken, %s dropped, %s\n' "$i" "${frames:-?}" "$((dropped_now - dropped_before))" "$oc"
  total_frames=$((total_frames + ${frames:-0})) dropped_before=$dropped_now
  [ "$oc" = stored ] && stored=$((stored + 1))
done
echo "total: $total_frames frames taken, $dropped_before dropped, $stored of $scans scans stored"
