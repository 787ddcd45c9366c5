#!/usr/bin/env bash
# The packages on a clean Debian 12 (issue 18, section 3; `make package-test`, several minutes):
#  1. debootstrap bookworm (minbase + systemd, udev, man-db: an appliance's base) into
#     build/clean-root-amd64 from the mirror apt uses on this machine;
#  2. apt installs the three .debs, their dependencies resolved from the archive;
#  3. checks the users and groups, where the files are (FHS, Debian policy), the conffile, the
#     units enabled, `systemd-analyze verify` and `security` inside the root;
#  4. starts the installed facemorphd as its unit would (ExecStart's arguments from the
#     installed unit, its user and group, UMask, no capabilities, no new privileges, the
#     StateDirectory/RuntimeDirectory with the unit's modes, systemd's environment, a notify
#     socket with the watchdog armed) on a recording the installed `facemorph simulate` makes;
#     a member of the facemorph group enrols, scans and reads the history through the installed
#     facemorphctl; someone else is refused; SIGTERM stops it cleanly; then once more through
#     socket activation (systemd-socket-activate with facemorphd.socket's settings): the client
#     connects first, the daemon takes the passed socket and answers from the same database;
#  5. where systemd-nspawn can boot the root (systemd as PID 1; it does on this machine, see
#     README), boots it: the units enabled by the postinst are active at boot (the service on
#     the socket's descriptor), the sandbox is really on (seccomp, no capabilities, own network
#     and mount namespaces, /usr read-only), a scan under the real unit, no permission errors
#     in its journal; apt purge runs there (the prerm stops the units through systemd);
#     otherwise apt purge runs in the chroot. Both: + autoremove, and the root's file list is
#     then the clean root's (the clean root is booted once before the install, so what a boot
#     writes counts as clean).
# Usage: packaging/clean-root-test.sh DEB_DIR   (root, or sudo)
set -euo pipefail
debs=$(cd "${1:?usage: clean-root-test.sh DEB_DIR}" && pwd)
src=$(cd "$(dirname "$0")/.." && pwd)
arch=amd64
[ "$(id -u)" = 0 ] || { echo "clean-root-test: needs root (debootstrap, chroot): run it with sudo" >&2; exit 2; }
[ "$(dpkg --print-architecture)" = "$arch" ] || { echo "clean-root-test: runs on amd64 only" >&2; exit 2; }
version=$(dpkg-parsechangelog -l "$src/packaging/debian/changelog" -SVersion)
pkgs=(facemorphd facemorph-tools facemorph-models)
files=("$debs/facemorphd_${version}_$arch.deb" "$debs/facemorph-tools_${version}_$arch.deb" "$debs/facemorph-models_${version}_all.deb")
for f in "${files[@]}"; do [ -f "$f" ] || { echo "clean-root-test: $f is missing (make package)" >&2; exit 2; }; done
command -v debootstrap >/dev/null || { echo "clean-root-test: debootstrap is missing (make package-test installs it)" >&2; exit 2; }

root=$src/build/clean-root-$arch
cache=$src/build/debootstrap-cache
t0=$(date +%s)
fail=0
ok() { echo "ok: $*"; }
bad() { echo "FAIL: $*"; fail=1; }
in_root() { chroot "$root" "$@"; }
listener=
# The facemorphd started by the background job JOB: JOB itself (chroot and the shells exec it)
# or its child, and in any case a process whose root is this root (never another facemorphd).
root_pid() {
  local p
  for p in "$1" $(pgrep -x -P "$1" facemorphd || true); do
    [ "$(readlink "/proc/$p/root" 2>/dev/null)" = "$root" ] && [ "$(cat "/proc/$p/comm" 2>/dev/null)" = facemorphd ] && { echo "$p"; return; }
  done
}
cleanup() {
  [ -z "$listener" ] || kill "$listener" 2>/dev/null || true
  [ -z "${nspawn:-}" ] || { kill "$nspawn" 2>/dev/null || true; wait "$nspawn" 2>/dev/null || true; nspawn=; }
  for m in dev/pts dev sys proc; do mountpoint -q "$root/$m" && umount -l "$root/$m"; done
  return 0
}
trap cleanup EXIT

