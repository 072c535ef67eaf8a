#!/usr/bin/env bash
# Checkpoint size and write time at two sizes, the cost at the default interval, and the drain time
# of `demd serve` with a large job running (issue: nothing is lost). Usage:
#   bench/checkpoint_cost.sh OUTDIR        (DS="0.004 0.001" by default; RUN_S seconds per size)
# For each d: `demd serve` with --checkpoint-interval 5s runs a bench-4mm-like job (fill 0.3,
# smooth, 15 rpm, 2 threads) for RUN_S seconds, then gets SIGTERM; the log gives every checkpoint's
# step and write time, and the time from the signal to the exit. The server is then started again
# and must report the job resumed from the drained step.
set -euo pipefail
out=${1:?usage: bench/checkpoint_cost.sh OUTDIR}
root=$(cd "$(dirname "$0")/.." && pwd)
demd=$root/build/server/demd
demctl=$root/build/client/demctl
DS=${DS:-"0.004 0.001"}
RUN_S=${RUN_S:-40}
mkdir -p "$out"
echo "d_m particles checkpoints mean_write_s max_write_s size_bytes drain_s resumed_step"
for d in $DS; do
  dir=$out/d$d
  rm -rf "$dir"; mkdir -p "$dir"
  printf '{"fill": 0.3, "roughness": 0, "rpm": 15, "d": %s, "warmup_revolutions": 1, "sample_revolutions": 1, "threads": 2, "name": "ckpt-%s"}' "$d" "$d" > "$dir/spec.json"
  "$demd" serve --listen 127.0.0.1:0 --data-dir "$dir/data" --port-file "$dir/port" \
    --checkpoint-interval 5s > "$dir/demd.log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do [ -s "$dir/port" ] && break; sleep 0.1; done
  server=127.0.0.1:$(cat "$dir/port")
  id=$("$demctl" --server "$server" submit --spec "$dir/spec.json")
  sleep "$RUN_S"
  t0=$(date +%s.%N)
  kill -TERM $pid
  wait $pid || true
  t1=$(date +%s.%N)
  size=$(stat -c %s "$dir/data/checkpoints/$id.h5")
  n=$(grep -o "$id queued: .* \([0-9]*\) particles" "$dir/demd.log" | grep -o '[0-9]* particles' | cut -d' ' -f1)
  writes=$(grep -o "checkpoint of job $id: step [0-9]* (t = [^)]*) in [0-9.]* s" "$dir/demd.log" | awk '{print $NF=="s"?$(NF-1):$NF}')
  count=$(echo "$writes" | grep -c . || true)
  mean=$(echo "$writes" | awk '{s+=$1} END {if (NR) printf "%.4f", s/NR; else print "nan"}')
  max=$(echo "$writes" | awk 'BEGIN{m=0} {if ($1>m) m=$1} END {printf "%.4f", m}')
  drained=$(grep -o "step [0-9]* (t = [^)]*) in [0-9.]* s" "$dir/demd.log" | tail -1 | awk '{print $2}')
  # The next server resumes it; stop it again once it says so.
  "$demd" serve --listen 127.0.0.1:0 --data-dir "$dir/data" --port-file "$dir/port2" \
    > "$dir/demd2.log" 2>&1 &
  pid=$!
  for _ in $(seq 600); do grep -q "resumed from checkpoint" "$dir/demd2.log" && break; sleep 0.1; done
  kill -TERM $pid; wait $pid || true
  resumed=$(grep -o "resumed from checkpoint at step [0-9]*" "$dir/demd2.log" | awk '{print $NF}')
  printf '%s %s %s %s %s %s %.2f %s (drained at %s)\n' "$d" "$n" "$count" "$mean" "$max" "$size" \
    "$(echo "$t1 - $t0" | bc)" "${resumed:-none}" "$drained"
done
