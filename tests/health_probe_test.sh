#!/usr/bin/env bash
# deploy/health/demd-health against a real demd on loopback: SERVING (exit 0) while it serves,
# unreachable (exit 3) once it has stopped.
set -euo pipefail
demd=$1 probe=$2
tmp=$(mktemp -d)
trap 'kill "$pid" 2>/dev/null || true; rm -rf "$tmp"' EXIT
"$demd" serve --listen 127.0.0.1:0 --port-file "$tmp/port" --data-dir "$tmp/data" >"$tmp/log" 2>&1 &
pid=$!
for _ in $(seq 100); do [[ -s $tmp/port ]] && break; sleep 0.1; done
addr=127.0.0.1:$(cat "$tmp/port")
out=$("$probe" --addr "$addr")
[[ $out == SERVING ]] || { echo "FAIL: probe printed '$out'"; exit 1; }
kill -TERM "$pid"
wait "$pid"
rc=0
"$probe" --addr "$addr" --timeout 1 >/dev/null 2>&1 || rc=$?
[[ $rc == 3 ]] || { echo "FAIL: probe of a stopped demd exited $rc, not 3"; exit 1; }
echo "PASS: SERVING while up, exit 3 once stopped"