# The mirror apt uses here (its bookworm main entry) and the security archive.
mirror=$(apt-get indextargets --format '$(REPO_URI) $(RELEASE) $(TARGET_OF)' 'Component: main' 2>/dev/null \
         | awk '$2 == "bookworm" && $3 == "deb" { print $1; exit }')
security=$(apt-get indextargets --format '$(REPO_URI) $(RELEASE)' 'Component: main' 2>/dev/null \
           | awk '$2 == "bookworm-security" { print $1; exit }')
[ -n "$mirror" ] || { echo "clean-root-test: apt has no bookworm main source here" >&2; exit 2; }
echo "== 1. debootstrap bookworm from $mirror into $root"
cleanup; rm -rf --one-file-system "$root"; mkdir -p "$cache"   # never into a bind-mounted /dev
debootstrap --variant=minbase --include=systemd,udev,man-db --cache-dir="$cache" bookworm "$root" "$mirror" \
  > "$src/build/clean-root-debootstrap.log" 2>&1 || { tail -20 "$src/build/clean-root-debootstrap.log"; exit 1; }
{
  echo "deb $mirror bookworm main"
  echo "deb $mirror bookworm-updates main"
  [ -z "$security" ] || echo "deb $security bookworm-security main"
} > "$root/etc/apt/sources.list"
mount_root() {
  mount -t proc proc "$root/proc"; mount -t sysfs sys "$root/sys"
  mount --bind /dev "$root/dev"; mount --bind /dev/pts "$root/dev/pts"
}
mount_root
cp /etc/resolv.conf "$root/etc/resolv.conf"
in_root apt-get update -q >/dev/null
ok "clean root in $(( $(date +%s) - t0 )) s"

# The root booted with systemd as PID 1 (systemd-nspawn, its own network namespace), where the
# machine can: the units run as systemd runs them, sandbox included. boot_root starts it and
# sets $leader (the container's PID 1, seen from here); in_boot runs a command inside.
nspawn= leader=
in_boot() { nsenter -t "$leader" -a -- "$@"; }
boot_root() {
  cleanup
  systemd-nspawn -q -D "$root" --register=no --keep-unit --private-network --console=passive -b \
    > "$src/build/clean-root-boot.log" 2>&1 &
  nspawn=$!
  local p state=
  for _ in $(seq 300); do
    leader=
    for p in $(pgrep -P "$nspawn" || true); do [ "$(cat "/proc/$p/comm" 2>/dev/null)" = systemd ] && leader=$p; done
    [ -n "$leader" ] && state=$(in_boot systemctl is-system-running 2>/dev/null || true)
    case $state in running|degraded) return 0 ;; esac
    kill -0 "$nspawn" 2>/dev/null || return 1
    sleep 0.2
  done
  return 1
}
poweroff_root() {
  in_boot systemctl poweroff >/dev/null 2>&1 || kill -TERM "$nspawn" 2>/dev/null || true
  wait "$nspawn" 2>/dev/null || true
  nspawn= leader=
  mount_root
}
# One boot of the clean root before anything is installed: what booting writes into the root
# (machine-id, random seed, systemd's state) is then part of the clean state the purge is
# compared with. No systemd-nspawn, or no boot: the booted part is left out, and said so.
booted=no
if command -v systemd-nspawn >/dev/null && boot_root; then
  booted=yes
  ok "the clean root boots (systemd $(in_boot systemctl --version | sed -n '1s/systemd \([0-9]*\).*/\1/p') as PID 1 in systemd-nspawn): $(in_boot systemctl is-system-running || true)"
  poweroff_root
else
  [ -z "$nspawn" ] || { kill "$nspawn" 2>/dev/null || true; wait "$nspawn" 2>/dev/null || true; nspawn=; }
  mountpoint -q "$root/proc" || mount_root
  echo "note: the root cannot be booted here (systemd-nspawn: $(command -v systemd-nspawn || echo missing); $(tail -n2 "$src/build/clean-root-boot.log" 2>/dev/null | tr '\n' ' ')): the units are not run under systemd"
fi

# What a clean root holds, to compare with after the purge (apt's and dpkg's own books aside).
snapshot() {
  in_root find / -xdev \( -path /proc -o -path /sys -o -path /dev -o -path /tmp -o -path /var/tmp \
    -o -path /var/lib/dpkg -o -path /var/lib/apt -o -path /var/cache -o -path /var/log \) -prune -o -print | LC_ALL=C sort
}
snapshot > "$src/build/clean-root-before.txt"

