#!/usr/bin/env bash
# demd --backend slurm against a real one-node Slurm started here (slurm_cluster.sh): a sweep of
# two jobs becomes one job array, a third job is cancelled while it runs, demd restarts, a job is
# scancelled behind demd's back, the node goes down under another, and a fourth runs past its
# one-minute time limit, checkpoints on Slurm's signal and is resubmitted until it ends with a
# result bit-identical to an uninterrupted `demd run` of the same spec. Watch and fetch go through
# demctl as on the local backend.
# Usage: slurm_backend_test.sh DEMD DEMCTL   (exit 77 = skipped: not root or no Slurm here)
set -euo pipefail
demd=$(realpath "$1")
demctl=$(realpath "$2")
here=$(dirname "$(realpath "$0")")
# shellcheck source=tests/slurm/slurm_cluster.sh
source "$here/slurm_cluster.sh"
slurm_can_run || exit 77
py=/usr/bin/python3

tmp=$(mktemp -d)
demd_pid=""
cleanup() {
  [[ -n $demd_pid ]] && kill -TERM "$demd_pid" 2>/dev/null && wait "$demd_pid" 2>/dev/null
  slurm_down "$tmp/cluster"
  if [[ ${KEEP_TMP:-0} == 1 ]]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  [[ -s $tmp/watch.txt ]] && { echo "---- watch output"; tail -n 20 "$tmp/watch.txt"; } >&2
  echo "---- demd log" >&2
  tail -n 40 "$tmp/demd.log" >&2 || true
  exit 1
}
pass() { echo "PASS: $*"; }

mkdir "$tmp/cluster"
slurm_up "$tmp/cluster" || exit 1

# One-minute time limits with the checkpoint signal 30 s before: the long job must resubmit.
start_demd() {
  rm -f "$tmp/port"
  "$demd" serve --backend slurm --listen 127.0.0.1:0 --port-file "$tmp/port" --data-dir "$tmp/data" \
    --slurm-max-time 1min --slurm-signal-margin 30s --slurm-poll-interval 1s >>"$tmp/demd.log" 2>&1 &
  demd_pid=$!
  for _ in $(seq 100); do [[ -s $tmp/port ]] && break; sleep 0.1; done
  [[ -s $tmp/port ]] || fail "demd did not start"
  export DEMCTL_SERVER="127.0.0.1:$(cat "$tmp/port")"
}
start_demd
field() { "$demctl" status --json "$1" | $py -c "import json,sys; print(json.load(sys.stdin).get('$2', ''))"; }
wait_state() {  # id state seconds
  for _ in $(seq "$(($3 * 2))"); do
    [[ $(field "$1" state) == "$2" ]] && return 0
    sleep 0.5
  done
  return 1
}

small=(--fill 0.05 --d 8mm --rpm 60 --settle-time 50ms --warmup-revolutions 0 --threads 1)
# The long job must still run when the checkpoint signal comes, 30 s after it starts, on a machine of
# any speed (a fixed 20 revolutions ended in 23 s on an AVX-512 host): time 2 revolutions of the
# same scene here and size it for about 75 s of compute. A busy host during this timing shortens the
# job by the same factor: it still runs past the signal unless this timing ran 2.5x slow.
echo '{"fill":0.05,"rpm":60,"d":0.008,"warmupRevolutions":0,"sampleRevolutions":2,"seed":"3","settleTime":0.05,"threads":1}' \
  >"$tmp/calibrate.json"
t0=$(date +%s.%N)
"$demd" run --spec "$tmp/calibrate.json" --out "$tmp/calibrate.h5" >"$tmp/calibrate.log" 2>&1 ||
  fail "calibration run: $(tail -3 "$tmp/calibrate.log")"
