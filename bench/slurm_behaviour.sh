#!/usr/bin/env bash
# The Slurm behaviour that demd's Slurm backend relies on: brings up a private one-node cluster
# (tests/slurm/slurm_cluster.sh) and checks it (about 2 min). Besides pass/fail
# it prints measurements (signal timing, squeue formats, sacct behaviour),
# marked "INFO", so that they can be re-checked on other Slurm versions.
# Exit 77 = skipped (not root / Slurm not installed). KEEP_TMP=1 keeps files.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")/../tests/slurm" && pwd)
# shellcheck source=tests/slurm/slurm_cluster.sh
source "$here/slurm_cluster.sh"

if ! slurm_can_run; then
    echo "SKIP: cannot run a local Slurm cluster"
    exit 77
fi

tmp=$(mktemp -d)
cleanup() {
    slurm_down "$tmp/cluster"
    if [[ ${KEEP_TMP:-0} == 1 ]]; then
        echo "kept $tmp"
    else
        rm -rf "$tmp"
    fi
}
trap cleanup EXIT

fail() {
    echo "FAIL: $*" >&2
    squeue -h -r -t all -o '%i|%T|%r' >&2 || true
    exit 1
}
info() { echo "INFO: $*"; }
pass() { echo "PASS: $*"; }

mkdir -p "$tmp/cluster" "$tmp/work"
slurm_up "$tmp/cluster" || fail "slurm_up"
cd "$tmp/work"

submit() { sbatch --parsable "$@" | cut -d';' -f1; }
# -t all: without it squeue hides ended jobs even when asked for by id.
state_of() { squeue -h -t all -j "$1" -o %T 2>/dev/null | head -n 1; }

# wait_state ID REGEX SECONDS: poll until the job's state matches REGEX.
wait_state() {
    local id=$1 want=$2 secs=$3 i s=
    for ((i = 0; i < secs * 2; i++)); do
        s=$(state_of "$id")
        [[ $s =~ ^($want)$ ]] && return 0
        sleep 0.5
    done
    echo "job $id: state '$s', wanted '$want' after ${secs}s" >&2
    return 1
}

# --- (1) a trivial batch job runs and writes its output file
id=$(submit -o hi.out --wrap 'echo hi')
wait_state "$id" COMPLETED 30 || fail "(1) echo job did not complete"
grep -qx hi hi.out || fail "(1) hi.out: '$(cat hi.out 2>/dev/null)'"
pass "(1) sbatch --wrap 'echo hi' -> COMPLETED, hi.out = hi"

# --- (3) job arrays; also how squeue lists them
# A held array shows the compact pending form before it is split into tasks.
held=$(submit --hold --array=0-2 -o /dev/null --wrap true)
info "(3) held array, squeue -h -t all -o '%i|%T|%r':"
squeue -h -t all -j "$held" -o '%i|%T|%r' | sed 's/^/INFO:     /'
info "(3) same with -r:"
squeue -h -r -t all -j "$held" -o '%i|%T|%r' | sed 's/^/INFO:     /'
scancel "$held"

# single quotes on purpose: expanded by the job, not by us
# shellcheck disable=SC2016
arr=$(submit --array=0-2 -o /dev/null \
    --wrap 'echo $SLURM_ARRAY_TASK_ID > out_$SLURM_ARRAY_TASK_ID')
for t in 0 1 2; do
    wait_state "${arr}_$t" COMPLETED 30 || fail "(3) array task $t"
    [[ $(cat "out_$t" 2>/dev/null) == "$t" ]] || fail "(3) out_$t"
done
pass "(3) array ${arr}_[0-2] ran all three tasks"
info "(3) ended array, squeue -h -r -t all -o '%i|%T|%r':"
squeue -h -r -t all -j "$arr" -o '%i|%T|%r' | sed 's/^/INFO:     /'

# --- (2) two 1-CPU jobs with --mem run concurrently on the 2 CPUs
a=$(submit -c 1 --mem=100M -o /dev/null --wrap 'sleep 20')
b=$(submit -c 1 --mem=100M -o /dev/null --wrap 'sleep 20')
wait_state "$a" RUNNING 15 || fail "(2) job $a not running"
wait_state "$b" RUNNING 15 || fail "(2) job $b not running"
[[ $(state_of "$a") == RUNNING ]] || fail "(2) $a stopped before $b started"
pass "(2) jobs $a and $b RUNNING at the same time"

