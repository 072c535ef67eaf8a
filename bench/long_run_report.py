#!/usr/bin/python3
"""Report of bench/long_run.sh: kinetic energy against revolutions (from demd run's progress lines)
and the bounds from /summary. Prints a Markdown summary; writes a PNG of the energy trace.

Bounded energy: the mean kinetic energy of each revolution after the first stays within a factor of
two of the mean over the whole run, and no guard check saw more than 5x that mean. Inside: the
farthest particle centre over every guard check is within R - d_min/2 plus 5% of d (a contact
overlap), and at the end every particle is.
Usage: long_run_report.py RESULT.h5 DEMD_RUN.log OUT.png
"""
import math
import re
import sys

import h5py
import numpy as np

h5, log, png = sys.argv[1:4]
line = re.compile(r"sampling\s+step \d+/\d+ t=([\d.]+)s rev=([\d.]+) .* KE=([\d.e+-]+) J "
                  r"overlap=([\d.]+)")
rev, ke, ov = [], [], []
for l in open(log):
    m = line.search(l)
    if m:
        rev.append(float(m.group(2)))
        ke.append(float(m.group(3)))
        ov.append(float(m.group(4)))
rev, ke = np.array(rev), np.array(ke)
with h5py.File(h5) as f:
    s = f["summary"].attrs
    spec = f["spec"].attrs
    R = 0.5 * float(spec["tumbler_diameter"])
    d = float(spec["d"])
    d_min = (1.0 - float(spec["polydispersity"])) * d
    x = f["particles/position"][...]
    summary = {k: float(s[k]) for k in ("max_kinetic_energy_J", "kinetic_energy_J",
                                         "max_centre_radius_m", "max_overlap_ratio", "steps",
                                         "simulated_time_s", "wall_time_s", "numerical_restitution",
                                         "dt_s")}
inside = R - 0.5 * d_min + 0.05 * d
r_end = np.sqrt((x ** 2).sum(axis=1)).max()
mean = summary["kinetic_energy_J"]
per_rev = [ke[(rev >= k) & (rev < k + 1)].mean() for k in range(1, int(rev.max()))
           if ((rev >= k) & (rev < k + 1)).any()]
ok_energy = all(0.5 * mean < e < 2.0 * mean for e in per_rev) and \
    summary["max_kinetic_energy_J"] < 5.0 * mean
ok_inside = summary["max_centre_radius_m"] < inside and r_end < inside
print(f"| revolutions | {rev.max():.2f} |\n| steps | {summary['steps']:.0f} |\n"
      f"| wall time | {summary['wall_time_s']:.0f} s |\n"
      f"| mean kinetic energy (window) | {mean:.4g} J |\n"
      f"| per-revolution mean, revs 1..{len(per_rev)} | {min(per_rev):.4g} to {max(per_rev):.4g} J |\n"
      f"| largest at a guard check | {summary['max_kinetic_energy_J']:.4g} J |\n"
      f"| farthest centre, whole run | {summary['max_centre_radius_m'] * 1e3:.3f} mm "
      f"(inside: < {inside * 1e3:.3f} mm) |\n| farthest centre at the end | {r_end * 1e3:.3f} mm |\n"
      f"| largest overlap / d | {summary['max_overlap_ratio']:.4f} |\n"
      f"| energy bounded | {'yes' if ok_energy else 'NO'} |\n"
      f"| every particle inside | {'yes' if ok_inside else 'NO'} |")
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
fig, ax = plt.subplots(figsize=(6.5, 3.2))
ax.plot(rev, ke * 1e3, lw=0.6)
ax.axhline(mean * 1e3, color="k", ls="--", lw=0.8, label="mean over the run")
ax.set_xlabel("revolutions")
ax.set_ylabel("bed kinetic energy, mJ")
ax.legend(fontsize=8)
fig.savefig(png, dpi=130, bbox_inches="tight")
sys.exit(0 if ok_energy and ok_inside else 1)
