#!/usr/bin/env python3
"""Issue 18 item 2: how long the flow needs from a settled bed to steady flow.

Reads the JobEvent JSON lines of `demd run --events` for a job run with warm-up 0 (so sampling starts
when settling ends and the rotation starts), and prints per frame interval:
  - the kinetic energy, mean of the progress reports inside the interval;
  - the angle of repose of that interval alone: the frames carry running averages of the equatorial
    slice (compacity with its sample count), so the interval's own slice is
    c_w = (c2 n2 - c1 n1) / (n2 - n1); the 0.3 iso-compacity surface of each column with
    |y| <= 0.6 R is fitted by a line, as core/analysis ComputeAngleOfRepose does on the full grid.
The plateau is the mean over the last revolution (its intervals' SD is the noise floor); the flow has
settled from the start of the first quarter revolution after which the mean of every quarter
revolution is within 3 SD / sqrt(intervals in it) of the plateau.

Usage: bench/warmup_plateau.py RUN.events [RUN.events ...] [--rpm 15] [--radius 0.07]
"""
import argparse
import json
import math
import statistics


def slice_angle(c, ny, nz, cell, radius, fit_fraction=0.6, level=0.3):
    ys, zs = [], []
    for iy in range(ny):
        y = -radius + (iy + 0.5) * cell
        if abs(y) > fit_fraction * radius:
            continue
        col = c[iy * nz:(iy + 1) * nz]
        for iz in range(nz - 1, 0, -1):  # from the top down: the first cell at or above the level
            if col[iz - 1] >= level > col[iz]:
                z_lo = -radius + (iz - 0.5) * cell
                z = z_lo + cell * (col[iz - 1] - level) / (col[iz - 1] - col[iz])
                ys.append(y)
                zs.append(z)
                break
    if len(ys) < 3:
        return float("nan")
    my, mz = statistics.fmean(ys), statistics.fmean(zs)
    slope = sum((y - my) * (z - mz) for y, z in zip(ys, zs)) / sum((y - my) ** 2 for y in ys)
    return math.degrees(math.atan(abs(slope)))


def intervals(path, radius):
    frames, progress = [], []
    for line in open(path):
        e = json.loads(line)
        if "frame" in e:
            frames.append(e["frame"])
        elif "progress" in e and e["progress"].get("phase") in ("PHASE_WARMUP", "PHASE_SAMPLING"):
            p = e["progress"]
            progress.append((p.get("simulatedTimeS", 0.0), p.get("kineticEnergyJ", float("nan"))))
    rows, prev = [], None
    start = frames[0]["windowStartS"]
    for f in frames:
        n2, c2 = int(f["samples"]), f["sliceCompacity"]
        t0 = prev["windowEndS"] if prev else f["windowStartS"]
        if prev:
            n1, c1 = int(prev["samples"]), prev["sliceCompacity"]
            cw = [(b * n2 - a * n1) / (n2 - n1) for a, b in zip(c1, c2)]
        else:
            cw = c2
        angle = slice_angle(cw, f["sliceNy"], f["sliceNz"], f["sliceCell"], radius)
        ke = [k for t, k in progress if t0 < t <= f["windowEndS"]]
        rows.append(dict(t0=t0 - start, t1=f["windowEndS"] - start, angle=angle,
                         ke=statistics.fmean(ke) if ke else float("nan"),
                         cumulative_angle=f["angleOfReposeDeg"],
                         cumulative_check=slice_angle(c2, f["sliceNy"], f["sliceNz"],
                                                      f["sliceCell"], radius)))
        prev = f
    return rows


def settling_in(rows, key, period, block_rev=0.25):
    """Plateau (mean and SD over the last revolution's intervals) and the start of the first block of
    block_rev after which every block's mean is within 3 SD / sqrt(intervals per block) of it."""
    last = [r[key] for r in rows if r["t1"] > rows[-1]["t1"] - period + 1e-9]
    mean, sd = statistics.fmean(last), statistics.stdev(last)
    width = block_rev * period
    blocks = {}
    for r in rows:
        blocks.setdefault(int(r["t0"] / width + 1e-6), []).append(r[key])
    t = 0.0
    for b, vals in sorted(blocks.items()):
        if abs(statistics.fmean(vals) - mean) > 3 * sd / math.sqrt(len(vals)):
            t = (b + 1) * width
    return mean, sd, t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("events", nargs="+")
    ap.add_argument("--rpm", type=float, default=15.0)
    ap.add_argument("--radius", type=float, default=0.07)
    a = ap.parse_args()
    period = 60.0 / a.rpm
    out = {}
    for path in a.events:
        rows = intervals(path, a.radius)
        print(f"== {path}: rotation time (s, rev), interval KE (J), interval angle and the "
              f"running angle (deg; frame's / this script's on the running slice)")
        for r in rows:
            print(f"{r['t0']:5.2f}-{r['t1']:5.2f} s {r['t1'] / period:5.2f} rev  KE {r['ke']:.3e}  "
                  f"angle {r['angle']:6.2f}   running {r['cumulative_angle']:6.2f} / "
                  f"{r['cumulative_check']:6.2f}")
        res = {}
        for key in ("ke", "angle"):
            mean, sd, t = settling_in(rows, key, period)
            res[key] = dict(plateau=mean, sd=sd, settled_after_s=t, settled_after_rev=t / period)
            print(f"{key}: plateau {mean:.4g} +- {sd:.2g} (SD of the last revolution's intervals); "
                  f"quarter revolutions within 3 SD / sqrt(n) from {t:.2f} s = {t / period:.2f} rev on")
        out[path] = res
    print(json.dumps(out))


if __name__ == "__main__":
    main()
