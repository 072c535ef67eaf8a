# shellcheck shell=bash
# Throwaway one-node Slurm cluster living entirely in a temp directory.
#
# Source this file, then:
#   slurm_can_run || exit 77        # skip when root/binaries are missing
#   slurm_up "$dir" || exit 1       # exports SLURM_CONF=$dir/slurm.conf
#   trap 'slurm_down "$dir"' EXIT
#
# Nothing under /etc/slurm or the system munge is used or touched: munged gets a
# private key and socket, and slurm.conf points every daemon and client at it
# through AuthInfo=socket=... (read by both auth/munge and cred/munge in 22.05).
# Ports are picked fresh, so several clusters can coexist on one host.

# Prints a TCP port that was free a moment ago (the kernel picks it).
_slurm_free_port() {
    python3 -c 'import socket
s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

# Reports a slurm_up failure with the log tails, then stops whatever had
# already started so that a failed start leaves no daemons behind.
_slurm_fail() {
    local dir=$1 f
    echo "slurm_up: $2" >&2
    for f in "$dir"/log/*.log; do
        [[ -s $f ]] || continue
        echo "---- tail $f" >&2
        tail -n 25 "$f" >&2
    done
    slurm_down "$dir"
    return 1
}

# Stops the process named in a pid file: TERM, wait up to ~5 s, then KILL.
_slurm_stop_pidfile() {
    local pidfile=$1 pid i
    [[ -s $pidfile ]] || return 0
    pid=$(<"$pidfile")
    if [[ $pid =~ ^[0-9]+$ ]] && kill -0 "$pid" 2>/dev/null; then
        kill -TERM "$pid" 2>/dev/null || true
        for ((i = 0; i < 50; i++)); do
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.1
        done
        if kill -0 "$pid" 2>/dev/null; then
            kill -KILL "$pid" 2>/dev/null || true
            sleep 0.2
        fi
    fi
    rm -f "$pidfile"
}

# Returns 0 when a local cluster can be started here, else 1 with a reason.
slurm_can_run() {
    local b
    if [[ $(id -u) -ne 0 ]]; then
        echo "slurm_can_run: not root (slurmd must run as root)" >&2
        return 1
    fi
    for b in slurmctld slurmd munged munge unmunge sbatch squeue scancel sinfo \
        python3; do
        if ! command -v "$b" >/dev/null 2>&1 &&
            ! [[ -x /usr/sbin/$b ]]; then
            echo "slurm_can_run: '$b' not found" >&2
            return 1
        fi
    done
    return 0
}

# slurm_up DIR: start munged, slurmctld and slurmd under DIR and wait until
# the node is idle. Returns nonzero (with log tails on stderr) on failure.
slurm_up() {
    local dir=${1:?usage: slurm_up DIR}
    local host cpus mem_mb ctld_port slurmd_port i state
    dir=$(cd "$dir" && pwd) || return 1
    # daemons live in sbin, which is not on every root PATH
    PATH=$PATH:/usr/sbin:/sbin

    mkdir -p "$dir"/{state,spool,log,munge} || return 1
    # munged refuses key/socket dirs that others can write to, and warns
    # unless everyone can traverse to the socket
    chmod 755 "$dir/munge"

    dd if=/dev/urandom of="$dir/munge/munge.key" bs=1 count=1024 status=none ||
        return 1
    chmod 400 "$dir/munge/munge.key"

    # --force: tolerate the sticky, world-writable /tmp above our dir
    if ! munged --force \
        --socket="$dir/munge/munge.socket" \
        --key-file="$dir/munge/munge.key" \
        --pid-file="$dir/munge/munged.pid" \
        --log-file="$dir/log/munged.log" \
        --seed-file="$dir/munge/munged.seed" \
        >>"$dir/log/munged.stderr.log" 2>&1; then
        _slurm_fail "$dir" "munged failed to start"
        return 1
    fi
    for ((i = 0; i < 50; i++)); do
        [[ -S $dir/munge/munge.socket ]] && break
        sleep 0.1
    done
    if ! munge -S "$dir/munge/munge.socket" -n </dev/null |
        unmunge -S "$dir/munge/munge.socket" >/dev/null 2>&1; then
        _slurm_fail "$dir" "private munged does not answer"
        return 1
    fi

    host=$(hostname -s)
    cpus=$(nproc)
    # Leave headroom: slurmd drains a node that claims more than it has.
    mem_mb=$(awk '/^MemAvailable:/ {printf "%d", $2 / 1024 * 0.8}' /proc/meminfo)
    ((mem_mb >= 256)) || mem_mb=256
    ctld_port=$(_slurm_free_port) || { _slurm_fail "$dir" "no free port"; return 1; }
    slurmd_port=$ctld_port
    while [[ $slurmd_port == "$ctld_port" ]]; do
        slurmd_port=$(_slurm_free_port) ||
            { _slurm_fail "$dir" "no free port"; return 1; }
    done

    # An empty plugstack keeps the system /etc/slurm/plugstack.conf out.
    : >"$dir/plugstack.conf"
    cat >"$dir/slurm.conf" <<EOF
ClusterName=demtest
SlurmctldHost=$host(127.0.0.1)
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$dir/munge/munge.socket
SlurmUser=root
SlurmdUser=root
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
StateSaveLocation=$dir/state
SlurmdSpoolDir=$dir/spool
SlurmctldPidFile=$dir/slurmctld.pid
SlurmdPidFile=$dir/slurmd.pid
SlurmctldLogFile=$dir/log/slurmctld.log
SlurmdLogFile=$dir/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
PlugStackConfig=$dir/plugstack.conf
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
# CPUs and memory are both consumable; count CPUs (not cores) so that -c 1
# jobs pack one per CPU even on hyperthreaded hosts. Jobs without --mem get
# a per-CPU share instead of the whole node, which would serialise them.
SelectTypeParameters=CR_CPU_Memory
DefMemPerCPU=$((mem_mb / cpus))
# Ended jobs stay visible to squeue (with their final state) for 10 minutes.
MinJobAge=600
ReturnToService=2
MpiDefault=none
# Fast startup/turnaround for tests.
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
# The default MailProg is not installed; it only produces a log error.
MailProg=/bin/true
NodeName=$host NodeAddr=127.0.0.1 NodeHostname=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
    export SLURM_CONF=$dir/slurm.conf

    # -i: ignore stale state files (there are none, but be explicit)
    if ! slurmctld -f "$SLURM_CONF" -i >>"$dir/log/slurmctld.stderr.log" 2>&1; then
        _slurm_fail "$dir" "slurmctld failed to start"
        return 1
    fi
    if ! slurmd -f "$SLURM_CONF" -N "$host" >>"$dir/log/slurmd.stderr.log" 2>&1; then
        _slurm_fail "$dir" "slurmd failed to start"
        return 1
    fi

    for ((i = 0; i < 60; i++)); do
        state=$(sinfo -h -n "$host" -o '%T' 2>/dev/null | head -n 1)
        [[ $state == idle ]] && return 0
        sleep 0.5
    done
    sinfo -N -l >&2 2>&1 || true
    _slurm_fail "$dir" "node '$host' not idle after 30 s (state: '${state:-none}')"
    return 1
}

# slurm_down DIR: stop the daemons started by slurm_up DIR. Idempotent and
# quiet, so it is safe in an EXIT trap even if slurm_up failed half-way.
slurm_down() {
    local dir=${1:-}
    local conf i
    [[ -n $dir && -d $dir ]] || return 0
    conf=$dir/slurm.conf
    # slurmd's death does not end running jobs (slurmstepd lives on), so let
    # Slurm cancel and reap them while the daemons are still up.
    if [[ -s $dir/slurmctld.pid && -f $conf ]] &&
        kill -0 "$(<"$dir/slurmctld.pid")" 2>/dev/null; then
        SLURM_CONF=$conf timeout 10 scancel --quiet --user="$(id -un)" \
            2>/dev/null || true
        for ((i = 0; i < 50; i++)); do
            [[ -z $(SLURM_CONF=$conf timeout 5 squeue -h -t R,CG,S -o %i \
                2>/dev/null) ]] && break
            sleep 0.2
        done
    fi
    _slurm_stop_pidfile "$dir/slurmd.pid"
    _slurm_stop_pidfile "$dir/slurmctld.pid"
    _slurm_stop_pidfile "$dir/munge/munged.pid"
    _slurm_kill_leftovers "$conf"
    return 0
}

# Last resort after the daemons are gone: KILL slurmstepd and job processes
# of this cluster only, recognised by SLURM_CONF=<our conf> in their initial
# environment (job processes also carry SLURM_JOB_ID).
_slurm_kill_leftovers() {
    local conf=$1 env_file pid comm env
    for env_file in /proc/[0-9]*/environ; do
        pid=${env_file#/proc/}
        pid=${pid%/environ}
        [[ $pid == "$$" || $pid == "$BASHPID" ]] && continue
        env=$(tr '\0' '\n' 2>/dev/null <"$env_file") || continue
        grep -qxF "SLURM_CONF=$conf" <<<"$env" || continue
        comm=$(cat 2>/dev/null <"/proc/$pid/comm") || continue
        if [[ $comm == slurmstepd ]] || grep -q '^SLURM_JOB_ID=' <<<"$env"; then
            kill -KILL "$pid" 2>/dev/null || true
        fi
    done
}
