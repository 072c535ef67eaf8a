#!/usr/bin/env bash
# Graceful under contention (issue 19, item 1): bench-4mm (fill 0.3, d 4 mm, smooth wall, 15 rpm,
# fast preset) in `demd run` on 2 threads and on 1 thread, alone and beside 1 and 2 CPU-bound
# competitors (`stress-ng --cpu N` where installed, else shell busy loops), side by side in one
# run. Prints the sampling throughput (bed particle-steps/s, /summary particle_steps_per_second)
# of each job and the ratio 2-thread / 1-thread per load; with DEMD_BASE, the same for that binary
# (e.g. the main checkout's build/server/demd) on the same loads.
#
# Usage: bench/contention.sh [WORK_DIR]   (env: DEMD = the demd to time, default build/server/demd;
#        DEMD_BASE = a second demd timed beside it; DEMD_SPIN = a demd timed with libgomp's default
#        spinning waits (GOMP_SPINCOUNT=300000, as before issue 19: the no-load reference);
#        LOADS = competitor counts, default "0 1 2"; SETTLE = settle time in s, default 0.15;
#        SAMPLE_REV = sampled revolutions, default 0.05; REPEAT = runs of each job per load,
#        interleaved between the binaries, the median reported, default 1)
# The short settle leaves the bed still moving when sampling starts: the state is the same for
# every job (the run is deterministic per thread count), so the figures compare, but they are not
# the steady rotating phase of bench/throughput.sh. Each job runs with OMP_WAIT_POLICY and
# GOMP_SPINCOUNT unset, so that demd chooses its OpenMP waits itself (server/main.cc).
set -euo pipefail
shopt -s inherit_errexit
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/contention}
demd=${DEMD:-$root/build/server/demd}
base=${DEMD_BASE:-}
spin=${DEMD_SPIN:-}
loads=${LOADS:-"0 1 2"}
repeat=${REPEAT:-1}
mkdir -p "$work"
[ -x "$demd" ] || { echo "no demd at $demd (build it: scripts/build demd)" >&2; exit 2; }
cat > "$work/spec.json" <<JSON
{"fill": 0.3, "roughness": 0, "rpm": 15, "d": 0.004, "settleTime": ${SETTLE:-0.15},
 "warmupRevolutions": 0.0, "sampleRevolutions": ${SAMPLE_REV:-0.05}, "name": "bench-4mm-contention",
 "fidelity": "FIDELITY_FAST", "outputs": {"meanFields": false, "finalParticles": true}}
JSON

competitors=()
start_load() {  # N competitors, one per core at most on this machine's 2 cores
  local n=$1
  [ "$n" -gt 0 ] || return 0
  if command -v stress-ng > /dev/null; then
    stress-ng --cpu "$n" --quiet > /dev/null 2>&1 &
    competitors+=($!)
  else
    for _ in $(seq "$n"); do
      bash -c 'while :; do :; done' &
      competitors+=($!)
    done
  fi
  sleep 0.5
}
stop_load() {
  local pid
  for pid in "${competitors[@]}"; do kill "$pid" 2> /dev/null || true; done
  for pid in "${competitors[@]}"; do wait "$pid" 2> /dev/null || true; done
  competitors=()
}
trap stop_load EXIT

rate() {  # demd threads tag [VAR=VALUE] -> "particle-steps/s of the sampling phase, digest"
  local out=$work/$3-t$2.h5
  if ! env -u OMP_WAIT_POLICY -u GOMP_SPINCOUNT -u OMP_NUM_THREADS ${4:+"$4"} \
    "$1" run --spec "$work/spec.json" --threads "$2" --out "$out" > "$work/$3-t$2.log" 2>&1; then
    tail -3 "$work/$3-t$2.log" >&2
    return 1
  fi
  /usr/bin/python3 - "$out" <<'PY'
import hashlib, sys
import h5py
f = h5py.File(sys.argv[1], "r")
h = hashlib.sha256()
f["particles"].visititems(lambda name, d: h.update(name.encode() + d[()].tobytes())
                          if isinstance(d, h5py.Dataset) else None)
print(f["summary"].attrs["particle_steps_per_second"], h.hexdigest()[:12])
PY
}
median() { /usr/bin/python3 -c 'import statistics, sys; print(statistics.median(map(float, sys.argv[1:])))' "$@"; }
cpu=$(lscpu | sed -n 's/^Model name: *//p' | head -1)
echo "CPU: $cpu; $(nproc) cores; $(date -u '+%F %H:%M UTC'); commit $(git -C "$root" rev-parse --short HEAD); competitors: $(command -v stress-ng > /dev/null && echo stress-ng || echo 'bash busy loops')"
echo "before: $(uptime)"
bins=("new:$demd:")
[ -n "$base" ] && bins+=("base:$base:")
[ -n "$spin" ] && bins+=("spin:$spin:GOMP_SPINCOUNT=300000")
rows=()
for n in $loads; do
  start_load "$n"
  declare -A runs=() state=()
  for r in $(seq "$repeat"); do  # interleaved: a drift of the machine hits every binary alike
    for b in "${bins[@]}"; do
      IFS=: read -r tag bin env <<< "$b"
      for t in 2 1; do
        read -r v d <<< "$(rate "$bin" "$t" "$tag-load$n" "$env")"
        runs[$tag$t]+=" $v"
        state[$tag$t]=$d
      done
    done
  done
  for b in "${bins[@]}"; do
    IFS=: read -r tag bin env <<< "$b"
    m2=$(median ${runs[${tag}2]}) m1=$(median ${runs[${tag}1]})
    rows+=("$n $tag $m2 ${state[${tag}2]} $m1 ${state[${tag}1]}")
    echo "  $n competitors, $tag: 2 threads${runs[${tag}2]}, 1 thread${runs[${tag}1]}" >&2
  done
  stop_load
done
echo "after: $(uptime)"
printf '%s\n' "${rows[@]}" | /usr/bin/python3 -c '
import sys
print("| competitors | demd | 2 threads (p-steps/s, median) | 1 thread (median) | 2-thread / 1-thread "
      "| final state (2 t / 1 t) |")
print("| --- | --- | --- | --- | --- | --- |")
for line in sys.stdin:
    n, tag, r2, d2, r1, d1 = line.split()
    r2, r1 = float(r2), float(r1)
    print(f"| {n} | {tag} | {r2:.3g} | {r1:.3g} | {r2 / r1:.2f} | {d2} / {d1} |")
'
for t in 2 1; do grep -h "OpenMP waits" "$work/new-load0-t$t.log" 2> /dev/null | head -1 || true; done
