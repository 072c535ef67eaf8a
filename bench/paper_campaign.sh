#!/usr/bin/env bash
# Issue 18 items 5-8: the paper-2mm campaign, run as a user of the service would run it: one demd
# server on a data directory that outlives the session, the jobs queued as labelled sweeps in the
# order they matter, each job checkpointed (a stopped server resumes them when it starts again).
#
#   bench/paper_campaign.sh start  [DIR]   start demd on DIR (pinned copy of the binary), queue
#                                          every sweep whose label has no job on it yet (a
#                                          resubmitted spec would queue a second run)
#   bench/paper_campaign.sh status [DIR]   the jobs, their state and progress
#   bench/paper_campaign.sh fetch  [DIR]   fetch every SUCCEEDED result to DIR/results/<sweep>/
#   bench/paper_campaign.sh record [DIR]   fetch, then save each result's row of observables to
#                                          bench/paper/rows/ (committed) and print the report of
#                                          every saved row to DIR/report.md; a sweep whose jobs
#                                          all succeeded goes into bench/paper/recorded, which
#                                          start skips
#   bench/paper_campaign.sh stop   [DIR]   SIGTERM: running jobs checkpoint, demd exits
#
# DIR defaults to /work/campaign, outside the clone. On a server that keeps its disk, a job longer
# than a session resumes from DIR's checkpoints. Where only the repository survives a session (our
# workplace: 2026-12-24's session found /work/campaign gone), a job must finish inside the session
# that runs it, and `record` is what keeps its numbers: commit bench/paper/rows/. Env:
# DEMD, DEMCTL (default build/), WORKERS (2), THREADS (threads per job, 1), PORT (50561).
# Threads per job are fixed so that a resumed job gives the same arrays as an unbroken one.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cmd=${1:-status}
dir=${2:-/work/campaign}
port=${PORT:-50561}
workers=${WORKERS:-2}
threads=${THREADS:-1}
demctl=${DEMCTL:-$root/build/client/demctl}
server=127.0.0.1:$port
recorded=$root/bench/paper/recorded  # sweeps whose every job's row is in bench/paper/rows
ctl() { "$demctl" --server "$server" "$@"; }
# Every job of the server as "ID SWEEP STATE" lines (SWEEP "none" when it has no label).
jobs() {
  ctl list --limit 0 --json | /usr/bin/python3 -c '
import json, sys
for j in json.load(sys.stdin).get("jobs", []):
    print(j["id"], j.get("sweep") or "none", j.get("state"))
'
}

# The campaign, in priority order (the queue is first in, first out). Each line: LABEL then demctl
# sweep flags; one scene pair or one scene per label, so that a session that finishes only part of
# the list records whole labels. Cheap before dear (the jobs' `estimated_particle_steps`, against a
# 30% job): a 20% bed 0.6, a 50% one 2, the 0.5 mm wall (257,795 spheres) 1.1-3 in wall time
# (RESULTS "The rough wall holds"), the balanced control 5, the reference control 25, a paper-1mm
# job 12. p2-grid2-s1 (1 each) repeats the seed-1 pair on a 2 mm mean-field grid, the check of
# docs/paper.md statement 15 (the layer's thickness at the wall). The reference control goes
# before paper-1mm although it is dearer: the preset's justification (issue 18 item 8) rests on
# it, and paper-1mm may end as a measured cost and a plan (item 9). p2-control-balanced-rough (5,
# about 3 h of one core) repeats the balanced control on the 2 mm rough wall: whether the preset's
# shift of the angle of repose depends on the wall decides docs/paper.md statement 17; it goes
# before paper-1mm's rough job, which the session of 2026-12-25 cancelled while queued and
# queued again behind it. The preset is fast
# (docs/paper.md justifies it with the control sweeps); 15 rpm and the defaults of the protocol
# otherwise (docs/protocol.md). p2-*: paper-2mm; p1-*: paper-1mm (issue 18 item 9).
sweeps() {
  local common="--d 2mm --rpm 15 --fidelity fast --threads $threads"
  cat <<EOF
p2-main-s2 $common --fill 0.3 --roughness 0,2mm --seed 2
p2-main-s3 $common --fill 0.3 --roughness 0,2mm --seed 3
p2-main-s1 $common --fill 0.3 --roughness 0,2mm --seed 1
p2-fill20-s1 $common --fill 0.2 --roughness 0,2mm --seed 1
p2-r1-s1 $common --fill 0.3 --roughness 1mm --seed 1
p2-r4-s1 $common --fill 0.3 --roughness 4mm --seed 1
p2-r3-s1 $common --fill 0.3 --roughness 3mm --seed 1
p2-r6-s1 $common --fill 0.3 --roughness 6mm --seed 1
p2-fill50-s1 $common --fill 0.5 --roughness 0,2mm --seed 1
p2-r05-s1 $common --fill 0.3 --roughness 0.5mm --seed 1
p2-control-balanced --d 2mm --rpm 15 --fidelity balanced --threads $threads --fill 0.3 --roughness 0 --seed 1
p2-grid2-s1 $common --fill 0.3 --roughness 0,2mm --seed 1 --grid-cell 2mm
p2-control-reference --d 2mm --rpm 15 --fidelity reference --threads $threads --fill 0.3 --roughness 0 --seed 1
p2-control-balanced-rough --d 2mm --rpm 15 --fidelity balanced --threads $threads --fill 0.3 --roughness 2mm --seed 1
p1-main-s1 --d 1mm --rpm 15 --fidelity fast --threads $threads --fill 0.3 --roughness 0,1mm --seed 1
EOF
}

