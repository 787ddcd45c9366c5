#!/usr/bin/env bash
# The systemd units: `systemd-analyze verify` accepts them (with ExecStart pointed at the built
# daemon, which verify requires to exist), and rejects a unit with a deliberate error (so this
# check can fail). Usage: units_test.sh SYSTEMD_DIR FACEMORPHD
set -euo pipefail
src=$1 daemon=$2
command -v systemd-analyze >/dev/null || { echo "systemd-analyze is missing (apt-get install systemd)"; exit 1; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
for unit in "$src"/*.service; do
  name=$(basename "$unit")
  sed "s|/usr/sbin/facemorphd|$daemon|g" "$unit" > "$tmp/$name"
  if out=$(systemd-analyze verify "$tmp/$name" 2>&1) && [ -z "$out" ]; then
    echo "ok: $name"
  else
    echo "FAIL: $name: $out"; fail=1
  fi
done
# The check itself: a typo in a directive must be reported.
sed "s|/usr/sbin/facemorphd|$daemon|g; s|^Type=notify|Tpye=notify|" "$src/facemorphd.service" > "$tmp/broken.service"
if out=$(systemd-analyze verify "$tmp/broken.service" 2>&1) && [ -z "$out" ]; then
  echo "FAIL: a unit with an unknown directive passed verify"; fail=1
else
  echo "ok: the broken unit is reported ($out)"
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
