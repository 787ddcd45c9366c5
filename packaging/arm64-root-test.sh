#!/usr/bin/env bash
# The arm64 packages, checked on this amd64 machine (issue 18, section 3; part of
# `make package-test`). A real arm64 root under qemu needs binfmt_misc registered for aarch64,
# a change to the whole machine that this test does not make (debootstrap's second stage and
# dpkg's maintainer scripts exec arm64 programs, which qemu-user does not follow on its own).
# Instead:
#  1. apt, configured as an empty arm64 Debian 12 system (APT::Architecture=arm64, an empty
#     dpkg status, the archive's arm64 indices), resolves and downloads the dependencies of the
#     three packages: their Depends are satisfiable from the archive as they stand;
#  2. the packages and the dependencies apt chose are unpacked into build/arm64-root; every
#     NEEDED library of the three programs, transitively, is in it (nothing taken from this
#     machine's own arm64 multiarch libraries);
#  3. the unpacked arm64 programs run under qemu-aarch64 with that root as their prefix: the
#     installed facemorph simulates a recording, facemorphd (the unit's ExecStart arguments,
#     the state and socket paths moved into the test's folder) serves it, facemorphctl enrols,
#     scans and reads the history, SIGTERM stops the daemon.
# What it does not do: run dpkg's maintainer scripts (sysusers, tmpfiles, deb-systemd-helper)
# for arm64; those are shell scripts that do not depend on the architecture and run in the
# amd64 clean root (clean-root-test.sh).
# Usage: packaging/arm64-root-test.sh DEB_DIR   (root, or sudo: apt's download)
set -euo pipefail
debs=$(cd "${1:?usage: arm64-root-test.sh DEB_DIR}" && pwd)
src=$(cd "$(dirname "$0")/.." && pwd)
[ "$(id -u)" = 0 ] || { echo "arm64-root-test: needs root (apt): run it with sudo" >&2; exit 2; }
dpkg --print-foreign-architectures | grep -qx arm64 || { echo "arm64-root-test: dpkg has no arm64 architecture (make cross-deps)" >&2; exit 2; }
qemu=$(command -v qemu-aarch64 || command -v qemu-aarch64-static || true)
[ -n "$qemu" ] || { echo "arm64-root-test: qemu-aarch64 is missing (apt-get install qemu-user)" >&2; exit 2; }
version=$(dpkg-parsechangelog -l "$src/packaging/debian/changelog" -SVersion)
files=("$debs/facemorphd_${version}_arm64.deb" "$debs/facemorph-tools_${version}_arm64.deb" "$debs/facemorph-models_${version}_all.deb")
for f in "${files[@]}"; do [ -f "$f" ] || { echo "arm64-root-test: $f is missing (make package)" >&2; exit 2; }; done

t0=$(date +%s)
work=$src/build/arm64-check
root=$src/build/arm64-root
fail=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*"; fail=1; }
daemon=
trap '[ -z "$daemon" ] || kill "$daemon" 2>/dev/null || true' EXIT
rm -rf "$work" "$root"
mkdir -p "$work/archives/partial" "$work/lists" "$root"
: > "$work/status"

echo "== 1. apt as an empty arm64 system: resolve and download the dependencies"
apt_arm64=(apt-get -q -o APT::Architecture=arm64 -o APT::Architectures::=arm64 -o Dir::State::status="$work/status"
           -o Dir::Cache="$work" -o Dir::Cache::archives="$work/archives" -o Dir::State::Lists=/var/lib/apt/lists
           -o APT::Sandbox::User=root -o APT::Install-Recommends=false -o Debug::NoLocking=true)