echo "== 2. apt install ${pkgs[*]}"
mkdir -p "$root/tmp/debs"; cp "${files[@]}" "$root/tmp/debs/"
in_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -q $(printf '/tmp/debs/%s ' "${files[@]##*/}") \
  > "$src/build/clean-root-install.log" 2>&1 || { tail -30 "$src/build/clean-root-install.log"; exit 1; }
ok "installed with: $(grep -c '^Setting up' "$src/build/clean-root-install.log") packages set up"

echo "== 3. users, files, units"
pw=$(in_root getent passwd facemorph || true)
uid=$(cut -d: -f3 <<<"$pw")
if [ -n "$pw" ] && [ "$uid" -lt 1000 ] && [ "$(cut -d: -f6,7 <<<"$pw")" = /var/lib/facemorph:/usr/sbin/nologin ]; then
  ok "system user: $pw"
else bad "user facemorph: '$pw'"; fi
for g in facemorph facemorph-admin; do
  gr=$(in_root getent group $g || true); [ -n "$gr" ] && ok "group: $gr" || bad "no group $g"
done
for f in /usr/sbin/facemorphd /usr/bin/facemorph /usr/bin/facemorphctl \
         /lib/systemd/system/facemorphd.service /lib/systemd/system/facemorphd.socket \
         /lib/udev/rules.d/60-facemorph.rules /usr/lib/sysusers.d/facemorph.conf /usr/lib/tmpfiles.d/facemorph.conf \
         /etc/facemorph/facemorphd.conf /usr/share/facemorph/face_model.fmssm /usr/share/facemorph/head_model.fmhm \
         /usr/share/man/man8/facemorphd.8.gz /usr/share/man/man5/facemorphd.conf.5.gz \
         /usr/share/man/man1/facemorph.1.gz /usr/share/man/man1/facemorphctl.1.gz \
         /usr/share/doc/facemorphd/copyright /usr/share/doc/facemorph-tools/copyright /usr/share/doc/facemorph-models/copyright; do
  [ -e "$root$f" ] || bad "missing $f"
done
ok "files in place"
# Every file of the packages lies in a place the FHS gives packages (no /usr/local, /opt, /var, /home).
stray=$(in_root dpkg -L "${pkgs[@]}" | grep -Ev '^(/\.|/usr(/(bin|sbin|lib|share)(/.*)?)?|/etc(/facemorph(/.*)?)?|/lib(/(systemd|udev)(/.*)?)?)$' || true)
[ -z "$stray" ] && ok "all package paths under /usr/{bin,sbin,lib,share}, /lib/{systemd,udev}, /etc/facemorph" || bad "paths: $stray"
[ "$(in_root dpkg-query -W -f='${Conffiles}' facemorphd | awk '{print $1}')" = /etc/facemorph/facemorphd.conf ] \
  && ok "conffile /etc/facemorph/facemorphd.conf" || bad "conffiles: $(in_root dpkg-query -W -f='${Conffiles}' facemorphd)"
# (owners are read inside the root: its uids are not the host's)
[ "$(in_root stat -c '%a %U:%G' /run/facemorph)" = "750 facemorph:facemorph" ] && ok "/run/facemorph 750 facemorph:facemorph (tmpfiles)" \
  || bad "/run/facemorph: $(in_root stat -c '%a %U:%G' /run/facemorph 2>&1)"
for l in multi-user.target.wants/facemorphd.service sockets.target.wants/facemorphd.socket; do
  [ -L "$root/etc/systemd/system/$l" ] && ok "enabled: $l" || bad "not enabled: $l"
done
ldd_missing=$(in_root sh -c 'ldd /usr/sbin/facemorphd /usr/bin/facemorph /usr/bin/facemorphctl' | grep 'not found' || true)
[ -z "$ldd_missing" ] && ok "every shared library resolved (Depends complete)" || bad "libraries: $ldd_missing"
out=$(in_root systemd-analyze verify /lib/systemd/system/facemorphd.service /lib/systemd/system/facemorphd.socket 2>&1) && [ -z "$out" ] \
  && ok "systemd-analyze verify (inside the root)" || bad "verify: $out"
score=$(in_root systemd-analyze security --offline=true --no-pager /lib/systemd/system/facemorphd.service 2>&1 | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\) .*/\1/p')
awk -v s="$score" 'BEGIN { exit !(s != "" && s <= 2.0) }' && ok "exposure $score" || bad "exposure '$score'"

