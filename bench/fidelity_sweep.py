#!/usr/bin/python3
"""Run time against error (issue 6): for bench-4mm smooth and bench-4mm-rough2, the reference
fidelity (tc = 1e-4 s, dt = tc/50) with three seeds gives the statistical noise floor of each
observable; each sweep run then reports its wall time, particle-steps per second and the error of
each observable against the reference mean, in units of that noise floor.

Observables: dynamic angle of repose, recirculation time, flowing-layer thickness at the centre,
displacement and drift of the trajectory from x = -0.03 m (4 mm above the wall, y = 0), and the
relative L2 difference of the mean velocity in the flowing layer (cells of the reference mean with
compacity >= 0.3 and v_y < 0, i.e. above the lower boundary; a run on another grid is read at the
reference cell centres).

Noise floor of a scalar: the standard deviation of the three reference seeds. Of the velocity
field: the relative L2 difference of one seed from the mean of the other two, averaged over the
three, divided by sqrt(3/2) (the spread of a single seed about the true mean). A reference seed
itself therefore scores about 1 floor; two floors is the issue's bar for "as good as reference".

Sweep (seed 1 unless said): dt fraction 25 and 10; collision time 3e-4 and 1e-3 s (dt = tc/50);
the balanced and fast presets; and, at the fast preset (where they decide whether it is good
enough), grid cells of 2 and 8 mm and sampling windows of half and twice the reference's.

Usage: bench/fidelity_sweep.py [--demd build/server/demd] [--work DIR] [--scenes smooth,rough2]
       [--sample-rev 0.5] [--warmup-rev 0.25] [--only-reference] [--only-sweep]
       [--engine-commit SHA]
Runs two single-thread jobs at a time, longest first. Results are cached in WORK (a finished run is not redone).
Writes WORK/fidelity.md (the table) and WORK/fidelity.png (largest error against wall time).
"""
import argparse
import concurrent.futures as cf
import json
import math
import os
import subprocess
import time

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OBS = ["angle_of_repose_deg", "recirculation_time_s", "flowing_layer_thickness_m",
       "displacement_m", "drift_m", "velocity_l2"]
LABEL = {"angle_of_repose_deg": "AoR", "recirculation_time_s": "recirc.",
         "flowing_layer_thickness_m": "layer", "displacement_m": "displ.", "drift_m": "drift",
         "velocity_l2": "v L2"}


def spec_for(scene, args, seed=1, **over):
    s = {"fill": 0.3, "roughness": 0.002 if scene == "rough2" else 0.0, "rpm": 15, "d": 0.004,
         "settleTime": 0.5, "warmupRevolutions": args.warmup_rev,
         "sampleRevolutions": args.sample_rev, "threads": 1, "seed": str(seed),
         "outputs": {"gridCell": 0.004, "trajectoryHeight": 0.004, "trajectorySeedsX": [-0.03],
                     "finalParticles": False, "wallProfiles": False, "band": False,
                     "frameInterval": 100.0}}
    outputs = over.pop("outputs", {})
    s.update(over)
    s["outputs"].update(outputs)
    return s


# (collision time, dt fraction) of the presets, for ordering the queue only: core/scene/fidelity.cc is the
# source, and a stale copy here only changes the order in which jobs run.
PRESET = {"FIDELITY_BALANCED": (1e-4, 10.0), "FIDELITY_FAST": (5e-4, 10.0)}


def cost(spec):
    """Simulated seconds over dt: proportional to the job's run time, for ordering the queue."""
    tc, dtf = PRESET.get(spec.get("fidelity"), (1e-4, 50.0))
    tc = spec.get("collisionTime", tc)
    dtf = spec.get("dtFraction", dtf)
    sim = spec["settleTime"] + (spec["warmupRevolutions"] + spec["sampleRevolutions"]) * 60 / spec["rpm"]
    return sim * dtf / tc


def run(demd, work, name, spec):
    out = os.path.join(work, name + ".h5")
    meta = os.path.join(work, name + ".json")
    if os.path.exists(out) and os.path.exists(meta):
        return json.load(open(meta))
    spec_path = os.path.join(work, name + ".spec.json")
    json.dump(spec, open(spec_path, "w"))
    t0 = time.time()
    p = subprocess.run([demd, "run", "--spec", spec_path, "--out", out], capture_output=True,
                       text=True)
    r = {"name": name, "rc": p.returncode, "wall_s": time.time() - t0, "spec": spec}
    if p.returncode != 0:
        r["message"] = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else ""
    json.dump(r, open(meta, "w"))
    return r


