#!/usr/bin/env bash
# Time to solution on paper-2mm (issue 19, items 2 and 5): R 7 cm, d 2 mm, fill 30%, 15 rpm,
# 61,586 particles, smooth wall. The same rotating bed (dem_step_bench's settled state, spun up
# 0.3 s) is stepped by dem_step_bench (the engine of demd, adaptive skin) and by LAMMPS
# (bench/lammps/rate.in, its Debian package, 2 MPI ranks, skin 0.2 d as in its peer inputs) at
# each preset's collision time and step; each prints its particle-steps/s, and the time for 10 s
# simulated follows as N x (10 s / dt) / rate. Side by side, one program after the other, ROUNDS
# times (the best of each is kept).
#
# Usage: bench/time_to_solution.sh [WORK_DIR]  (env: STEP_BENCH, default
#        build/bench/dem_step_bench; CACHE, the dem_step_bench cache holding
#        bed_d0.002_f0.3_s1.bin (made when missing: about 10 minutes); STEPS, default 2000;
#        ROUNDS, default 2; THREADS, default 2)
set -euo pipefail
# As demd sets it: otherwise the list build's OpenMP thread spins after each build on a core the
# step's threads need (bench/RESULTS.md, "The law's inputs in registers").
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
shopt -s inherit_errexit
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/time_to_solution}
bench=${STEP_BENCH:-$root/build/bench/dem_step_bench}
cache=${CACHE:-$work}
steps=${STEPS:-2000}
rounds=${ROUNDS:-2}
threads=${THREADS:-2}
mkdir -p "$work" "$cache"
command -v lmp > /dev/null || { echo "no lmp: scripts/install-deps --with-lammps" >&2; exit 2; }
common=(--d 0.002 --threads "$threads" --spin-up 0.3 --cache "$cache")
# The spun-up state (cached), then LAMMPS's copy of it.
"$bench" "${common[@]}" --warm-steps 0 --steps 1 > /dev/null
/usr/bin/python3 "$root/bench/state_to_lammps.py" "$cache/spun_d0.002_f0.3_s1_w0_rpm15_t0.3.bin" \
  "$work/bed.data" > /dev/null
n=61586
echo "CPU: $(lscpu | sed -n 's/^Model name: *//p' | head -1); $(nproc) cores; $(date -u '+%F %H:%M') UTC;" \
  "commit $(git -C "$root" rev-parse --short HEAD); $n particles; $steps steps per run"
printf "%-10s %-7s %10s %14s %14s %10s\n" preset program dt_s "p-steps/s" "10 s sim (h)" "ours/LAMMPS"
for round in $(seq "$rounds"); do
  for preset in "reference 1e-4 50" "balanced 1e-4 10" "fast 5e-4 10"; do
    set -- $preset
    dt=$(/usr/bin/python3 -c "print($2 / $3)")
    ours=$("$bench" "${common[@]}" --adaptive-skin 1 --tc "$2" --dt-fraction "$3" \
      --warm-steps 200 --steps "$steps" 2> /dev/null |
      /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['particle_steps_per_s'])")
    out=$(cd "$work" && mpirun --allow-run-as-root -np 2 lmp -in "$root/bench/lammps/rate.in" \
      -var data bed.data -var nrun "$steps" -var tc "$2" -var dtfrac "$3" -log none)
    lammps=$(/usr/bin/python3 - "$out" "$n" <<'PY'
import re, sys
m = re.findall(r"Loop time of ([0-9.e+-]+) on \d+ procs for (\d+) steps", sys.argv[1])
t, k = float(m[-1][0]), int(m[-1][1])
print(k * int(sys.argv[2]) / t)
PY
)
    for prog in ours lammps; do
      rate=${!prog}
      /usr/bin/python3 - "$1" "$prog" "$dt" "$rate" "$n" "$ours" "$lammps" <<'PY'
import sys
preset, prog, dt, rate, n, ours, lammps = sys.argv[1], sys.argv[2], *map(float, sys.argv[3:])
hours = n * (10.0 / dt) / rate / 3600.0
ratio = "%.2f" % (ours / lammps) if prog == "ours" else ""
print("%-10s %-7s %10.3g %14.4g %14.3g %10s" % (preset, prog, dt, rate, hours, ratio))
PY
    done
  done
done
