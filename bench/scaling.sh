#!/usr/bin/env bash
# Scaling table of the engine (issue 4): bed particle-steps per second, peak memory per bed particle,
# steps between neighbour-list builds and touching pairs, from 2,000 to 500,000 bed particles, smooth
# and rough (d_w = d / 2, the ratio of bench-4mm-rough2), on 1 and 2 threads. The tumbler is the
# SPEC's (R = 0.07 m, fill 0.3, 15 rpm); the count is set by d. Each row is one dem_step_bench
# process (bench/step_bench.cc: settled bed, cached per d; rotated for SPIN seconds at tc/10,
# cached per d and wall; then timed rotating at dt = tc/50).
#
# Usage: bench/scaling.sh [WORK_DIR]   (env: DS = diameters in m, THREADS = "1 2",
#        BUDGET = timed particle-steps per row, default 4e8, SPIN = spin-up in s, default 0.2,
#        HUGEPAGES = 1 (default): malloc on transparent huge pages, as deploy/demd.service.in runs demd)
# Every size is timed in the same state: the wall has turned 18 degrees (0.2 s at 15 rpm), past
# the dilation wave of the impulsive start (which halves the contacts of a bed for some
# milliseconds) and before the first avalanche. A run from rest would time a small bed through
# that wave and a large one, whose run covers a shorter time, before it.
# The first time, settling the 1 mm bed (490,000 particles) takes about 6 minutes on 2 cores and
# each of its spin-ups about 10.
set -euo pipefail
# As demd sets it: otherwise the list build's OpenMP thread spins after each build on a core the
# step's threads need (bench/RESULTS.md, "The law's inputs in registers").
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/scaling}
mkdir -p "$work"
bin=${STEP_BENCH:-$root/build/bench/dem_step_bench}
[ -x "$bin" ] || "$root/scripts/build" dem_step_bench
ds=${DS:-"0.00625 0.004 0.002 0.00126 0.001"}
threads=${THREADS:-"1 2"}
if [ "${HUGEPAGES:-1}" = 1 ]; then export GLIBC_TUNABLES=glibc.malloc.hugetlb=1; fi
out=$work/scaling.jsonl
: > "$out"
echo "CPU: $(lscpu | sed -n 's/^Model name: *//p' | head -1); $(nproc) cores; $(date -u +%F); commit $(git -C "$root" rev-parse --short HEAD); GLIBC_TUNABLES=${GLIBC_TUNABLES:-}"
for d in $ds; do
  # Enough timed steps for about BUDGET particle-steps, between 300 and 20,000.
  n=$(/usr/bin/python3 -c "print(round(0.3*4/3*3.14159265*0.07**3*0.6/(3.14159265/6*$d**3*1.0025)))")
  steps=$(/usr/bin/python3 -c "print(max(300, min(20000, int(${BUDGET:-4e8} / $n))))")
  for rough in 0 $(/usr/bin/python3 -c "print($d / 2)"); do
    for t in $threads; do
      "$bin" --d "$d" --roughness "$rough" --threads "$t" --steps "$steps" --warm-steps 200 \
        --spin-up "${SPIN:-0.2}" --cache "$work" 2>>"$work/settle.log" | tee -a "$out"
    done
  done
done
/usr/bin/python3 - "$out" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
print("| bed particles | wall particles | threads | particle-steps/s | bytes / bed particle (peak RSS) "
      "| steps / list build | listed pairs / particle | touching pairs / particle |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for r in rows:
    print(f"| {r['n_bed']:,} | {r['n_wall']:,} | {r['threads']} | {r['particle_steps_per_s']:.3g} "
          f"| {r['peak_rss_above_base_bytes_per_particle']:.0f} | {r['steps_per_build']:.0f} "
          f"| {r['list_pairs_per_particle']:.2f} | {r['contacts_per_particle']:.2f} |")
PY
