#!/usr/bin/python3
"""Stability stress of the engine (issue 6): where do runs break, and do the guards catch every one?

Part 1, limits: for bench-4mm (smooth) and bench-4mm-rough2, short runs (settle, then 0.15 rev of
rotation) over dt_fraction at tc = 1e-4 s (50, the resolved run every other is compared with, down
to 1.2) and over the collision time at dt = tc/50 and tc/10, with
`demd run --unchecked-fidelity` so that settings submission refuses are run anyway. Each run either
finishes (its /summary gives the largest overlap ratio, the probe's restitution and the mean kinetic
energy, which must stay within 2x of the resolved run's) or is stopped by a guard, in which case no
result file may exist and no non-finite number may have been written.

Part 2, the ends of the allowed ranges (fill 0.05 and 0.7, rpm 0.5 and 60, d 0.5 mm and 8 mm,
roughness 0.25 mm and 6 mm), each changed alone from bench-4mm at reference fidelity, submitted
through the normal validation (demd run without the flag): refused with a message, or run for 0.2 s
of rotation after settling.

Usage: bench/stability_sweep.py [--demd build/server/demd] [--work DIR] [--part limits|ends|all]
Runs two single-thread jobs at a time (both cores, no thread barriers to starve). Prints Markdown
tables; raw results go to WORK/stability.jsonl.
"""
import argparse
import concurrent.futures as cf
import json
import math
import os
import subprocess
import time

import h5py

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_job(demd, work, name, spec, unchecked):
    spec_path = os.path.join(work, name + ".json")
    out = os.path.join(work, name + ".h5")
    if os.path.exists(out):
        os.remove(out)
    with open(spec_path, "w") as f:
        json.dump(spec, f)
    cmd = [demd, "run", "--spec", spec_path, "--out", out, "--threads", "1"]
    if unchecked:
        cmd.append("--unchecked-fidelity")
    t0 = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.time() - t0
    r = {"name": name, "rc": p.returncode, "wall_s": round(wall, 1), "file": os.path.exists(out),
         "collision_time": spec.get("collisionTime", 1e-4), "dt_fraction": spec.get("dtFraction", 50)}
    err = [l for l in p.stderr.splitlines() if "demd run:" in l]
    r["message"] = err[-1].split("demd run: ", 1)[1] if err else ""
    if r["file"]:
        with h5py.File(out) as h:
            s = h["summary"].attrs
            r["max_overlap_ratio"] = float(s["max_overlap_ratio"])
            r["kinetic_energy_j"] = float(s["kinetic_energy_J"])
            r["max_kinetic_energy_j"] = float(s["max_kinetic_energy_J"])
            r["max_centre_radius_m"] = float(s["max_centre_radius_m"])
            r["e_mean"] = float(s["numerical_restitution"])
            r["e_max"] = float(s["numerical_restitution_max"])
            r["particles"] = int(s["particle_count"])
            r["wall_particles"] = int(s["wall_particle_count"])
            # Observables not asked for are NaN by design (docs/hdf5_layout.md): check the run's own.
            r["finite"] = all(math.isfinite(r[k]) for k in ("max_overlap_ratio", "kinetic_energy_j"))
        os.remove(out)
    return r


def limit_specs():
    base = {"fill": 0.3, "rpm": 15, "d": 0.004, "settleTime": 0.5, "warmupRevolutions": 0.1,
            "sampleRevolutions": 0.05, "threads": 1,
            "outputs": {"meanFields": False, "finalParticles": False, "recirculation": False}}
    runs = []
    for scene, rough in (("smooth", 0.0), ("rough2", 0.002)):
        for dtf in (50, 20, 10, 5, 4, 3, 2, 1.5, 1.2):
            runs.append((f"{scene}_tc1e-4_dt{dtf}", dict(base, roughness=rough, dtFraction=dtf)))
        for dtf in (50, 10):
            for tc in (3e-4, 1e-3, 2e-3, 5e-3, 1e-2):
                if dtf == 10 and tc < 1e-3:
                    continue
                runs.append((f"{scene}_tc{tc:g}_dt{dtf}",
                             dict(base, roughness=rough, collisionTime=tc, dtFraction=dtf)))
    return runs