echo "== 4. facemorphd as the unit starts it"
unit=$root/lib/systemd/system/facemorphd.service
key() { sed -n "s/^$1=//p" "$unit" | tail -n1; }
exec_start=$(key ExecStart)
conf=$(sed -n 's|.*--config \([^ ]*\).*|\1|p' <<<"$exec_start")
state=/var/lib/$(key StateDirectory) run=/run/$(key RuntimeDirectory) confdir=/etc/$(key ConfigurationDirectory)
user=$(key User) group=$(key Group) umask_=$(key UMask)
watchdog_usec=$(( $(key WatchdogSec) * 1000000 ))
# The directories as systemd makes them for the unit (owner User/Group, the unit's modes).
install -d -m "$(key StateDirectoryMode)" -o "$uid" -g "$(in_root getent group "$group" | cut -d: -f3)" "$root$state"
install -d -m "$(key RuntimeDirectoryMode)" -o "$uid" -g "$(in_root getent group "$group" | cut -d: -f3)" "$root$run"
# A recording, made by the installed CLI; the configuration points the sensor at it, as an
# administrator would (the unit's arguments stay as they are).
in_root install -d -m 0755 /srv/facemorph-test
in_root facemorph simulate --out /srv/facemorph-test/visit1 --subject-seed 1 --sex f --fat 0.4 --seed 41 >/dev/null
in_root chmod -R a+rX /srv/facemorph-test
printf '\n# clean-root test\nsensor = replay:/srv/facemorph-test\n' >> "$root$conf"
# systemd's side of the notify protocol, on the host, at a path inside the root.
python3 "$src/packaging/notify-listen.py" "$root/run/fm-notify.sock" "$src/build/clean-root-notify.log" &
listener=$!
: > "$src/build/clean-root-notify.log"
for _ in $(seq 50); do [ -S "$root/run/fm-notify.sock" ] && break; sleep 0.1; done
env_i="PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8 USER=$user LOGNAME=$user HOME=$state SHELL=/usr/sbin/nologin"
env_i+=" STATE_DIRECTORY=$state RUNTIME_DIRECTORY=$run CONFIGURATION_DIRECTORY=$confdir NOTIFY_SOCKET=/run/fm-notify.sock WATCHDOG_USEC=$watchdog_usec"
# The unit's process as a script: UMask, working directory /, User/Group with their groups, no
# new privileges, an empty bounding set (CapabilityBoundingSet=), systemd's environment, the
# notify socket and watchdog, the activation socket when there is one; then ExecStart.
cat > "$root/tmp/fm-as-unit.sh" <<EOS
#!/bin/sh
umask $umask_
cd /
exec setpriv --reuid=$user --regid=$group --init-groups --no-new-privs --bounding-set=-all --inh-caps=-all \\
  env -i $env_i WATCHDOG_PID=\$\$ \${LISTEN_FDS:+LISTEN_FDS=\$LISTEN_FDS LISTEN_PID=\$\$} $exec_start
EOS
in_root /bin/sh /tmp/fm-as-unit.sh 2> "$src/build/clean-root-facemorphd.log" &
daemon=$!
for _ in $(seq 200); do grep -q 'READY=1' "$src/build/clean-root-notify.log" && break; kill -0 $daemon 2>/dev/null || break; sleep 0.1; done
grep -q 'READY=1' "$src/build/clean-root-notify.log" && ok "READY=1 received" || { bad "no READY=1"; cat "$src/build/clean-root-facemorphd.log"; }
pid=$(root_pid "$daemon")
[ -n "$pid" ] || { bad "no facemorphd process in the root"; cat "$src/build/clean-root-facemorphd.log"; exit 1; }
[ "$(stat -c %u "/proc/$pid")" = "$uid" ] && ok "facemorphd runs as facemorph (pid $pid, uid $uid)" || bad "facemorphd runs as uid $(stat -c %u /proc/$pid)"
caps=$(sed -n 's/^CapBnd:\s*//p' "/proc/$pid/status") nnp=$(sed -n 's/^NoNewPrivs:\s*//p' "/proc/$pid/status")
[ "$caps" = 0000000000000000 ] && [ "$nnp" = 1 ] && ok "no capabilities (CapBnd $caps), NoNewPrivs $nnp" || bad "CapBnd $caps NoNewPrivs $nnp"
[ "$(in_root stat -c '%a %G' "$run/facemorphd.sock")" = "660 facemorph" ] && ok "socket $run/facemorphd.sock 660 group facemorph" \
  || bad "socket: $(in_root stat -c '%a %G' "$run/facemorphd.sock" 2>&1)"