def observables(path):
    with h5py.File(path) as f:
        s = f["summary"].attrs
        o = {k: float(s[k]) for k in ("angle_of_repose_deg", "recirculation_time_s",
                                      "flowing_layer_thickness_m")}
        o["particle_steps_per_second"] = float(s["particle_steps_per_second"])
        o["wall_time_s"] = float(s["wall_time_s"])
        o["displacement_m"] = o["drift_m"] = float("nan")
        if "trajectories" in f:  # one row per seed (docs/hdf5_layout.md)
            t = f["trajectories"]
            for k, start in enumerate(t["start"][...]):
                if abs(float(start[0]) + 0.03) < 1e-9:
                    o["displacement_m"] = float(t["displacement"][k])
                    o["drift_m"] = float(t["drift"][k])
        v = f["fields/velocity"][...]
        c = f["fields/compacity"][...]
        origin = np.array(f["fields"].attrs["origin"], float)
        h = float(f["fields"].attrs["spacing"])
    return o, v, c, origin, h


def resample(v, origin, h, ref_origin, ref_h, shape):
    """Values of field v (nz, ny, nx, 3) at the cell centres of the reference grid (nearest)."""
    nz, ny, nx = shape
    idx = []
    for axis, n in ((2, nz), (1, ny), (0, nx)):
        centres = ref_origin[axis] + (np.arange(n) + 0.5) * ref_h
        k = np.floor((centres - origin[axis]) / h).astype(int)
        idx.append(np.clip(k, 0, v.shape[2 - axis] - 1))
    return v[np.ix_(idx[0], idx[1], idx[2])]


def rel_l2(v, vref, mask):
    d = (v - vref)[mask]
    return float(np.sqrt((d ** 2).sum() / (vref[mask] ** 2).sum()))


def analyse(work, scene, rows):
    refs = [r for r in rows if r["name"].startswith(f"{scene}_reference_seed") and r["rc"] == 0]
    if len(refs) < 2:
        return None
    data = [observables(os.path.join(work, r["name"] + ".h5")) for r in refs]
    ref_origin, ref_h = data[0][3], data[0][4]
    vs = np.stack([d[1] for d in data])
    vmean = vs.mean(axis=0)
    cmean = np.stack([d[2] for d in data]).mean(axis=0)
    mask = (cmean >= 0.3) & (vmean[..., 1] < 0.0)
    mean = {k: float(np.mean([d[0][k] for d in data])) for k in OBS[:-1]}
    floor = {k: float(np.std([d[0][k] for d in data], ddof=1)) for k in OBS[:-1]}
    loo = []
    for k in range(len(data)):
        others = np.stack([vs[m] for m in range(len(data)) if m != k]).mean(axis=0)
        loo.append(rel_l2(vs[k], others, mask))
    floor["velocity_l2"] = float(np.mean(loo)) / math.sqrt(1.0 + 1.0 / (len(data) - 1))
    mean["velocity_l2"] = 0.0
    table = []
    for r in rows:
        if not r["name"].startswith(scene + "_"):
            continue
        line = {"name": r["name"][len(scene) + 1:], "rc": r["rc"], "wall_s": r["wall_s"]}
        if r["rc"] != 0:
            line["message"] = r.get("message", "")
            table.append(line)
            continue
        o, v, c, origin, h = observables(os.path.join(work, r["name"] + ".h5"))
        if v.shape != vs[0].shape or abs(h - ref_h) > 1e-12:
            v = resample(v, origin, h, ref_origin, ref_h, vs[0].shape[:3])
        o["velocity_l2"] = rel_l2(v, vmean, mask)
        line["pss"] = o["particle_steps_per_second"]
        line["values"] = {k: o[k] for k in OBS}
        line["errors"] = {k: abs(o[k] - mean[k]) / floor[k] if floor[k] > 0 else float("nan")
                          for k in OBS}
        table.append(line)
    groups = analyse_groups(work, scene, rows, data, vmean, mask, mean, floor, ref_origin, ref_h)
    return {"mean": mean, "floor": floor, "rows": table, "cells": int(mask.sum()), "groups": groups}


