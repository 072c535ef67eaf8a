#!/usr/bin/env bash
# Cross-check of the engine against LAMMPS on bench-4mm (SPEC "Scenes"): the same contact law, the
# same rotating time before sampling and the same sampling window; the dynamic angle of repose and
# the free-surface speed at the equator are computed from time-averaged fields by the same code
# (bench/observables.py) for both programs, on the same grid.
#
# Usage: bench/lammps_compare.sh [WORK_DIR]
#   env: WARMUP_REV, SAMPLE_REV, DUMP_EVERY; SEED (k = 1, 2, ...: our spec's seed k, LAMMPS's
#   diameter seed 12345 + k - 1, so k = 1 is the first comparison); DEMD (a demd binary to use
#   as is; unset: build/server/demd, built first).
# A run whose output is in WORK_DIR already (final.data, dump.sample, ours.h5) is not repeated, so
# a second call only redoes the analysis.
# Cost on 2 cores: LAMMPS settle ~3 min and 800,000 steps ~11 min; ours ~4 min.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/lammps-compare}
peers=$root/../shared/peers/lammps
warm_rev=${WARMUP_REV:-0.375}   # rotating time before sampling, revolutions (15 rpm: 4 s each)
sample_rev=${SAMPLE_REV:-0.125}
dump_every=${DUMP_EVERY:-2500}
seed=${SEED:-1}
lammps_seed=$((12345 + seed - 1))
mkdir -p "$work"
cd "$work"
"$root/scripts/install-deps" --with-lammps --with-plot
if [ -z "${DEMD:-}" ]; then
  "$root/scripts/build" demd dem_fields_observables
  DEMD=$root/build/server/demd
fi

# LAMMPS: tumbler.in settles the lattice-placed bed while the wall already rotates (0.4 s = 0.1 rev),
# so its rotating warm-up is shorter by that much; dt = tc/50 = 2e-6 s, 15 rpm = 0.25 rev/s.
steps_per_rev=2000000
settle_steps=200000
warm_steps=$(/usr/bin/python3 -c "print(max(0, round(($warm_rev - 0.1) * $steps_per_rev)))")
sample_steps=$(/usr/bin/python3 -c "print(round($sample_rev * $steps_per_rev))")
if [ ! -f final.data ]; then
  cp "$peers"/*.in "$peers"/*.py .
  /usr/bin/time -v -o lammps_settle.time mpirun --allow-run-as-root -np 2 lmp -in tumbler.in \
    -var nsettle 150000 -var nrun 50000 -var seed "$lammps_seed" -var dataout final.data \
    -log lammps_settle.log >/dev/null
fi
if [ ! -f dump.sample.done ]; then
  /usr/bin/time -v -o lammps_run.time mpirun --allow-run-as-root -np 2 lmp -in "$root/bench/lammps/compare.in" \
    -var data final.data -var nwarm "$warm_steps" -var nsample "$sample_steps" -var ndump "$dump_every" \
    -var dumpfile dump.sample -log lammps_run.log >/dev/null
  touch dump.sample.done
fi

# Ours: the same scene with the LAMMPS particle count is not possible through fill alone (lattice
# placement gives 7,809, the SPEC formula 7,698); we use the SPEC's and report both.
cat > bench4mm.json <<JSON
{"fill": 0.3, "roughness": 0, "rpm": 15, "d": 0.004, "settleTime": 0.5, "seed": $seed,
 "warmupRevolutions": $warm_rev, "sampleRevolutions": $sample_rev, "threads": 2,
 "outputs": {"gridCell": 0.008}}
JSON
[ -f ours.h5 ] || /usr/bin/time -v -o ours.time "$DEMD" run --spec bench4mm.json --out ours.h5 > ours.log 2>&1

ours=$(/usr/bin/python3 "$root/bench/observables.py" ours ours.h5)
lmp=$(/usr/bin/python3 "$root/bench/observables.py" lammps dump.sample --grid ours.h5 \
  --write-fields lammps_fields.h5)
# The /summary definition, by core/analysis itself, on both sets of fields.
fields_obs=${FIELDS_OBSERVABLES:-$root/build/bench/dem_fields_observables}
ours_summary=$("$fields_obs" ours.h5)
lmp_summary=$("$fields_obs" lammps_fields.h5)
echo "ours:   $ours"
echo "lammps: $lmp"
echo "ours (/summary definition):   $ours_summary"
echo "lammps (/summary definition): $lmp_summary"
/usr/bin/python3 - "$ours" "$lmp" "$ours_summary" "$lmp_summary" <<'PY'
import json, sys
o, l, os_, ls = (json.loads(a) for a in sys.argv[1:5])
json.dump(dict(ours=o, lammps=l, ours_summary=os_, lammps_summary=ls), open("compare.json", "w"))
dvs = os_["surface_speed_m_s"] / ls["surface_speed_m_s"] - 1
print(f"surface speed (/summary definition): ours {os_['surface_speed_m_s']:.4f} m/s, "
      f"LAMMPS {ls['surface_speed_m_s']:.4f} m/s, difference {100*dvs:+.1f}%")
da = o["angle_of_repose_deg"] - l["angle_of_repose_deg"]
dv = o["surface_speed_m_s"] / l["surface_speed_m_s"] - 1
print(f"angle of repose: ours {o['angle_of_repose_deg']:.2f} deg, LAMMPS {l['angle_of_repose_deg']:.2f} deg, "
      f"difference {da:+.2f} deg (target within 1.5)")
print(f"surface speed at the equator: ours {o['surface_speed_m_s']:.4f} m/s, LAMMPS {l['surface_speed_m_s']:.4f} m/s, "
      f"difference {100*dv:+.1f}% (target within 10%)")
sys.exit(0 if abs(da) <= 1.5 and abs(dv) <= 0.10 else 1)
PY
