#!/usr/bin/env bash
# facemorphctl end to end against a real facemorphd: human output, --json, exit codes
# (0 ok, 2 bad input or refused, 3 scan failed, 4 unreachable), USER as id or name.
# Usage: cli_facemorphctl_test.sh FACEMORPH FACEMORPHD FACEMORPHCTL
facemorph=$1 daemon=$2 ctl=$3
source "$(dirname "$0")/cli_lib.sh" "$ctl"
"$facemorph" simulate --out "$work/rec/1-person" --subject-seed 2 --sex m --fat 0.3 --frames 50 --seed 9 >/dev/null || { echo "simulate failed"; exit 1; }
: > "$work/empty.conf"
export FACEMORPH_SOCKET=$work/sock
"$daemon" --config "$work/empty.conf" --sensor "replay:$work/rec" --state-dir "$work/state" --socket "$FACEMORPH_SOCKET" \
  -o replay_rate_hz=0 -o socket_group= -o head_wait_s=5 -o worker_nice=0 2>"$work/daemon.log" &
pid=$!
trap 'kill -KILL $pid 2>/dev/null; rm -rf "$work"' EXIT
for _ in $(seq 300); do "$ctl" status >/dev/null 2>&1 && break; sleep 0.1; done

check "status" 0 status
expect "status shows the state" "^state *idle"
check "add-user prints the id" 0 add-user "Eve Example" --sex f --birth-year 1985
expect "the first id" "^1$"
check "add-user --json" 0 --json add-user Frank
has_keys "$work/out" id
check "a taken name is refused" 2 add-user Frank
check "users" 0 users
expect "users lists Eve" "Eve Example"
check "scan by name, waiting" 0 scan "Eve Example" --wait --json
has_keys "$work/out" id user_id outcome d_eye_mm morpho_e_mm morpho_g_mm annuli_mm2 ab_mm morpho_e morpho_g annuli ab landmarks_fitted quality mesh_sha256
cp "$work/out" "$work/scan.json"
check "history --json" 0 history 1 --json
has_keys "$work/out" morpho_e outcome
check "history table" 0 history "Eve Example"
expect "the table has the first scan" "(first)"
# An AB the scan does not trust (its path above the chin, issue 14) is marked, not shown like the rest.
if grep -q '"ab_trusted": *false' "$work/scan.json"; then ab_flag=0; expect "an untrusted AB is marked" "AB not trusted on 1 scan"
else ab_flag=1; grep -q "AB not trusted" "$work/out" && bad "a trusted AB marked untrusted" || ok "a trusted AB is not marked"; fi
check "history --csv" 0 history 1 --csv
expect "csv header" "^scan_id,time,outcome,d_eye_mm.*,ab_trusted$"
tail -n 1 "$work/out" | grep -q ",$ab_flag\$" && ok "csv: ab_trusted $ab_flag as stored" || bad "csv ab_trusted: $(tail -n 1 "$work/out")"
[ "$(wc -l < "$work/out")" -eq 2 ] && ok "csv: one row per stored scan" || bad "csv rows: $(cat "$work/out")"
check "add-reference" 0 add-reference 1 weight 71.5 kg
check "a reference in the wrong unit" 2 add-reference 1 weight 71.5 cm
check "get-scan" 0 get-scan 1 --json
check "an unknown user" 2 scan "Nobody Here" --wait
check "an unknown scan" 2 get-scan 99
check "bad arguments" 2 scan
check "cancel with nothing running" 0 cancel
check "backup" 0 backup
expect "backup path" "backups/facemorph-"
check "delete-user" 0 delete-user Frank
check "users after delete" 0 --json users
if grep -q Frank "$work/out"; then bad "Frank is still listed"; else ok "Frank is gone"; fi
kill -TERM $pid; wait $pid; st=$?
[ "$st" -eq 0 ] && ok "facemorphd stopped with status 0" || bad "facemorphd exit status $st: $(tail -3 "$work/daemon.log")"
check "the daemon is unreachable" 4 status
check "a socket path that is not there" 4 --socket "$work/nope.sock" users
finish
