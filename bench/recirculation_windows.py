#!/usr/bin/python3
"""Recirculation estimator against the sampling window (issue 18 item 1): bench-4mm smooth (fill
0.3, 15 rpm, d = 4 mm) at a preset, windows of 0.5, 1 and 2 revolutions after the same settling
and warm-up, with the same seed (and more seeds if asked). For each run: the renewal estimate
/summary recirculation_time_s (N W / E) with its standard error recirculation_time_se_s, and the
former complete-trips mean recirculation_time_complete_trips_s. Then, per seed, each window's
renewal estimate against the longest window's in its standard error, and, with two seeds or more,
the seed-to-seed standard deviation at each window (the full noise floor, issue 6's yardstick).

Usage: bench/recirculation_windows.py [--demd build/server/demd] [--work DIR] [--seeds 1,2]
       [--windows 0.5,1,2] [--warmup-rev 0.5] [--fidelity FIDELITY_FAST] [--threads 1]
One job at a time (demd run), under the caller's nice. A finished run (WORK/NAME.h5 with its
.json) is not redone. Prints a Markdown table and writes it to WORK/recirculation_windows.md.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time

import h5py

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def spec_for(args, seed, window):
    return {"fill": 0.3, "roughness": 0.0, "rpm": 15, "d": 0.004, "settleTime": 0.5,
            "warmupRevolutions": args.warmup_rev, "sampleRevolutions": window,
            "threads": args.threads, "seed": str(seed), "fidelity": args.fidelity,
            "name": "recirc-w%g-s%d" % (window, seed),
            "outputs": {"meanFields": False, "trajectories": False, "topography": False,
                        "wallProfiles": False, "finalParticles": False, "band": False,
                        "recirculation": True}}


def run(args, seed, window):
    name = "w%g_seed%d" % (window, seed)
    out = os.path.join(args.work, name + ".h5")
    meta = os.path.join(args.work, name + ".json")
    if os.path.exists(out) and os.path.exists(meta):
        return name, json.load(open(meta))
    spec_path = os.path.join(args.work, name + ".spec.json")
    json.dump(spec_for(args, seed, window), open(spec_path, "w"))
    t0 = time.time()
    p = subprocess.run([args.demd, "run", "--spec", spec_path, "--out", out],
                       capture_output=True, text=True)
    r = {"rc": p.returncode, "wall_s": time.time() - t0}
    if p.returncode != 0:
        sys.stderr.write(p.stderr)
        raise SystemExit("demd run %s failed (%d)" % (name, p.returncode))
    json.dump(r, open(meta, "w"))
    return name, r


def summary(path):
    with h5py.File(path, "r") as f:
        s = f["summary"].attrs
        est = s["recirculation_estimator"]
        return {"T": float(s["recirculation_time_s"]), "se": float(s["recirculation_time_se_s"]),
                "estimator": est.decode() if isinstance(est, bytes) else str(est),
                "N": int(s["recirculation_particles"]), "E": int(s["recirculation_entries"]),
                "entered": int(s["recirculation_particles_entered"]),
                "W": float(s["recirculation_window_s"]),
                "old": float(s["recirculation_time_complete_trips_s"]),
                "old_n": int(s["recirculation_complete_trips_particles"]),
                "wall": float(s["wall_time_s"])}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--demd", default=os.path.join(ROOT, "build/server/demd"))
    ap.add_argument("--work", default="/tmp/recirculation_windows")
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--windows", default="0.5,1,2")
    ap.add_argument("--warmup-rev", type=float, default=0.5)
    ap.add_argument("--fidelity", default="FIDELITY_FAST")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    seeds = [int(s) for s in args.seeds.split(",")]
    windows = [float(w) for w in args.windows.split(",")]
    rows = {}
    for seed in seeds:
        for w in windows:
            name, _ = run(args, seed, w)
            rows[(w, seed)] = summary(os.path.join(args.work, name + ".h5"))
            r = rows[(w, seed)]
            print("window %g rev, seed %d: renewal %.4f +- %.4f s, complete trips %.4f s (%.0f s wall)"
                  % (w, seed, r["T"], r["se"], r["old"], r["wall"]), file=sys.stderr, flush=True)
    longest = max(windows)
    # The same seed, settling and warm-up give the same trajectory (one thread), so a shorter
    # window is the start of a longer one and the part a window adds to the previous one has its
    # own renewal estimate N (W_b - W_a) / (E_b - E_a): the entry rate later in the run.
    lines = ["| window (rev) | seed | W (s) | entries E / particles N (entered) | renewal T = N W / E (s) | "
             "its SE (s) | T - T(%g rev) in SE | T of the part added to the previous window (s) | "
             "complete trips, former (s) (particles) | wall (s) |" % longest,
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for seed in seeds:
        for k, w in enumerate(windows):
            r, ref = rows[(w, seed)], rows[(longest, seed)]
            z = "-" if w == longest else "%+.2f" % ((r["T"] - ref["T"]) / math.hypot(r["se"], ref["se"]))
            part = "-"
            if k > 0:
                a = rows[(windows[k - 1], seed)]
                part = "%.4f (%g-%g rev)" % (r["N"] * (r["W"] - a["W"]) / (r["E"] - a["E"]),
                                             windows[k - 1], w)
            lines.append("| %g | %d | %.3f | %d / %d (%d) | %.4f | %.4f | %s | %s | %.4f (%d) | %.0f |"
                         % (w, seed, r["W"], r["E"], r["N"], r["entered"], r["T"], r["se"], z,
                            part, r["old"], r["old_n"], r["wall"]))
    if len(seeds) > 1:
        lines += ["", "| window (rev) | renewal, mean of seeds (s) | seed-to-seed SD (s) | "
                  "mean SE (s) | complete trips, mean of seeds (s) | its seed-to-seed SD (s) |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for w in windows:
            t = [rows[(w, s)]["T"] for s in seeds]
            o = [rows[(w, s)]["old"] for s in seeds]
            se = [rows[(w, s)]["se"] for s in seeds]
            mean = lambda v: sum(v) / len(v)
            sd = lambda v: math.sqrt(sum((x - mean(v)) ** 2 for x in v) / (len(v) - 1))
            lines.append("| %g | %.4f | %.4f | %.4f | %.4f | %.4f |"
                         % (w, mean(t), sd(t), mean(se), mean(o), sd(o)))
    lines += ["", "estimator: `%s`" % rows[(windows[0], seeds[0])]["estimator"]]
    text = "\n".join(lines) + "\n"
    open(os.path.join(args.work, "recirculation_windows.md"), "w").write(text)
    sys.stdout.write(text)


if __name__ == "__main__":
    main()