# A person of the facemorph group scans; someone outside it cannot reach the socket.
in_root useradd --create-home --groups facemorph fmtester
as_tester() { in_root setpriv --reuid=fmtester --regid=fmtester --init-groups env HOME=/home/fmtester facemorphctl "$@"; }
id_=$(as_tester add-user "Clean Root" --sex f --birth-year 1980 --height-m 1.65) && ok "add-user -> $id_" || bad "add-user"
if scan=$(as_tester scan "$id_" --wait --timeout 120 2>&1); then ok "scan: $(tr '\n' ' ' <<<"$scan" | cut -c1-160)"; else bad "scan: $scan"; fi
as_tester add-reference "$id_" weight 70.5 kg >/dev/null && ok "add-reference" || bad "add-reference"
hist=$(as_tester history "$id_" --csv 2>&1) && [ "$(wc -l <<<"$hist")" -ge 2 ] && ok "history: $(tail -n1 <<<"$hist" | cut -c1-160)" || bad "history: $hist"
in_root setpriv --reuid=nobody --regid=nogroup --clear-groups facemorphctl status >/dev/null 2>&1 && bad "nobody reached the daemon" \
  || ok "a user outside the facemorph group is kept out"
hwm_kib=$(sed -n 's/^VmHWM:\s*\([0-9]*\) kB/\1/p' "/proc/$pid/status")
max_mib=$(key MemoryMax | sed -n 's/^\([0-9]*\)M$/\1/p')
[ -n "$max_mib" ] && [ $(( hwm_kib * 3 )) -lt $(( max_mib * 1024 )) ] \
  && ok "facemorphd VmHWM after the scan: $(( hwm_kib / 1024 )) MiB (MemoryMax ${max_mib}M, more than three times that)" \
  || bad "VmHWM $hwm_kib KiB against MemoryMax $(key MemoryMax)"
pings=$(grep -c 'WATCHDOG=1' "$src/build/clean-root-notify.log" || true)
[ "$pings" -ge 1 ] && ok "WATCHDOG=1 pings: $pings (WatchdogSec $(key WatchdogSec))" || bad "no WATCHDOG=1"
[ "$(in_root stat -c '%a %U' "$state")" = "750 facemorph" ] && [ -f "$root$state/facemorph.db" ] \
  && [ "$(in_root stat -c '%a %U' "$state/facemorph.db")" = "600 facemorph" ] && ok "$state/facemorph.db 600 facemorph (UMask $umask_)" \
  || bad "state: $(ls -la "$root$state")"
kill -TERM "$pid"
if wait "$daemon"; then ok "SIGTERM: exit 0"; else bad "facemorphd exited with $?"; fi
grep -q 'STOPPING=1' "$src/build/clean-root-notify.log" && ok "STOPPING=1 received" || bad "no STOPPING=1"
[ ! -e "$root$run/facemorphd.sock" ] && ok "socket removed at exit" || bad "socket left behind"

echo "== 4b. socket activation as facemorphd.socket does it (systemd-socket-activate in the root)"
sock=$(sed -n 's/^ListenStream=//p' "$root/lib/systemd/system/facemorphd.socket")
in_root systemd-socket-activate -l "$sock" /bin/sh /tmp/fm-as-unit.sh 2> "$src/build/clean-root-activated.log" &
activated=$!
for _ in $(seq 50); do [ -S "$root$sock" ] && break; sleep 0.1; done
# SocketUser/SocketGroup/SocketMode of the socket unit (systemd applies them before listening).
in_root chown "$(sed -n 's/^SocketUser=//p' "$root/lib/systemd/system/facemorphd.socket"):$(sed -n 's/^SocketGroup=//p' "$root/lib/systemd/system/facemorphd.socket")" "$sock"
in_root chmod "$(sed -n 's/^SocketMode=//p' "$root/lib/systemd/system/facemorphd.socket")" "$sock"
# The client connects while no daemon runs; the connection starts it, and it answers from the
# database the first run left (the scan stored above).
hist2=$(as_tester history "$id_" --csv 2>&1) && [ "$hist2" = "$hist" ] && ok "history through the activated daemon = the first run's" \
  || bad "history after activation: $hist2"
