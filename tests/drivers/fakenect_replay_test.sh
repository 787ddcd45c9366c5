#!/usr/bin/env bash
# A simulated recording replayed through libfreenect's own fakenect build and its API: every
# depth frame must arrive with the bytes that were written. Does what Debian's `fakenect`
# wrapper does (FAKENECT_PATH, and the fakenect libfreenect first on the library path), but for
# the target's library directory, so that it also runs under qemu for the board.
# Usage: fakenect_replay_test.sh FAKENECT_LIBDIR FACEMORPH CHECK_PROGRAM [EMULATOR...]
set -eu
libdir=$1 fm=$2 check=$3
shift 3
emu=("$@")
[ -e "$libdir/libfreenect.so.0.5" ] || { echo "no fakenect libfreenect in $libdir (package libfreenect0.5)"; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
replay() {  # replay DIR [accel]
  if [ ${#emu[@]} -gt 0 ]; then
    # qemu-user passes its own environment to the guest with -E.
    "${emu[@]}" -E "FAKENECT_PATH=$1" -E "LD_LIBRARY_PATH=$libdir" "$check" "$@"
  else
    FAKENECT_PATH="$1" LD_LIBRARY_PATH="$libdir${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" "$check" "$@"
  fi
}
"${emu[@]}" "$fm" simulate --out "$work/rec" --frames 6 --subject-seed 5 --sex m --fat 0.4 --seed 9 >/dev/null
replay "$work/rec"
# What fakenect-record writes (no sidecar, accelerometer dumps and RGB frames interleaved):
# fakenect replays its depth frames and takes its accelerometer dumps.
"${emu[@]}" "$fm" simulate --out "$work/raw" --format fakenect-record --rgb-every 2 --frames 6 --subject-seed 5 --seed 9 >/dev/null
replay "$work/raw" accel