def analyse_groups(work, scene, rows, ref_data, vmean, mask, mean, floor, ref_origin, ref_h):
    """Settings run with several seeds (--preset-seeds): their systematic shift from the reference.

    A single run's error mixes the setting's bias with the statistical noise of both sides, and a
    floor from three seeds is itself uncertain (its 95% range spans a factor of 12). With n seeds
    of a setting the shift of its mean, |mean_g - mean_ref|, is measured against a pooled floor (the
    spread of the reference seeds and of the setting's seeds together, 2 + n - 1 degrees of freedom,
    assuming the setting does not change the statistical noise of a window) and tested by
    z = shift / (floor sqrt(1/n + 1/3)). Velocity: relative L2 difference of the setting's mean field
    from the reference mean, in single-seed floors; pure noise gives about sqrt(1/n + 1/3)."""
    by = {}
    for r in rows:
        n = r["name"]
        if not n.startswith(scene + "_") or r["rc"] != 0:
            continue
        key = n[len(scene) + 1:]
        if key == "fast" or key.startswith("fast_seed"):
            by.setdefault("fast", []).append(r)
        elif "_seed" in key and not key.startswith("reference"):
            by.setdefault(key.rsplit("_seed", 1)[0], []).append(r)
    out = {}
    for g, rs in by.items():
        if len(rs) < 3:
            continue
        data = [observables(os.path.join(work, r["name"] + ".h5")) for r in rs]
        ng = len(data)
        # No wall time: extra seeds may share the machine; the single runs' table has the timings.
        res = {"seeds": ng, "shift": {},
               "z": {}, "pooled_floor": {}}
        for k in OBS[:-1]:
            vals = np.array([d[0][k] for d in data])
            ref_vals = np.array([d[0][k] for d in ref_data])
            pooled = math.sqrt(((len(ref_vals) - 1) * ref_vals.var(ddof=1) + (ng - 1) * vals.var(ddof=1))
                               / (len(ref_vals) - 1 + ng - 1))
            shift = abs(vals.mean() - mean[k])
            res["pooled_floor"][k] = pooled
            res["shift"][k] = shift / pooled
            res["z"][k] = shift / (pooled * math.sqrt(1.0 / ng + 1.0 / len(ref_vals)))
        vs = []
        for d in data:
            v = d[1]
            if v.shape != vmean.shape or abs(d[4] - ref_h) > 1e-12:
                v = resample(v, d[3], d[4], ref_origin, ref_h, vmean.shape[:3])
            vs.append(v)
        res["shift"]["velocity_l2"] = rel_l2(np.mean(vs, axis=0), vmean, mask) / floor["velocity_l2"]
        res["z"]["velocity_l2"] = res["shift"]["velocity_l2"] / math.sqrt(1.0 / ng + 1.0 / len(ref_data))
        out[g] = res
    return out


def markdown(scene, a):
    out = [f"\n#### {scene}\n",
           "Reference mean and noise floor (standard deviation of 3 seeds; velocity: single-seed "
           f"relative L2 spread over {a['cells']} flowing-layer cells):\n",
           "| | " + " | ".join(LABEL[k] for k in OBS) + " |",
           "| --- |" + " --- |" * len(OBS),
           "| mean | " + " | ".join(f"{a['mean'][k]:.4g}" for k in OBS) + " |",
           "| noise floor | " + " | ".join(f"{a['floor'][k]:.3g}" for k in OBS) + " |", "",
           "| run | wall (s) | particle-steps/s | " +
           " | ".join(LABEL[k] + " err" for k in OBS) + " | largest |",
           "| --- | --- | --- |" + " --- |" * (len(OBS) + 1)]
    for r in a["rows"]:
        if r["rc"] != 0:
            out.append(f"| {r['name']} | {r['wall_s']:.0f} | - | failed: {r['message'][:120]} |")
            continue
        errs = [r["errors"][k] for k in OBS]
        out.append(f"| {r['name']} | {r['wall_s']:.0f} | {r['pss']:.3g} | " +
                   " | ".join(f"{e:.2f}" for e in errs) + f" | {max(errs):.2f} |")
    if a.get("groups"):
        out += ["", "Settings run with several seeds: shift of their mean from the reference mean, "
                "in pooled noise floors (z, the shift over its standard error, in brackets):", "",
                "| setting | seeds | " + " | ".join(LABEL[k] for k in OBS) + " | largest |",
                "| --- | --- |" + " --- |" * (len(OBS) + 1)]
        for g, r in sorted(a["groups"].items()):
            out.append(f"| {g} | {r['seeds']} | " +
                       " | ".join(f"{r['shift'][k]:.2f} ({r['z'][k]:.1f})" for k in OBS) +
                       f" | {max(r['shift'].values()):.2f} |")
        out.append("\npooled floors: " + "; ".join(
            f"{g}: " + ", ".join(f"{LABEL[k]} {r['pooled_floor'][k]:.3g}" for k in OBS[:-1])
            for g, r in sorted(a["groups"].items())))
    return "\n".join(out)