grep -q 'listening on the socket passed by systemd' "$src/build/clean-root-activated.log" && ok "facemorphd took the passed socket (sd_listen_fds)" \
  || bad "activation: $(cat "$src/build/clean-root-activated.log")"
apid=$(root_pid "$activated")
[ -n "$apid" ] && kill -TERM "$apid"
if wait "$activated"; then ok "activated facemorphd: SIGTERM, exit 0"; else bad "activated facemorphd exited with $?"; fi
rm -f "$root$sock" "$root/tmp/fm-as-unit.sh"   # systemd removes its socket (RemoveOnStop=yes)
kill "$listener" 2>/dev/null || true; listener=; rm -f "$root/run/fm-notify.sock"

purge_with() {  # purge_with RUNNER: apt purge + autoremove through in_root or in_boot
  "$1" env DEBIAN_FRONTEND=noninteractive apt-get purge -y -q "${pkgs[@]}" > "$src/build/clean-root-purge.log" 2>&1 \
    && "$1" env DEBIAN_FRONTEND=noninteractive apt-get autoremove --purge -y -q >> "$src/build/clean-root-purge.log" 2>&1 \
    || { tail -20 "$src/build/clean-root-purge.log"; bad "apt purge"; }
}
if [ $booted = yes ]; then
  echo "== 5. booted: the units under systemd (PID 1 in systemd-nspawn), then apt purge there"
  if boot_root; then
    for u in facemorphd.socket facemorphd.service; do
      st=$(in_boot systemctl is-active "$u" || true)
      [ "$st" = active ] && ok "$u active at boot (enabled by the postinst)" || bad "$u: $st; $(in_boot journalctl -b -u "$u" --no-pager | tail -n5)"
    done
    mpid=$(in_boot systemctl show -p MainPID --value facemorphd.service)
    hpid=
    for p in $(pgrep -x facemorphd || true); do  # the one in the container's PID namespace
      [ "$(readlink "/proc/$p/ns/pid")" = "$(readlink "/proc/$leader/ns/pid")" ] && hpid=$p
    done
    if [ -n "$hpid" ]; then
      st=/proc/$hpid/status
      echo "   facemorphd (pid $mpid in the container): $(grep -E '^(Uid|NoNewPrivs|Seccomp|CapBnd|CapEff)' "$st" | tr -s '\t ' ' ' | tr '\n' ';')"
      [ "$(awk '/^Uid/ {print $2}' "$st")" = "$uid" ] && [ "$(awk '/^NoNewPrivs/ {print $2}' "$st")" = 1 ] \
        && [ "$(awk '/^Seccomp:/ {print $2}' "$st")" = 2 ] && [ "$(awk '/^CapBnd/ {print $2}' "$st")" = 0000000000000000 ] \
        && ok "the sandbox is on: uid facemorph, NoNewPrivs, seccomp filter, empty bounding set" || bad "sandbox: $(cat "$st")"
      # The host's network namespace (udevd's hot-plug messages reach libusb only there; no IP
      # socket can be made: RestrictAddressFamilies), its own mount namespace.
      [ "$(readlink "/proc/$hpid/ns/net")" = "$(readlink "/proc/$leader/ns/net")" ] && [ "$(readlink "/proc/$hpid/ns/mnt")" != "$(readlink "/proc/$leader/ns/mnt")" ] \
        && ok "the host's network namespace (udevd's messages), own mount namespace (ProtectSystem, PrivateTmp)" || bad "namespaces"
      ro=$(nsenter -t "$hpid" -m -- sh -c 'touch /usr/fm-probe 2>&1; touch /var/lib/facemorph/fm-probe 2>&1 && rm -f /var/lib/facemorph/fm-probe && echo state-writable' || true)
      grep -q 'Read-only file system' <<<"$ro" && grep -q state-writable <<<"$ro" && ok "in its mount namespace /usr is read-only, the state directory writable" || bad "ProtectSystem: $ro"
    else
      bad "no MainPID for facemorphd.service ($mpid)"
    fi
    bscore=$(in_boot systemd-analyze security --no-pager facemorphd.service 2>&1 | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\) .*/\1/p')
    ok "systemd-analyze security of the running unit: ${bscore:-?}"
    as_booted() { in_boot setpriv --reuid=fmtester --regid=fmtester --init-groups env HOME=/home/fmtester facemorphctl "$@"; }
    if scan=$(as_booted scan "$id_" --wait --timeout 120 2>&1); then ok "scan under the unit: $(tr '\n' ' ' <<<"$scan" | cut -c1-120)"; else bad "scan under the unit: $scan; $(in_boot journalctl -b -u facemorphd --no-pager | tail -n8)"; fi
    n=$(as_booted history "$id_" --csv 2>/dev/null | wc -l)
    [ "$n" -ge 3 ] && ok "history under the unit: $((n - 1)) scans (the chroot run's and this one)" || bad "history under the unit: $n lines"
    jr=$(in_boot journalctl -b -u facemorphd --no-pager -o cat | grep -c -E 'Operation not permitted|denied' || true)
    [ "$jr" = 0 ] && ok "the daemon's journal has no 'Operation not permitted' or 'denied'" || bad "journal: $(in_boot journalctl -b -u facemorphd --no-pager -o cat | grep -E 'Operation not permitted|denied')"
    in_boot journalctl -b -u facemorphd --no-pager -o cat > "$src/build/clean-root-journal.log" || true
    # Removal (not purge) stops the units and keeps the data and the configuration.
    in_boot env DEBIAN_FRONTEND=noninteractive apt-get remove -y -q facemorphd > "$src/build/clean-root-remove.log" 2>&1 || bad "apt remove"
    for u in facemorphd.socket facemorphd.service; do
      st=$(in_boot systemctl is-active "$u" || true)
      [ "$st" != active ] && ok "$u stopped by apt remove ($st)" || bad "$u still active after apt remove"
    done
    [ -f "$root$state/facemorph.db" ] && [ -f "$root$conf" ] && ok "apt remove keeps $state/facemorph.db and $conf" \
      || bad "apt remove lost the database or the configuration"
    purge_with in_boot
    [ ! -e "$root$state" ] && [ ! -e "$root/etc/facemorph" ] && ok "apt purge removed $state and /etc/facemorph" || bad "purge left $state or /etc/facemorph"
    poweroff_root
  else
    bad "the root booted before the install but not after it: $(tail -n5 "$src/build/clean-root-boot.log")"
    [ -z "$nspawn" ] || { kill "$nspawn" 2>/dev/null || true; wait "$nspawn" 2>/dev/null || true; nspawn=; }
    mountpoint -q "$root/proc" || mount_root
    purge_with in_root
  fi