if out=$("${apt_arm64[@]}" install --download-only -y "${files[@]}" 2>&1); then
  n=$(ls "$work/archives"/*.deb 2>/dev/null | wc -l)
  ok "apt resolved the arm64 Depends from the archive: $n packages downloaded"
else
  bad "apt: $out"; exit 1
fi
# The packages apt would install, for the record.
ls "$work/archives"/*.deb | xargs -n1 basename | sed 's/_.*//' | tr '\n' ' ' > "$work/chosen.txt"; echo >> "$work/chosen.txt"

echo "== 2. unpacked into $root; every NEEDED library present"
for d in "$work/archives"/*.deb "${files[@]}"; do dpkg-deb -x "$d" "$root"; done
# Debian 12 is merged-/usr: /lib, /bin, /sbin are links into /usr (usrmerge, done by debootstrap).
for d in lib bin sbin; do
  if [ -d "$root/$d" ] && [ ! -L "$root/$d" ]; then cp -a "$root/$d/." "$root/usr/$d/" && rm -rf "${root:?}/$d"; fi
  ln -sfn "usr/$d" "$root/$d"
done
missing=
declare -A seen=()
queue=("$root/usr/sbin/facemorphd" "$root/usr/bin/facemorph" "$root/usr/bin/facemorphctl")
while [ ${#queue[@]} -gt 0 ]; do
  f=${queue[0]}; queue=("${queue[@]:1}")
  for lib in $(readelf -d "$f" | sed -n 's/.*(NEEDED).*\[\(.*\)\]/\1/p'); do
    [ -z "${seen[$lib]:-}" ] || continue
    seen[$lib]=1
    p=$(ls "$root"/usr/lib/aarch64-linux-gnu/"$lib" "$root"/usr/lib/"$lib" 2>/dev/null | head -n1 || true)
    if [ -n "$p" ]; then queue+=("$(readlink -f "$p")"); else missing+=" $lib"; fi
  done
done
[ -z "$missing" ] && ok "${#seen[@]} libraries needed, all in the root" || bad "not in the packages apt chose:$missing"
interp=$(readelf -l "$root/usr/sbin/facemorphd" | sed -n 's/.*Requesting program interpreter: \(.*\)]/\1/p')
[ -e "$root$interp" ] && ok "interpreter $interp" || bad "no $interp in the root"

echo "== 3. the programs under $qemu (prefix $root)"
run() { "$qemu" -L "$root" -E LD_LIBRARY_PATH=/usr/lib/aarch64-linux-gnu "$@"; }
v=$(run "$root/usr/sbin/facemorphd" --version 2>&1) && ok "facemorphd --version: $v" || bad "facemorphd --version: $v"
rec=$work/recordings; state=$work/state; sock=$work/run/facemorphd.sock
mkdir -p "$rec" "$state" "$work/run"
ts=$(date +%s)
run "$root/usr/bin/facemorph" simulate --out "$rec/visit1" --subject-seed 1 --sex f --fat 0.4 --seed 41 >/dev/null \
  && ok "facemorph simulate (arm64) in $(( $(date +%s) - ts )) s" || bad "facemorph simulate"
unit=$root/lib/systemd/system/facemorphd.service
# The unit's ExecStart arguments, with the state and socket in the test's folder (no root here
# to own /var/lib and /run) and the sensor on the recording; the paced replay would drop frames
# under emulation, so frames go as fast as the emulated pipeline takes them.
set -- $(sed -n 's|^ExecStart=/usr/sbin/facemorphd ||p' "$unit")
args=()
while [ $# -gt 0 ]; do
  case $1 in
    --config) args+=(--config "$root/etc/facemorph/facemorphd.conf"); shift 2 ;;
    --state-dir) args+=(--state-dir "$state"); shift 2 ;;
    --socket) args+=(--socket "$sock"); shift 2 ;;
    *) args+=("$1"); shift ;;
  esac
done
# (qemu itself in the background, not a shell around it: $daemon is the process SIGTERM goes to)
"$qemu" -L "$root" -E LD_LIBRARY_PATH=/usr/lib/aarch64-linux-gnu "$root/usr/sbin/facemorphd" "${args[@]}" \
  --sensor "replay:$rec" -o replay_rate_hz=0 -o socket_group= 2> "$work/facemorphd.log" &
daemon=$!
ctl() { FACEMORPH_SOCKET=$sock run "$root/usr/bin/facemorphctl" "$@"; }
for _ in $(seq 600); do ctl status >/dev/null 2>&1 && break; kill -0 $daemon 2>/dev/null || break; sleep 0.2; done
ctl status >/dev/null 2>&1 && ok "facemorphd (arm64) ready" || { bad "facemorphd did not come up"; cat "$work/facemorphd.log"; exit 1; }
id_=$(ctl add-user "Arm Root" --sex f --birth-year 1980 --height-m 1.65) && ok "add-user -> $id_" || bad "add-user"
ts=$(date +%s)
if scan=$(ctl scan "$id_" --wait --timeout 900 2>&1); then ok "scan in $(( $(date +%s) - ts )) s: $(tr '\n' ' ' <<<"$scan" | cut -c1-160)"; else bad "scan: $scan"; fi
hist=$(ctl history "$id_" --csv 2>&1) && [ "$(wc -l <<<"$hist")" -ge 2 ] && ok "history: $(tail -n1 <<<"$hist" | cut -c1-160)" || bad "history: $hist"
kill -TERM $daemon
if wait $daemon; then ok "SIGTERM: exit 0 ($(tail -n1 "$work/facemorphd.log"))"; else bad "facemorphd exited with $?"; fi
daemon=
echo "arm64-root-test: $([ $fail = 0 ] && echo passed || echo FAILED) in $(( $(date +%s) - t0 )) s (apt chose: $(cat "$work/chosen.txt"))"
exit $fail
