#!/usr/bin/env bash
# Side-by-side throughput on the same machine, one program after the other, each on both cores:
# bench-4mm (smooth) and bench-4mm-rough2 (2 mm wall particles) with `demd run` and with LAMMPS
# (../shared/peers/lammps). Prints bed particle-steps per second in the rotating phase and the ratio.
#
# Usage: bench/throughput.sh [WORK_DIR]     (env: NRUN = timed steps, default 20000; REPEAT = runs
#        of each program per scene, alternating, default 1;
#        DEMD = a demd binary to time instead of building build/server/demd)
# LAMMPS needs a settled bed: the script reuses WORK_DIR/final.data (e.g. from lammps_compare.sh)
# or makes one (about 5 minutes on 2 quiet cores).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/throughput}
peers=$root/../shared/peers/lammps
nrun=${NRUN:-20000}
mkdir -p "$work"
cd "$work"
"$root/scripts/install-deps" --with-lammps
if [ -z "${DEMD:-}" ]; then "$root/scripts/build" demd; DEMD=$root/build/server/demd; fi
cp "$peers"/*.in "$peers"/*.py .
if [ ! -f final.data ]; then
  mpirun --allow-run-as-root -np 2 lmp -in tumbler.in -var nsettle 150000 -var nrun 50000 \
    -var dataout final.data -log none >/dev/null
fi
[ -f rough2.data ] || /usr/bin/python3 add_rough_wall.py final.data rough2.data 0.07 0.002 > rough2.log

lammps_rate() {  # input data -> bed particle-steps/s from "Loop time of T on 2 procs for N steps with A atoms"
  local out
  out=$(mpirun --allow-run-as-root -np 2 lmp -in "$1" -var data "$2" -var nrun "$nrun" -log none)
  /usr/bin/python3 - "$out" 7809 <<'PY'
import re, sys
m = re.findall(r"Loop time of ([0-9.e+-]+) on \d+ procs for (\d+) steps", sys.argv[1])
t, n = float(m[-1][0]), int(m[-1][1])
print(f"{n * int(sys.argv[2]) / t:.4g}")
PY
}

ours_rate() {  # roughness -> bed particle-steps/s over the sampling window
  # Warm-up 0.15 rev (0.6 s): the bed turns past its angle of repose (about 0.08 rev) and the
  # avalanche becomes steady flow; timed before that, the bed is still a rigid, fully-contacted
  # block and the figure would not be the rotating phase's. LAMMPS's final.data has rotated
  # 0.5 s (tumbler.in), the same state.
  cat > tp_ours.json <<JSON
{"fill": 0.3, "roughness": $1, "rpm": 15, "d": 0.004, "settleTime": 0.5, "warmupRevolutions": 0.15,
 "sampleRevolutions": $(/usr/bin/python3 -c "print($nrun / 2000000)"), "threads": 2,
 "outputs": {"meanFields": false, "finalParticles": false}}
JSON
  "$DEMD" run --spec tp_ours.json --out tp_ours.h5 >tp_ours.log 2>&1
  h5dump -a /summary/particle_steps_per_second tp_ours.h5 | awk '/\(0\):/ {print $2}'
}

cpu=$(lscpu | sed -n 's/^Model name: *//p' | head -1)
echo "CPU: $cpu; $(nproc) cores; $(date -u +%F); commit $(git -C "$root" rev-parse --short HEAD)"
# REPEAT > 1: the two programs alternate REPEAT times per scene (this host's rates move by 10-25%
# between runs of one program), and a last row per scene gives the median of the ratios.
repeat=${REPEAT:-1}
printf "%-18s %16s %16s %8s\n" scene "demd p-steps/s" "LAMMPS p-steps/s" ratio
for scene in smooth rough2; do
  ratios=()
  for _ in $(seq "$repeat"); do
    if [ $scene = smooth ]; then l=$(lammps_rate bench.in final.data); o=$(ours_rate 0)
    else l=$(lammps_rate bench_rough.in rough2.data); o=$(ours_rate 0.002); fi
    r=$(/usr/bin/python3 -c "print($o / $l)")
    ratios+=("$r")
    printf "%-18s %16.4g %16.4g %8.2f\n" "bench-4mm-$scene" "$o" "$l" "$r"
  done
  if [ "$repeat" -gt 1 ]; then
    printf "%-18s %16s %16s %8.2f\n" "bench-4mm-$scene" "median of $repeat" "" \
      "$(/usr/bin/python3 -c "import statistics, sys; print(statistics.median(map(float, sys.argv[1:])))" "${ratios[@]}")"
  fi
done
