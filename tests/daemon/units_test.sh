#!/usr/bin/env bash
# The systemd integration (issue 18): `systemd-analyze verify` accepts every unit (with ExecStart
# pointed at the built daemon, which verify requires to exist) and rejects a unit with a
# deliberate error (so this check can fail); `systemd-analyze security --offline` scores the
# service's exposure at most 2.0; the daemon accepts the unit's own ExecStart arguments with the
# shipped configuration file and puts its state and socket where the unit's directories are;
# sysusers.d and tmpfiles.d apply to an empty root; the udev rules are well formed.
# Usage: units_test.sh SYSTEMD_DIR FACEMORPHD MAN_DIR [EMULATOR...]: MAN_DIR holds the man pages
# the units' Documentation= names (verify looks them up with man(1)); EMULATOR runs a
# cross-built FACEMORPHD (CMAKE_CROSSCOMPILING_EMULATOR: qemu-aarch64 and its arguments).
set -euo pipefail
src=$(cd "$1" && pwd) daemon=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")
export MANPATH=$3
emulator=("${@:4}")
command -v systemd-analyze >/dev/null || { echo "systemd-analyze is missing (apt-get install systemd)"; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
mkdir "$tmp/units"
for unit in "$src"/*.service "$src"/*.socket; do
  sed "s|/usr/sbin/facemorphd|$daemon|g" "$unit" > "$tmp/units/$(basename "$unit")"
done
for unit in "$tmp"/units/*; do
  name=$(basename "$unit")
  if out=$(systemd-analyze verify "$unit" 2>&1) && [ -z "$out" ]; then
    echo "ok: verify $name"
  else
    echo "FAIL: verify $name: $out"; fail=1
  fi
done
# The check itself: a typo in a directive must be reported.
sed "s|^Type=notify|Tpye=notify|" "$tmp/units/facemorphd.service" > "$tmp/broken.service"
if out=$(systemd-analyze verify "$tmp/broken.service" 2>&1) && [ -z "$out" ]; then
  echo "FAIL: a unit with an unknown directive passed verify"; fail=1
else
  echo "ok: the broken unit is reported ($out)"
fi

# The exposure score (issue 18: at most 2.0, "OK"); 10 is an unhardened unit.
max_exposure=2.0
score_of() { systemd-analyze security --offline=true --no-pager "$1" 2>&1 | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\) .*/\1/p'; }
score=$(score_of "$tmp/units/facemorphd.service")
if [ -z "$score" ]; then
  echo "FAIL: systemd-analyze security printed no exposure level"; fail=1
elif awk -v s="$score" -v m="$max_exposure" 'BEGIN { exit !(s <= m) }'; then
  echo "ok: exposure $score (at most $max_exposure)"
else
  echo "FAIL: exposure $score is above $max_exposure"; fail=1
fi
# ... and the score reacts: the unit without its hardening block scores worse.
sed '/^# Hardening/,/^\[Install\]/{/^\[Install\]/!d}' "$tmp/units/facemorphd.service" > "$tmp/bare.service"
bare=$(score_of "$tmp/bare.service")
if [ -n "$bare" ] && awk -v s="$bare" -v m="$max_exposure" 'BEGIN { exit !(s > m) }'; then
  echo "ok: without the hardening block the exposure is $bare"
else
  echo "FAIL: the unhardened unit scored '$bare'"; fail=1
fi

# The unit's ExecStart, as systemd would run it, with the shipped configuration: the arguments
# parse and the effective state_dir / socket are the unit's StateDirectory / RuntimeDirectory.
unit=$src/facemorphd.service
exec_args=$(sed -n 's|^ExecStart=/usr/sbin/facemorphd ||p' "$unit")
conf_path=$(sed -n 's|.*--config \([^ ]*\).*|\1|p' <<<"$exec_args")
[ "$conf_path" = /etc/facemorph/facemorphd.conf ] || { echo "FAIL: ExecStart's --config is '$conf_path'"; fail=1; }
# shellcheck disable=SC2086  # ExecStart is split on blanks, as systemd splits it (no quotes in it)
set -- $exec_args
args=()
while [ $# -gt 0 ]; do
  if [ "$1" = --config ]; then args+=(--config "$src/facemorphd.conf"); shift 2; else args+=("$1"); shift; fi
done
if eff=$("${emulator[@]}" "$daemon" "${args[@]}" --check-config 2>&1); then
  echo "ok: facemorphd accepts the unit's ExecStart arguments with the shipped configuration"
else
  echo "FAIL: facemorphd ${args[*]} --check-config: $eff"; fail=1
fi
state_dir=/var/lib/$(sed -n 's/^StateDirectory=//p' "$unit")
run_dir=/run/$(sed -n 's/^RuntimeDirectory=//p' "$unit")
grep -qx "state_dir = $state_dir" <<<"$eff" && echo "ok: state_dir = $state_dir (StateDirectory)" \
  || { echo "FAIL: state_dir is not $state_dir: $(grep state_dir <<<"$eff")"; fail=1; }
sock=$(sed -n 's/^socket = //p' <<<"$eff")
[ "$(dirname "$sock")" = "$run_dir" ] && echo "ok: socket $sock (RuntimeDirectory)" \
  || { echo "FAIL: socket $sock is not in $run_dir"; fail=1; }
listen=$(sed -n 's/^ListenStream=//p' "$src/facemorphd.socket")
[ "$listen" = "$sock" ] && echo "ok: facemorphd.socket listens on $sock" || { echo "FAIL: facemorphd.socket listens on '$listen', the daemon on $sock"; fail=1; }

# sysusers.d and tmpfiles.d, applied to an empty root as the package's postinst applies them.
root=$tmp/root; mkdir -p "$root/etc" "$root/run"
if out=$(systemd-sysusers --root="$root" "$src/sysusers.d/facemorph.conf" 2>&1); then
  for g in facemorph facemorph-admin; do
    grep -q "^$g:" "$root/etc/group" && echo "ok: sysusers: group $g" || { echo "FAIL: sysusers: no group $g"; fail=1; }
  done
  grep -Eq '^facemorph:x:[0-9]+:[0-9]+:[^:]*:/var/lib/facemorph:/usr/sbin/nologin$' "$root/etc/passwd" \
    && echo "ok: sysusers: system user facemorph, home $state_dir, no login" || { echo "FAIL: sysusers: $(cat "$root/etc/passwd")"; fail=1; }
else
  echo "FAIL: systemd-sysusers: $out"; fail=1
fi
if [ "$(id -u)" = 0 ]; then  # tmpfiles chowns to facemorph: root only
  if out=$(systemd-tmpfiles --root="$root" --create "$src/tmpfiles.d/facemorph.conf" 2>&1) \
     && [ "$(stat -c '%a' "$root$run_dir")" = "$(sed -n 's/^RuntimeDirectoryMode=0*//p' "$unit")" ]; then
    echo "ok: tmpfiles: $run_dir with the unit's RuntimeDirectoryMode"
  else
    echo "FAIL: tmpfiles: $out $(stat -c '%a %U' "$root$run_dir" 2>&1)"; fail=1
  fi
else
  echo "skip: tmpfiles --create (chown) needs root"
fi

# The udev rules: every rule line is KEY=="value" matches followed by assignments, for the USB
# ids the sensors have (udevadm has no offline verify in Debian 12's systemd 252).
rules=$src/60-facemorph.rules
if [ -f "$rules" ]; then
  bad_lines=$(grep -v '^#' "$rules" | grep -v '^$' | grep -Ev '^SUBSYSTEM=="[a-z]+"(, (ATTR\{[a-zA-Z]+\}|KERNEL)=="[][0-9a-z|*-]+")*, GROUP="facemorph", MODE="0660"$' || true)
  if [ -n "$bad_lines" ]; then echo "FAIL: udev rule lines: $bad_lines"; fail=1; else echo "ok: udev rules well-formed"; fi
  for id in '"045e".*02ae' '"045e".*02b0' '"1d27".*0600' '"1d27".*0601' '"1d27".*0609' '"2bc5"' 'gpiochip'; do
    grep -Eq "$id" "$rules" && echo "ok: udev: $id" || { echo "FAIL: udev: no rule for $id"; fail=1; }
  done
else
  echo "FAIL: $rules is missing"; fail=1
fi
exit $fail