case $cmd in
start)
  mkdir -p "$dir/bin" "$dir/results"
  if ! ctl list --limit 1 > /dev/null 2>&1; then
    # Pin the binary: a rebuild of the clone must not change the engine under a running campaign.
    [ -x "$dir/bin/demd" ] || cp "${DEMD:-$root/build/server/demd}" "$dir/bin/demd"
    nohup "$dir/bin/demd" serve --listen "$server" --data-dir "$dir/data" --workers "$workers" \
      --checkpoint-interval 5min --max-crashes 10 >> "$dir/demd.log" 2>&1 &
    echo $! > "$dir/demd.pid"
    for _ in $(seq 50); do ctl list --limit 1 > /dev/null 2>&1 && break; sleep 0.2; done
  fi
  sweeps | while read -r label flags; do
    if grep -qx "$label" "$recorded" 2> /dev/null; then
      echo "recorded in an earlier session: $label"
      continue
    fi
    # A label counts as queued while one of its jobs is queued, running or done; cancelled and
    # failed jobs do not hold it.
    if ctl list --limit 0 --sweep "$label" --json |
      grep -q '"JOB_STATE_\(QUEUED\|RUNNING\|SUCCEEDED\)"'; then
      echo "already queued: $label"
      continue
    fi
    # --requeue: a label whose jobs were cancelled (by `stop` on an older demd, or by hand) is
    # queued again; without it demd returns the cancelled jobs (their request ids) and runs none.
    # shellcheck disable=SC2086  # flags are words
    ctl sweep --label "$label" --requeue $flags > /dev/null
  done
  ;;
status)
  ctl list --limit 0
  ;;
fetch)
  jobs | while read -r id label state; do
    [ "$state" = JOB_STATE_SUCCEEDED ] || continue
    out="$dir/results/$label/$id.h5"
    [ -f "$out" ] && continue
    mkdir -p "$dir/results/$label"
    ctl fetch "$id" -o "$out" && echo "fetched $label/$id"
  done
  ;;
record)
  "$0" fetch "$dir"
  shopt -s nullglob
  files=("$dir"/results/*/*.h5)
  /usr/bin/python3 "$root/bench/paper_report.py" --tool "$root/build/bench/dem_fields_observables" \
    --save-rows "$root/bench/paper/rows" --rows "$root/bench/paper/rows" "${files[@]}" > "$dir/report.md"
  # A sweep is recorded once all of its jobs have succeeded (and so have rows): the next session's
  # start skips it.
  {
    jobs | awk '$2 != "none" { all[$2] = 1; if ($3 != "JOB_STATE_SUCCEEDED") bad[$2] = 1 }
                END { for (s in all) if (!(s in bad)) print s }'
    cat "$recorded" 2> /dev/null || true
  } | sort -u > "$recorded.new"
  mv "$recorded.new" "$recorded"
  echo "rows in bench/paper/rows ($(ls "$root/bench/paper/rows" | wc -l)); report in $dir/report.md"
  ;;
stop)
  [ -f "$dir/demd.pid" ] && kill -TERM "$(cat "$dir/demd.pid")" && echo "demd told to checkpoint and stop"
  ;;
*)
  echo "usage: $0 start|status|fetch|record|stop [DIR]" >&2
  exit 2
  ;;
esac
