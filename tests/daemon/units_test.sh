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
exit $fail
