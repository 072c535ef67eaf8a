#!/usr/bin/env bash
# The settle time saved by sharing settled beds on a sweep (issue: reuse of work). Usage:
#   bench/bed_reuse.sh OUTDIR
# Six jobs of bench-4mm (fill 0.3, d 4 mm, balanced preset, 2 threads): rpm 5, 15, 30 on a smooth
# wall and on a rough wall of d_w = 2 mm, a short window each (0.05 revolution of warm-up, 0.1 of
# sampling), submitted at once to one `demd serve` (1 worker), once with bed sharing (the
# default) and once with --no-bed-sharing. Prints the wall time of each sweep and of each job.
set -euo pipefail
out=${1:?usage: bench/bed_reuse.sh OUTDIR}
root=$(cd "$(dirname "$0")/.." && pwd)
demd=$root/build/server/demd
demctl=$root/build/client/demctl
mkdir -p "$out"
for mode in shared unshared; do
  dir=$out/$mode
  rm -rf "$dir"; mkdir -p "$dir"
  flags=(); [ "$mode" = unshared ] && flags=(--no-bed-sharing)
  "$demd" serve --listen 127.0.0.1:0 --data-dir "$dir/data" --port-file "$dir/port" \
    "${flags[@]}" > "$dir/demd.log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do [ -s "$dir/port" ] && break; sleep 0.1; done
  server=127.0.0.1:$(cat "$dir/port")
  t0=$(date +%s.%N)
  ids=()
  for rough in 0 0.002; do for rpm in 5 15 30; do
    printf '{"fill": 0.3, "roughness": %s, "rpm": %s, "d": 0.004, "fidelity": "FIDELITY_BALANCED", "warmup_revolutions": 0.05, "sample_revolutions": 0.1, "threads": 2}' "$rough" "$rpm" > "$dir/spec-$rough-$rpm.json"
    ids+=("$("$demctl" --server "$server" submit --spec "$dir/spec-$rough-$rpm.json")")
  done; done
  for id in "${ids[@]}"; do "$demctl" --server "$server" watch "$id" > /dev/null; done
  t1=$(date +%s.%N)
  kill -TERM $pid; wait $pid || true
  echo "$mode: sweep of ${#ids[@]} jobs in $(echo "$t1 - $t0" | bc) s; settled beds reused: $(grep -c 'settling skipped' "$dir/demd.log" || true)"
  for id in "${ids[@]}"; do
    "$demctl" --server "$server" status "$id" > /dev/null 2>&1 || true
    h5dump -A -a /summary/wall_time_s "$dir/data/results/$id.h5" 2>/dev/null | grep -o '(0): [0-9.e+-]*' | sed "s/^/  $id wall_time_s /"
  done
done
