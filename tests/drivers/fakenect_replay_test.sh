#!/usr/bin/env bash
# A simulated recording replayed through Debian's fakenect wrapper and libfreenect's own API:
# every depth frame must arrive with the bytes that were written.
# Usage: fakenect_replay_test.sh FACEMORPH CHECK_PROGRAM
set -eu
fm=$1 check=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$fm" simulate --out "$work/rec" --frames 6 --subject-seed 5 --sex m --fat 0.4 --seed 9 >/dev/null
command -v fakenect >/dev/null || { echo "fakenect wrapper missing (package libfreenect-bin)"; exit 1; }
fakenect "$work/rec" "$check" "$work/rec"