took=$($py -c "print(round($(date +%s.%N) - $t0, 2))")
long_revs=$($py -c "import math; print(min(400, max(20, math.ceil(75 / ($took / 2)))))")
echo "long job: $long_revs revolutions (2 took $took s here)"
mapfile -t sweep < <("$demctl" sweep "${small[@]}" --sample-revolutions 0.02 --seed 1,2 | cut -d' ' -f1)
long=$("$demctl" submit "${small[@]}" --sample-revolutions "$long_revs" --seed 3)
# The doomed job must still run when the test cancels it, after the sweep's watch: a fixed 30
# revolutions ended in 24 s on an AVX-512 host, before the watch did. Sized like the long job.
doomed=$("$demctl" submit "${small[@]}" --sample-revolutions "$long_revs" --seed 4)
[[ ${#sweep[@]} == 2 ]] || fail "sweep queued ${#sweep[@]} jobs, not 2"

# The sweep is one array: batch ids 123_0 and 123_1.
for _ in $(seq 40); do [[ -n $(field "${sweep[1]}" batch_job_id) ]] && break; sleep 0.5; done
a=$(field "${sweep[0]}" batch_job_id)
b=$(field "${sweep[1]}" batch_job_id)
[[ $a == *_0 && $b == *_1 && ${a%_0} == "${b%_1}" ]] || fail "sweep not one array: '$a' '$b'"
pass "the sweep became Slurm job array ${a%_0} ($a, $b)"
[[ $(field "$long" batch_job_id) =~ ^[0-9]+$ ]] || fail "job $long has no plain Slurm id"

"$demctl" watch "${sweep[0]}" >"$tmp/watch.txt" 2>&1 || fail "watch ${sweep[0]}: $(tail -3 "$tmp/watch.txt")"
grep -q "succeeded" "$tmp/watch.txt" || fail "watch did not end with SUCCEEDED"
grep -Eqi "step|sampling" "$tmp/watch.txt" || fail "watch showed no progress from the batch job"
pass "watch ${sweep[0]} streamed the batch job's progress to SUCCEEDED"

wait_state "$doomed" JOB_STATE_RUNNING 120 || fail "job $doomed never ran"
batch=$(field "$doomed" batch_job_id)
"$demctl" cancel "$doomed" >/dev/null
rc=0
"$demctl" wait --timeout 120 "$doomed" >/dev/null 2>&1 || rc=$?
[[ $rc == 1 && $(field "$doomed" state) == JOB_STATE_CANCELLED ]] || fail "cancel: exit $rc, $(field "$doomed" state)"
squeue -h -t all -j "$batch" -o %T | grep -q CANCELLED || fail "Slurm job $batch not CANCELLED"
pass "cancel of $doomed ran scancel: Slurm job $batch CANCELLED, demd job CANCELLED"

"$demctl" wait --timeout 180 "${sweep[1]}" >/dev/null || fail "${sweep[1]} did not succeed"

# demd stops while the long job runs in Slurm: the job goes on, and the next demd follows it.
wait_state "$long" JOB_STATE_RUNNING 120 || fail "job $long never ran"
kill -TERM "$demd_pid"
wait "$demd_pid" || fail "demd did not stop cleanly"
start_demd
[[ $(field "$long" state) =~ JOB_STATE_(RUNNING|QUEUED|SUCCEEDED) ]] || fail "after a demd restart: $(field "$long" state)"
pass "demd restarted while job $long ran in Slurm; it follows the job again"

# A Slurm job cancelled behind demd's back is CANCELLED with that reason.
outside=$("$demctl" submit "${small[@]}" --sample-revolutions 30 --seed 5)
wait_state "$outside" JOB_STATE_RUNNING 120 || fail "job $outside never ran"
scancel "$(field "$outside" batch_job_id)"
wait_state "$outside" JOB_STATE_CANCELLED 60 || fail "outside scancel: $(field "$outside" state)"
[[ $(field "$outside" message) == *"outside demd"* ]] || fail "message: $(field "$outside" message)"
pass "scancel outside demd: job $outside CANCELLED ($(field "$outside" message))"

# The node goes down under a running job: Slurm says NODE_FAIL, demd counts a crash and submits the
# job again (the long job, if still running, goes through the same and must still end identical).
victim=$("$demctl" submit "${small[@]}" --sample-revolutions 30 --seed 6)
wait_state "$victim" JOB_STATE_RUNNING 120 || fail "job $victim never ran"
node=$(sinfo -h -o %N | head -1)
scontrol update NodeName="$node" State=DOWN Reason=demd-test
for _ in $(seq 60); do [[ $(field "$victim" crashes) -ge 1 ]] && break; sleep 0.5; done
scontrol update NodeName="$node" State=RESUME 2>/dev/null || true
[[ $(field "$victim" crashes) == 1 ]] || fail "node down: crashes $(field "$victim" crashes)"
grep -q "job $victim: Slurm job [0-9]* NODE_FAIL" "$tmp/demd.log" || fail "no NODE_FAIL for $victim"
wait_state "$victim" JOB_STATE_RUNNING 120 || fail "job $victim not run again after the node came back"
[[ $(field "$victim" attempts) -ge 2 ]] || fail "attempts $(field "$victim" attempts)"
"$demctl" cancel "$victim" >/dev/null
pass "node down: job $victim NODE_FAIL, counted as a crash, resubmitted and running again"
rc=0
"$demctl" wait --timeout 600 "$long" >/dev/null 2>&1 || rc=$?
[[ $rc == 0 ]] || fail "long job $long: exit $rc, $(field "$long" state): $(field "$long" message)"
resumes=$(field "$long" resumes)
[[ ${resumes:-0} -ge 1 ]] || fail "long job $long was never stopped at its time limit (resumes ${resumes:-0})"
pass "job $long ran through $resumes time limit(s), resubmitted and resumed each time"

mkdir "$tmp/fetched"
for id in "${sweep[@]}" "$long"; do
  "$demctl" fetch "$id" -o "$tmp/fetched/$id.h5" >/dev/null || fail "fetch $id"
done
pass "fetched ${sweep[*]} $long (size and SHA-256 verified by demctl)"

# The same spec without interruption, locally: the arrays must be bit-identical.
"$demd" run --spec "$tmp/data/slurm/$long/spec.json" --out "$tmp/reference.h5" >"$tmp/ref.log" 2>&1 ||
  fail "reference run: $(tail -3 "$tmp/ref.log")"
# Every group but /provenance (job id, resumes, host) and /summary (wall times).
mapfile -t groups < <(h5ls "$tmp/reference.h5" | awk '$2 == "Group" && $1 != "provenance" && $1 != "summary" {print "/" $1}')
[[ ${#groups[@]} -ge 3 ]] || fail "reference has only ${groups[*]}"
for group in "${groups[@]}"; do
  h5diff -q "$tmp/reference.h5" "$tmp/fetched/$long.h5" "$group" "$group" ||
    fail "$group differs between the resumed Slurm run and the uninterrupted one"
done
pass "after $resumes resume(s), ${groups[*]} equal those of an uninterrupted run"