# --- (4) scancel of a running job ends as CANCELLED and stays visible
scancel "$b"
wait_state "$b" CANCELLED 15 || fail "(4) $b not CANCELLED"
pass "(4) scancel $b -> CANCELLED"
info "(4) squeue -h -t all -j $b -o '%i|%T|%r': $(squeue -h -t all -j "$b" -o '%i|%T|%r')"
wait_state "$a" COMPLETED 40 || fail "(2) $a did not complete"

# --- (5) --signal=B:TERM@30 with --time=1
# sig.sh exits 75 on the early warning; ign.sh ignores it and runs into the
# time limit, to see the TIMEOUT path and when its TERM arrives.
cat >sig.sh <<'EOF'
#!/bin/bash
f=$PWD/sig.log
echo "start $(date +%s)" >"$f"
sleep 300 & pid=$!
trap 'echo "got TERM at $SECONDS" >>"$f"; kill $pid' TERM
wait $pid
echo "exit 75 at $SECONDS" >>"$f"
exit 75
EOF
cat >ign.sh <<'EOF'
#!/bin/bash
f=$PWD/ign.log
echo "start $(date +%s)" >"$f"
trap 'echo "got TERM at $SECONDS" >>"$f"' TERM
while :; do sleep 1; done
EOF
t0=$(date +%s)
sig=$(submit --time=1 --signal=B:TERM@30 -o sig.out sig.sh)
ign=$(submit --time=1 --signal=B:TERM@30 -o ign.out ign.sh)
wait_state "$sig" RUNNING 15 || fail "(5) $sig not running"
wait_state "$ign" RUNNING 15 || fail "(5) $ign not running"
wait_state "$sig" 'COMPLETED|FAILED|TIMEOUT|CANCELLED' 120 ||
    fail "(5) $sig did not end"
wait_state "$ign" 'TIMEOUT|FAILED|CANCELLED|COMPLETED' 150 ||
    fail "(5) $ign did not end"
t1=$(date +%s)
info "(5) both jobs ended $((t1 - t0)) s after submission"
info "(5) sig.log (TERM trap, exit 75):"
sed 's/^/INFO:     /' sig.log
info "(5) ign.log (TERM trap, keeps running):"
sed 's/^/INFO:     /' ign.log
for j in "$sig" "$ign"; do
    info "(5) job $j: squeue '%i|%T|%r|%M|%l': $(squeue -h -t all -j "$j" -o '%i|%T|%r|%M|%l')"
    info "(5) job $j: scontrol: $(scontrol show job "$j" |
        grep -oE '(JobState|Reason|ExitCode|RunTime|TimeLimit)=[^ ]+' | tr '\n' ' ')"
done
grep -q '^got TERM at' sig.log || fail "(5) sig.sh never got TERM"
pass "(5) --signal=B:TERM@30 delivered; end state $(state_of "$sig")"

# --- sacct without accounting storage
set +e
out=$(sacct -j "$sig" 2>&1)
rc=$?
set -e
info "sacct -j $sig: rc=$rc output: $out"

# --- (6) squeue on ended and unknown job ids
out=$(squeue -h -j "$id" -o '%i|%T|%r' 2>&1) || fail "(6) squeue -j $id: $out"
info "(6) ended job without -t: squeue -h -j $id -> '$out' (empty: hidden)"
out=$(squeue -h -t all -j "$id" -o '%i|%T|%r' 2>&1) ||
    fail "(6) squeue -t all -j $id: $out"
info "(6) ended job: squeue -h -t all -j $id -o '%i|%T|%r' -> '$out'"
[[ $out == "$id|COMPLETED|"* ]] || fail "(6) unexpected '$out'"
pass "(6) squeue -t all shows ended jobs within MinJobAge"
for ids in 999999 "999999,999998" "$id,999999"; do
    set +e
    out=$(squeue -h -t all -j "$ids" -o '%i|%T|%r' 2>&1)
    rc=$?
    set -e
    info "(6) squeue -h -t all -j $ids -> rc=$rc output: '$out'"
done

info "final squeue -h -r -t all -o '%i|%T|%r':"
squeue -h -r -t all -o '%i|%T|%r' | sed 's/^/INFO:     /'
echo "ALL PASSED"