else
  echo "== 5. apt purge (in the chroot)"
  purge_with in_root
fi
# The test's own leftovers go before the comparison: the recording and the tester; and when the
# purge ran in the booted root, the chroot phase's /run/facemorph on the root's disk (booted,
# systemd mounts a tmpfs over /run, and the postrm removed the directory in that one).
in_root userdel --remove fmtester 2>/dev/null || true
rm -rf "$root/srv/facemorph-test"
[ $booted = no ] || rm -rf "$root/run/facemorph"
snapshot > "$src/build/clean-root-after.txt"
# Not the packages': shadow's backups of the files useradd/userdel changed for the test's own
# tester account, and a load marker of systemd's tools (the root's /run is no tmpfs here).
left=$(LC_ALL=C comm -13 "$src/build/clean-root-before.txt" "$src/build/clean-root-after.txt" \
       | grep -Ev '^/etc/(subuid|subgid|passwd|group|shadow|gshadow)-$|^/run/systemd/systemd-units-load$' || true)
if [ -z "$left" ]; then ok "nothing left behind (every path after the purge was there before the install)"
else bad "left behind after the purge:"; sed 's/^/    /' <<<"$left"; fi
gone=$(LC_ALL=C comm -23 "$src/build/clean-root-before.txt" "$src/build/clean-root-after.txt" || true)
[ -z "$gone" ] || { echo "note: paths of the clean root gone after the purge:"; sed 's/^/    /' <<<"$gone"; }
in_root getent passwd facemorph >/dev/null && ok "user facemorph kept after purge (Debian's convention: system users are not removed)"
echo "clean-root-test: $([ $fail = 0 ] && echo passed || echo FAILED) in $(( $(date +%s) - t0 )) s"
exit $fail
