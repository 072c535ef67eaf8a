#!/usr/bin/env bash
# What the Slurm backend costs against the local one, on this machine: a one-node Slurm
# (tests/slurm/slurm_cluster.sh) and demd serve with each backend in turn, the same jobs.
#   1. one job alone: from its creation to the moment demd recorded its end (latency);
#   2. N jobs submitted at once (one thread each; local: --workers = CPUs): makespan, jobs/min.
# Per-job overhead = the difference of the latencies. Root only (it starts the daemons).
# Usage: bench/slurm_overhead.sh BUILD_DIR [N=8] [REVOLUTIONS=0.5]
set -euo pipefail
build=$(realpath "$1")
n=${2:-8}
revs=${3:-0.5}
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=tests/slurm/slurm_cluster.sh
source "$here/../tests/slurm/slurm_cluster.sh"
slurm_can_run || exit 77
demd=$build/server/demd
demctl=$build/client/demctl
tmp=$(mktemp -d)
pid=""
trap '[[ -n $pid ]] && kill "$pid" 2>/dev/null; slurm_down "$tmp/cluster"; rm -rf "$tmp"' EXIT
mkdir "$tmp/cluster"
slurm_up "$tmp/cluster" >/dev/null
cpus=$(nproc)
spec=(--fill 0.05 --d 8mm --rpm 60 --settle-time 50ms --warmup-revolutions 0 --threads 1
  --sample-revolutions "$revs")

# Times from the server's own records (created, finished: when demd saw the job end), not from
# demctl wait, which polls with a growing pause.
times() {  # ids... -> "first_created last_finished"
  local id
  for id in "$@"; do "$demctl" status --json "$id"; done | /usr/bin/python3 -c '
import json, sys
dec, text, jobs = json.JSONDecoder(), sys.stdin.read(), []
while text.strip():
    job, end = dec.raw_decode(text.strip())
    jobs.append(job)
    text = text.strip()[end:]
print(min(j["created_unix_s"] for j in jobs), max(j["finished_unix_s"] for j in jobs))'
}

run_backend() {  # backend -> prints "latency makespan"
  local backend=$1 dir=$tmp/$1 one ids=() i a b c d
  rm -f "$tmp/port"
  local extra=(--workers "$cpus")
  [[ $backend == slurm ]] && extra=(--backend slurm --slurm-poll-interval 1s)
  "$demd" serve --listen 127.0.0.1:0 --port-file "$tmp/port" --data-dir "$dir" \
    --no-bed-sharing "${extra[@]}" >"$tmp/$backend.log" 2>&1 &
  pid=$!
  for _ in $(seq 100); do [[ -s $tmp/port ]] && break; sleep 0.1; done
  export DEMCTL_SERVER=127.0.0.1:$(cat "$tmp/port")
  one=$("$demctl" submit "${spec[@]}" --seed 100)
  "$demctl" wait "$one" >/dev/null
  for i in $(seq "$n"); do ids+=("$("$demctl" submit "${spec[@]}" --seed "$i")"); done
  for i in "${ids[@]}"; do "$demctl" wait "$i" >/dev/null; done
  read -r a b < <(times "$one")
  read -r c d < <(times "${ids[@]}")
  kill -TERM "$pid"
  wait "$pid" || true
  pid=""
  echo "$a $b $c $d" | awk '{printf "%.2f %.2f\n", $2 - $1, $4 - $3}'
}

read -r local_lat local_span < <(run_backend local)
read -r slurm_lat slurm_span < <(run_backend slurm)
echo "| backend | one job: submit to end (s) | $n jobs at once: makespan (s) | jobs/min |"
echo "| --- | --- | --- | --- |"
awk -v l="$local_lat" -v s="$local_span" -v n="$n" 'BEGIN {printf "| local (--workers '"$cpus"') | %.2f | %.2f | %.1f |\n", l, s, 60 * n / s}'
awk -v l="$slurm_lat" -v s="$slurm_span" -v n="$n" 'BEGIN {printf "| slurm (one node, '"$cpus"' CPUs) | %.2f | %.2f | %.1f |\n", l, s, 60 * n / s}'
awk -v a="$local_lat" -v b="$slurm_lat" -v c="$local_span" -v d="$slurm_span" -v n="$n" \
  'BEGIN {printf "overhead per job: %.2f s alone, %.2f s per job in the batch of %d\n", b - a, (d - c) / n * '"$cpus"', n}'
