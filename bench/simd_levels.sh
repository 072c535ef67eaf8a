#!/usr/bin/env bash
# The two SIMD levels of one binary (issue 19, item 3; core/engine/simd_level.h): dem_step_bench
# on the spun-up bench-4mm bed with DEM_SIMD=avx2 (4 lanes) and DEM_SIMD=avx512 (8 lanes, where
# the CPU has it), interleaved, REPEAT times each, per case: smooth wall at the reference numerics
# on 1 and 2 threads, the fast preset (tc 5e-4, 10 steps per collision, adaptive skin) on 2
# threads, and a 2 mm rough wall at the reference numerics on 2 threads. Prints per case the best
# particle-steps/s of each level, their ratio, and whether the final states' hashes agree (they
# must: each lane's arithmetic does not depend on the width).
#
# Usage: bench/simd_levels.sh [WORK_DIR]  (env: STEP_BENCH, default build/bench/dem_step_bench;
#        REPEAT, default 3; STEPS, default 1500)
set -euo pipefail
# As demd sets it: otherwise the list build's OpenMP thread spins after each build on a core the
# step's threads need (bench/RESULTS.md, "The law's inputs in registers").
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
shopt -s inherit_errexit
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/simd_levels}
bench=${STEP_BENCH:-$root/build/bench/dem_step_bench}
repeat=${REPEAT:-3}
steps=${STEPS:-1500}
mkdir -p "$work"
[ -x "$bench" ] || "$root/scripts/build" dem_step_bench
cases=(
  "ref-1t|--threads 1"
  "ref-2t|--threads 2"
  "fast-2t|--threads 2 --tc 5e-4 --dt-fraction 10 --adaptive-skin 1"
  "rough2mm-2t|--threads 2 --roughness 0.002"
)
printf '%-12s %12s %12s %7s %s\n' case avx2 avx512 ratio same_state
for c in "${cases[@]}"; do
  name=${c%%|*}
  read -r -a extra <<< "${c#*|}"
  for r in $(seq "$repeat"); do
    for level in avx2 avx512; do
      DEM_SIMD=$level "$bench" --d 0.004 --spin-up 1.0 --warm-steps 300 --steps "$steps" \
        --cache "$work" "${extra[@]}" > "$work/${name}_${level}_$r.json"
    done
  done
  /usr/bin/python3 - "$work" "$name" "$repeat" <<'PY'
import json, sys
work, name, repeat = sys.argv[1], sys.argv[2], int(sys.argv[3])
best, hashes, ran = {}, set(), {}
for level in ("avx2", "avx512"):
    rows = [json.load(open(f"{work}/{name}_{level}_{r}.json")) for r in range(1, repeat + 1)]
    best[level] = max(r["particle_steps_per_s"] for r in rows)
    ran[level] = rows[0]["simd"]
    hashes |= {r["state_hash"] for r in rows}
note = "" if ran["avx512"] == "avx512" else " (no AVX-512 here: both ran avx2)"
print(f"{name:12s} {best['avx2']:12.4g} {best['avx512']:12.4g} "
      f"{best['avx512'] / best['avx2']:7.3f} {'yes' if len(hashes) == 1 else 'NO'}{note}")
PY
done
