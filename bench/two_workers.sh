#!/usr/bin/env bash
# Cores shared between jobs (issue 4): the same short bench-4mm job run (a) alone on a one-worker
# demd, which gives it both cores, and (b) twice at once on a two-worker demd, which gives each job
# half of them. Prints each job's threads (from its /summary) and sampling throughput, and the
# combined throughput of (b) against (a): near 1 means the cores were shared without loss, far
# below 1 that the jobs oversubscribed them.
#
# Usage: bench/two_workers.sh [WORK_DIR]     (about 3 minutes on 2 cores)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/two_workers}
mkdir -p "$work"
demd=$root/build/server/demd
demctl=$root/build/client/demctl
[ -x "$demd" ] && [ -x "$demctl" ] || "$root/scripts/build" demd demctl

serve() {  # workers data_dir -> prints the server address; the daemon's pid in $work/pid
  rm -rf "$2"
  "$demd" serve --listen 127.0.0.1:0 --data-dir "$2" --workers "$1" --port-file "$2.port" \
    >"$2.log" 2>&1 &
  echo $! >"$work/pid"
  for _ in $(seq 100); do [ -s "$2.port" ] && break; sleep 0.1; done
  echo "127.0.0.1:$(cat "$2.port")"
}
job() {  # server -> job id
  "$demctl" --server "$1" submit --fill 0.3 --roughness 0 --rpm 15 --d 4mm --settle-time 0.5s \
    --warmup-revolutions 0.02 --sample-revolutions 0.02 --no-mean-fields --no-final-particles
}
report() {  # server id label -> "threads rate"
  "$demctl" --server "$1" watch "$2" >/dev/null
  "$demctl" --server "$1" fetch "$2" -o "$work/$3.h5" >/dev/null
  local t r
  t=$(h5dump -a /summary/threads "$work/$3.h5" | awk '/\(0\):/ {print $2}')
  r=$(h5dump -a /summary/particle_steps_per_second "$work/$3.h5" | awk '/\(0\):/ {print $2}')
  echo "$t $r"
}

echo "CPU: $(lscpu | sed -n 's/^Model name: *//p' | head -1); $(nproc) cores; $(date -u +%F); commit $(git -C "$root" rev-parse --short HEAD)"
s=$(serve 1 "$work/one")
id=$(job "$s")
read -r t1 r1 < <(report "$s" "$id" alone)
kill "$(cat "$work/pid")"; wait "$(cat "$work/pid")" 2>/dev/null || true
echo "one worker, one job: threads $t1, $r1 particle-steps/s"

s=$(serve 2 "$work/two")
a=$(job "$s"); b=$(job "$s")
read -r ta ra < <(report "$s" "$a" first)
read -r tb rb < <(report "$s" "$b" second)
kill "$(cat "$work/pid")"; wait "$(cat "$work/pid")" 2>/dev/null || true
echo "two workers, two jobs at once: threads $ta and $tb, $ra and $rb particle-steps/s"
/usr/bin/python3 -c "print(f'combined / alone = {($ra + $rb) / $r1:.2f}')"