def end_specs():
    base = {"fill": 0.3, "rpm": 15, "d": 0.004, "roughness": 0.0, "settleTime": 1.0,
            "warmupRevolutions": 0.0, "threads": 1,
            "outputs": {"meanFields": False, "finalParticles": False, "recirculation": False}}
    ends = [("fill", 0.05), ("fill", 0.7), ("rpm", 0.5), ("rpm", 60), ("d", 0.0005), ("d", 0.008),
            ("roughness", 0.00025), ("roughness", 0.006)]
    runs = []
    for key, val in ends:
        s = dict(base)
        s[key] = val
        s["sampleRevolutions"] = 0.2 * s["rpm"] / 60.0  # 0.2 s of rotation
        runs.append((f"end_{key}_{val:g}", s))
    return runs


def table(rows, title):
    """A run that finished is judged against the resolved run of its scene (tc = 1e-4 s, tc/50):
    a mean kinetic energy more than twice as high is a result that looks valid and is not."""
    print(f"\n{title}\n")
    print("| run | collision time (s) | dt fraction | outcome | largest overlap / d | e (mean, worst "
          "phase) | KE / resolved run | wall (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    resolved = {r["name"].split("_")[0]: r.get("kinetic_energy_j") for r in rows
                if r["rc"] == 0 and r["name"].endswith("_tc1e-4_dt50")}
    for r in rows:
        ke_ratio = float("nan")
        ref = resolved.get(r["name"].split("_")[0])
        if r["rc"] == 0 and ref:
            ke_ratio = r["kinetic_energy_j"] / ref
        if r["rc"] == 0:
            outcome = "ran" + ("" if r.get("finite", True) else ", NON-FINITE SUMMARY")
            if ke_ratio > 2.0:
                outcome += ", UNSTABLE BUT NOT STOPPED (energy)"
        elif r["rc"] == 1:
            outcome = "stopped by a guard" + ("" if not r["file"] else ", BUT A FILE WAS LEFT")
            outcome += ": " + r["message"][:160]
        else:
            outcome = "refused: " + r["message"][:200]
        ov = f"{r['max_overlap_ratio']:.4f}" if "max_overlap_ratio" in r else "-"
        e = f"{r['e_mean']:.3f}, {r['e_max']:.3f}" if "e_mean" in r else "-"
        ke = f"{ke_ratio:.2f}" if math.isfinite(ke_ratio) else "-"
        print(f"| {r['name']} | {r['collision_time']:g} | {r['dt_fraction']:g} | {outcome} | {ov} "
              f"| {e} | {ke} | {r['wall_s']} |")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--demd", default=os.path.join(ROOT, "build/server/demd"))
    ap.add_argument("--work", default=os.path.join(ROOT, "build/stability"))
    ap.add_argument("--part", default="all", choices=["limits", "ends", "all"])
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    jobs = []
    if a.part in ("limits", "all"):
        jobs += [(n, s, True) for n, s in limit_specs()]
    if a.part in ("ends", "all"):
        jobs += [(n, s, False) for n, s in end_specs()]
    rows = []
    with cf.ThreadPoolExecutor(2) as pool, open(os.path.join(a.work, "stability.jsonl"), "w") as f:
        # Each row is written as it finishes, so that a sweep cut short keeps what it measured.
        for r in pool.map(lambda j: run_job(a.demd, a.work, *j), jobs):
            rows.append(r)
            f.write(json.dumps(r) + "\n")
            f.flush()
    lim = [r for r in rows if not r["name"].startswith("end_")]
    if lim:
        table(lim, "Stability limits (demd run --unchecked-fidelity)")
    ends = [r for r in rows if r["name"].startswith("end_")]
    if ends:
        table(ends, "Ends of the allowed ranges (normal submission checks)")


if __name__ == "__main__":
    main()
