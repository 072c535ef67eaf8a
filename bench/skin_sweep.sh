#!/usr/bin/env bash
# Cost of a step against the Verlet skin (issue 19, item 4; the constants of
# core/engine/skin_policy.h): dem_step_bench on the spun-up bench-4mm bed (1 thread) under
# callgrind, at fixed skin fractions, twice per fraction (STEPS timed steps and none), so that the
# difference is the instructions of STEPS steps alone; prints per fraction the instructions per
# particle and step, the steps per list build and the listed pairs per particle. Instruction counts
# repeat on a busy machine, where timings do not.
#
# Usage: bench/skin_sweep.sh [WORK_DIR]  (env: STEP_BENCH, default build/bench/dem_step_bench;
#        TC and DT_FRACTION, default 5e-4 and 10, the fast preset; FRACTIONS, default
#        "0.1 0.2 0.3 0.4 0.6"; STEPS, default 1500; ADAPTIVE=1 adds a run with the adaptive skin)
set -euo pipefail
# As demd sets it: otherwise the list build's OpenMP thread spins after each build on a core the
# step's threads need (bench/RESULTS.md, "The law's inputs in registers").
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
shopt -s inherit_errexit
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/skin_sweep}
bench=${STEP_BENCH:-$root/build/bench/dem_step_bench}
tc=${TC:-5e-4}
dtf=${DT_FRACTION:-10}
steps=${STEPS:-1500}
mkdir -p "$work"
command -v valgrind > /dev/null || { echo "valgrind is not installed" >&2; exit 2; }
run() {  # fraction steps adaptive -> instructions
  local tag="$1_$2_$3"
  valgrind --tool=callgrind --callgrind-out-file="$work/cg_$tag.out" "$bench" --d 0.004 \
    --threads 1 --tc "$tc" --dt-fraction "$dtf" --spin-up 1.0 --warm-steps 300 --steps "$2" \
    --skin-fraction "$1" --adaptive-skin "$3" --cache "$work" > "$work/out_$tag.json" \
    2> "$work/err_$tag.txt"
  sed -n 's/.*Collected : \([0-9]*\).*/\1/p' "$work/err_$tag.txt"
}
cases=()
for f in ${FRACTIONS:-0.1 0.2 0.3 0.4 0.6}; do cases+=("$f 0"); done
[ "${ADAPTIVE:-0}" = 1 ] && cases+=("0.2 1")
for c in "${cases[@]}"; do
  set -- $c
  i0=$(run "$1" 0 "$2")
  i1=$(run "$1" "$steps" "$2")
  python3 - "$work/out_$1_${steps}_$2.json" "$i0" "$i1" "$steps" "$1" "$2" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
i0, i1, steps = int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
print(json.dumps({"skin_fraction": float(sys.argv[5]), "adaptive": sys.argv[6] == "1",
                  "instructions_per_particle_step": round((i1 - i0) / steps / j["n_bed"], 1),
                  "steps_per_build": j["steps_per_build"],
                  "list_pairs_per_particle": j["list_pairs_per_particle"],
                  "skin_at_end_m": j.get("skin_at_end")}))
PY
done
