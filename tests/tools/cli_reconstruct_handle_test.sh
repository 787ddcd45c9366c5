#!/usr/bin/env bash
# `facemorph reconstruct` on a short recording whose Poisson surface has a small handle at the side
# of the neck (issue 19 section 4): 16 frames, +-10 deg, simulated subject 3, noise seed 3, 14 frames
# fused. The trim refused it on x86 and on aarch64 ("2 boundary loop(s)": the mouth of the handle,
# its other end unobserved) until it grew a region that is not a disk again as a disk
# (algo/surface/trim_to_observed.h). Under qemu it runs with the board's own arithmetic (FMA).
# Usage: cli_reconstruct_handle_test.sh [emulator...] path/to/facemorph
source "$(dirname "$0")/cli_lib.sh" "$@"

check simulate 0 simulate --out "$work/rec" --frames 16 --yaw-deg 10 --subject-seed 3 --seed 3
check reconstruct 0 reconstruct "$work/rec" --out "$work/mesh.ply"
grep -q "(clean)" "$work/out" && ok "mesh is clean (one boundary loop)" || bad "mesh not clean: $(cat "$work/out")"
finish
