#!/usr/bin/python3
"""Mean trajectories near a smooth and a rough wall: the paper's comparison, from two demd jobs.

    smooth_vs_rough.py [ADDRESS] [--d 0.004] [--roughness D] [--revolutions 1] [-o DIR]

Submits two jobs of the same scene (30% fill, 15 rpm, particles of diameter d), one with a smooth
wall and one with a wall of fixed particles of diameter `roughness` (default d), waits for both,
fetches their results into DIR and draws DIR/smooth_vs_rough.png: the mean trajectories seeded 2 mm
above the wall below the axis, seen from above (x-y; gravity is -z) and along the rotation axis
(y-z), smooth in blue and rough in red. It prints each seed's axial drift after one circulation.
The defaults (FAST fidelity, half a revolution of warm-up, one of sampling) run in a few minutes on
two cores; the paper's figure needs longer windows and smaller particles.

Needs tumbler_dem (clients/python), xarray and matplotlib (Debian: python3-xarray,
python3-matplotlib). From a build tree: PYTHONPATH=build/clients/python/lib.
"""
import argparse
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tumbler_dem  # noqa: E402

WALLS = (("smooth", "tab:blue"), ("rough", "tab:red"))


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("address", nargs="?", default="127.0.0.1:50051", help="demd host:port")
    p.add_argument("--d", type=float, default=0.004, help="particle diameter, m (default 0.004)")
    p.add_argument("--roughness", type=float, default=None,
                   help="diameter of the rough wall's particles, m (default: d)")
    p.add_argument("--revolutions", type=float, default=1.0,
                   help="revolutions of the sampling window (default 1)")
    p.add_argument("--warmup", type=float, default=0.5, help="warm-up revolutions (default 0.5)")
    p.add_argument("--fill", type=float, default=0.3, help="fill fraction (default 0.3)")
    p.add_argument("--rpm", type=float, default=15, help="rotation speed, rpm (default 15)")
    p.add_argument("--fidelity", default="FAST", help="REFERENCE, BALANCED or FAST (default)")
    p.add_argument("-o", "--out", type=Path, default=Path("."), help="output folder (default .)")
    return p.parse_args(argv)


def wait_with_progress(jobs):
    """Waits for every job, printing each one's revolutions about every 10 s."""
    last = 0.0
    while not all(job.done for job in jobs):
        time.sleep(2)
        for job in jobs:
            job.refresh()
        if time.monotonic() - last >= 10:
            last = time.monotonic()
            print("  " + ", ".join(f"{job.id} {job.state.name.lower()} "
                                   f"{job.progress.revolutions:.2f} rev" for job in jobs),
                  flush=True)


def draw(results, radius, path):
    fig, (top, side) = plt.subplots(1, 2, figsize=(12, 5.2),
                                    gridspec_kw={"width_ratios": [1.6, 1]})
    for (wall, colour), result in zip(WALLS, results):
        for k, t in enumerate(result.trajectories):
            label = wall if k == 0 else None
            top.plot(t.x * 1e3, t.y * 1e3, color=colour, lw=1, label=label)
            top.plot(t.x[0] * 1e3, t.y[0] * 1e3, "o", color=colour, ms=3)
            side.plot(t.y * 1e3, t.z * 1e3, color=colour, lw=1, label=label)
    circle = np.linspace(0, 2 * np.pi, 361)
    side.plot(radius * 1e3 * np.cos(circle), radius * 1e3 * np.sin(circle), color="0.6", lw=0.8)
    top.set(xlabel="x (mm, axial)", ylabel="y (mm)", xlim=(-radius * 1e3, radius * 0.25e3),
            title="Mean trajectories, top view (o start)")
    side.set(xlabel="y (mm)", ylabel="z (mm)", title="Side view, along the axis")
    side.set_aspect("equal")
    for ax in (top, side):
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def main(argv):
    args = parse_args(argv)
    roughness = args.roughness if args.roughness is not None else args.d
    args.out.mkdir(parents=True, exist_ok=True)
    scene = dict(fill=args.fill, rpm=args.rpm, d=args.d, fidelity=args.fidelity,
                 warmup_revolutions=args.warmup, sample_revolutions=args.revolutions,
                 outputs=dict(band=False))
    with tumbler_dem.Client(args.address) as client:
        jobs = [client.submit(**scene, roughness=0.0, name="smooth_vs_rough smooth"),
                client.submit(**scene, roughness=roughness, name="smooth_vs_rough rough")]
        for (wall, _), job in zip(WALLS, jobs):
            print(f"{wall}: {job.id}, {job.particle_count} particles, "
                  f"{job.wall_particle_count} wall particles", flush=True)
        wait_with_progress(jobs)
        failed = [job for job in jobs if job.state is not tumbler_dem.JobState.SUCCEEDED]
        if failed:
            for job in failed:
                print(f"{job.id} {job.state.name}: {job.message}", file=sys.stderr)
            return 1
        results = [tumbler_dem.open_result(job.fetch(args.out / f"{wall}.h5"))
                   for (wall, _), job in zip(WALLS, jobs)]
    radius = results[0].spec["tumbler_diameter"] / 2
    for (wall, _), result in zip(WALLS, results):
        drifts = ", ".join(f"x0 {t.attrs['start'][0] * 1e3:+.0f} mm: "
                           + (f"{t.attrs['drift_m'] * 1e3:+.2f}" if t.attrs["end"] == "circulated"
                              else t.attrs["end"])
                           for t in result.trajectories)
        print(f"{wall} drift (mm): {drifts}")
    figure = args.out / "smooth_vs_rough.png"
    draw(results, radius, figure)
    print(figure)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
