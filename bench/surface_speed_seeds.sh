#!/usr/bin/env bash
# Issue 18 item 3: the free-surface speed of bench-4mm, ours against LAMMPS, over several seeds, with
# the definition /summary reports (core/analysis ComputeSurfaceSpeed: mean |v| 2 mm below the local
# 0.3 iso-compacity surface over the 3 x 3 columns around the axis), computed by the same C++ code
# on both programs' time-averaged fields (bench/fields_observables.cc). One bench/lammps_compare.sh
# run per seed, in WORK_DIR/seedK; a seed whose runs are there already is only re-analysed.
#
# Usage: bench/surface_speed_seeds.sh [WORK_DIR]   (env: SEEDS, default "1 2 3"; DEMD as for
# lammps_compare.sh). Cost on 2 cores: about 18 min per seed.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=${1:-$root/build/surface-speed}
seeds=${SEEDS:-1 2 3}
for s in $seeds; do
  echo "== seed $s"
  SEED=$s bash "$root/bench/lammps_compare.sh" "$work/seed$s" || true  # its own targets may fail
done

# Mean and seed-to-seed SD of each program's speed and angle, and whether the difference of the means
# is outside the noise (t = difference / its standard error from the two SDs).
/usr/bin/python3 - "$work" $seeds <<'PY'
import json, math, os, statistics, sys
work, seeds = sys.argv[1], sys.argv[2:]
rows = []
for s in seeds:
    p = os.path.join(work, f"seed{s}", "compare.json")
    if not os.path.exists(p):
        print(f"seed {s}: no compare.json (run failed or not finished)")
        continue
    c = json.load(open(p))
    rows.append((s, c["ours_summary"], c["lammps_summary"], c["ours"], c["lammps"]))
print("| seed | ours (m/s) | LAMMPS (m/s) | ours / LAMMPS - 1 | ours streamwise | LAMMPS streamwise "
      "| angle ours / LAMMPS (deg) |")
print("| --- | --- | --- | --- | --- | --- | --- |")
for s, o, l, _, _ in rows:
    print(f"| {s} | {o['surface_speed_m_s']:.4f} | {l['surface_speed_m_s']:.4f} | "
          f"{100 * (o['surface_speed_m_s'] / l['surface_speed_m_s'] - 1):+.1f}% | "
          f"{o['surface_streamwise_m_s']:.4f} | {l['surface_streamwise_m_s']:.4f} | "
          f"{o['angle_of_repose_deg']:.2f} / {l['angle_of_repose_deg']:.2f} |")
if len(rows) >= 2:
    def stats(xs):
        return statistics.fmean(xs), statistics.stdev(xs)
    for key in ("surface_speed_m_s", "angle_of_repose_deg"):
        o_m, o_sd = stats([r[1][key] for r in rows])
        l_m, l_sd = stats([r[2][key] for r in rows])
        n = len(rows)
        se = math.sqrt((o_sd ** 2 + l_sd ** 2) / n)  # the seeds of the two programs are independent
        d_m = o_m - l_m
        print(f"{key}: ours {o_m:.4f} +- {o_sd:.4f} (SD), LAMMPS {l_m:.4f} +- {l_sd:.4f} (SD); "
              f"difference {d_m:+.4f} +- {se:.4f} (SE, {n} seeds each, t = "
              f"{d_m / se if se else float('nan'):.1f}); ratio of means {o_m / l_m:.3f}")
PY