def plot(analyses, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for scene, a in analyses.items():
        # Single runs only: the extra seeds of --preset-seeds may run alongside other work (their
        # observables count, their wall times do not).
        pts = [(r["wall_s"], max(r["errors"].values()), r["name"]) for r in a["rows"]
               if r["rc"] == 0 and ("_seed" not in r["name"] or r["name"].startswith("reference"))]
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], label=scene)
        for x, y, n in pts:
            ax.annotate(n, (x, y), fontsize=6, xytext=(3, 2), textcoords="offset points")
    ax.axhline(2.0, color="k", ls="--", lw=0.8, label="two noise floors")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time of the job, s (1 thread)")
    ax.set_ylabel("largest error over the observables, noise floors")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=130, bbox_inches="tight")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demd", default=os.path.join(ROOT, "build/server/demd"))
    ap.add_argument("--work", default=os.path.join(ROOT, "build/fidelity"))
    ap.add_argument("--scenes", default="smooth,rough2")
    ap.add_argument("--sample-rev", type=float, default=0.5)
    ap.add_argument("--warmup-rev", type=float, default=0.25)
    ap.add_argument("--preset-seeds", type=int, default=1,
                    help="seeds of the fast preset and of each --candidate (seed 1 is the sweep's)")
    ap.add_argument("--candidate", action="append", default=[],
                    help="TC:DTF, a setting run with --preset-seeds seeds, e.g. 5e-4:10")
    ap.add_argument("--engine-commit", default="",
                    help="commit of the demd binary, when it is not the checkout's HEAD")
    ap.add_argument("--only-reference", action="store_true")
    ap.add_argument("--only-sweep", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    jobs = []
    for scene in a.scenes.split(","):
        if not a.only_sweep:
            for seed in (1, 2, 3):
                jobs.append((f"{scene}_reference_seed{seed}", spec_for(scene, a, seed)))
        if a.only_reference:
            continue
        jobs += [
            (f"{scene}_dt25", spec_for(scene, a, dtFraction=25)),
            (f"{scene}_dt10", spec_for(scene, a, dtFraction=10)),
            (f"{scene}_tc3e-4", spec_for(scene, a, collisionTime=3e-4)),
            (f"{scene}_tc1e-3", spec_for(scene, a, collisionTime=1e-3)),
            (f"{scene}_balanced", spec_for(scene, a, fidelity="FIDELITY_BALANCED")),
            (f"{scene}_fast", spec_for(scene, a, fidelity="FIDELITY_FAST")),
        ]
        fast = "FIDELITY_FAST"
        jobs += [
            (f"{scene}_fast_grid2mm", spec_for(scene, a, fidelity=fast, outputs={"gridCell": 0.002})),
            (f"{scene}_fast_grid8mm", spec_for(scene, a, fidelity=fast, outputs={"gridCell": 0.008})),
            (f"{scene}_fast_halfwindow",
             spec_for(scene, a, fidelity=fast, sampleRevolutions=a.sample_rev / 2)),
            (f"{scene}_fast_twicewindow",
             spec_for(scene, a, fidelity=fast, sampleRevolutions=a.sample_rev * 2)),
        ]
    for scene in a.scenes.split(","):
        if a.only_reference:
            break
        for k in range(2, a.preset_seeds + 1):
            jobs.append((f"{scene}_fast_seed{k}", spec_for(scene, a, k, fidelity="FIDELITY_FAST")))
        for cand in a.candidate:
            tc, dtf = (float(x) for x in cand.split(":"))
            for k in range(1, a.preset_seeds + 1):
                jobs.append((f"{scene}_tc{tc:g}_dt{dtf:g}_seed{k}",
                             spec_for(scene, a, k, collisionTime=tc, dtFraction=dtf)))
    jobs.sort(key=lambda j: -cost(j[1]))
    with cf.ThreadPoolExecutor(2) as pool:
        list(pool.map(lambda j: run(a.demd, a.work, *j), jobs))
    rows = []
    for f in sorted(os.listdir(a.work)):
        if f.endswith(".json") and not f.endswith(".spec.json"):
            rows.append(json.load(open(os.path.join(a.work, f))))
    analyses = {}
    text = [f"CPU: {os.popen('lscpu').read().split('Model name:')[1].splitlines()[0].strip()}; "
            f"{time.strftime('%Y-%m-%d', time.gmtime())}; commit "
            f"{a.engine_commit or os.popen('git -C ' + ROOT + ' rev-parse --short HEAD').read().strip()}; "
            f"protocol: "
            f"settle, {a.warmup_rev} rev warm-up, {a.sample_rev} rev sampled, 4 mm grid, 1 thread"]
    for scene in a.scenes.split(","):
        an = analyse(a.work, scene, rows)
        if an is None:
            text.append(f"\n{scene}: fewer than two finished reference seeds; no noise floor yet")
            continue
        analyses[scene] = an
        text.append(markdown(scene, an))
    md = "\n".join(text)
    open(os.path.join(a.work, "fidelity.md"), "w").write(md + "\n")
    print(md)
    if analyses:
        plot(analyses, os.path.join(a.work, "fidelity.png"))


if __name__ == "__main__":
    main()
