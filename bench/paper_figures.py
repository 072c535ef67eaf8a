#!/usr/bin/env python3
"""Issue 18 item 8: our versions of the paper's figures from the paper-2mm campaign's results.

    bench/paper_figures.py OUT_DIR FILE.h5...

One PNG per figure of the paper that the campaign covers, named after the paper's label (shear30,
comparetrajroughsmooth, compareroughtop0-6, roughness5, vzero30p, vzero2050, angle, wall30combine,
wallslip30, meanprofile, comparetraj2050ptop, depth30). Curves are from the lowest seed of each
scene at the fast preset; the scalar plots (roughness5, wallslip30) show every seed's point. Files
of other presets, of other particle sizes than paper-2mm's 2 mm and of a mean-field grid other
than the default (2 d) are ignored here (bench/paper_report.py compares them).
"""
import collections
import json
import math
import os
import subprocess
import sys

import h5py
import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

TOOL = os.environ.get("FIELDS_TOOL", "build/bench/dem_fields_observables")


def load(paths):
    scenes = collections.defaultdict(dict)  # (fill, roughness_mm) -> seed -> path
    for p in paths:
        with h5py.File(p, "r") as f:
            if f["provenance"].attrs["fidelity"] != "FAST":
                continue
            s = f["spec"].attrs
            d = float(s["d"])
            if abs(d - 0.002) > 1e-9 or abs(float(s["outputs.grid_cell"]) - 2 * d) > 1e-9:
                continue
            scenes[(float(s["fill"]), round(1e3 * float(s["roughness"]), 3))][int(s["seed"])] = p
    return scenes


def label(rough):
    return "smooth" if rough == 0 else f"{rough:g} mm"


def first(scene):
    return scene[min(scene)]


def save(fig, out, name):
    path = os.path.join(out, name + ".png")
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    print(path)


def trajectories_top(ax, path, style, name, x0s=None):
    with h5py.File(path, "r") as f:
        t = f["trajectories"]
        for i, n in enumerate(t["length"][:]):
            start = t["start"][i]
            if x0s is not None and not any(abs(start[0] - x) < 1e-6 for x in x0s):
                continue
            p = t["path"][i, :n]
            ax.plot(p[:, 0], p[:, 1], style, lw=1, label=name if i == 0 or x0s else None)
            ax.plot(start[0], start[1], "k*", ms=5)


def fig_pair_top(scenes, fill, out, name):
    smooth, rough = scenes.get((fill, 0.0)), scenes.get((fill, 2.0))
    if not smooth or not rough:
        return
    fig, ax = plt.subplots(figsize=(6, 5))
    trajectories_top(ax, first(smooth), "b-", "smooth")
    trajectories_top(ax, first(rough), "r--", "rough 2 mm")
    ax.set(xlabel="x (m)", ylabel="y (m)", title=f"mean trajectories, top view, {fill:.0%} fill")
    ax.legend()
    save(fig, out, name)


def fig_roughness_top(scenes, out):
    fig, axes = plt.subplots(1, 2, figsize=(10, 5), sharey=True)
    for ax, group in zip(axes, ([0.0, 0.5, 1.0, 2.0], [2.0, 3.0, 4.0, 6.0])):
        for r in group:
            if (0.3, r) in scenes:
                trajectories_top(ax, first(scenes[(0.3, r)]), "-", label(r), x0s=[-0.03])
        ax.set(xlabel="x (m)", title="x0 = -3 cm, 30% fill")
        ax.legend()
    axes[0].set_ylabel("y (m)")
    save(fig, out, "compareroughtop0-6")


def fig_roughness5(scenes, out):
    fig, ax = plt.subplots(figsize=(6, 4))
    for (fill, r), seeds in sorted(scenes.items()):
        if fill != 0.3:
            continue
        for seed, p in seeds.items():
            with h5py.File(p, "r") as f:
                t = f["trajectories"]
                i = int(np.argmin(np.abs(t["start"][:, 0] + 0.03)))
                ax.plot(r, 1e3 * t["displacement"][i], "bo", ms=4)
                ax.plot(r, 1e3 * t["drift"][i], "rs", ms=4)
    ax.plot([], [], "bo", label="displacement")
    ax.plot([], [], "rs", label="drift")
    ax.set(xlabel="wall roughness d_w (mm; 0 = smooth)", ylabel="mm",
           title="x0 = -3 cm, 2 mm above the wall, 30% fill (every seed)")
    ax.legend()
    save(fig, out, "roughness5")


def fig_band(scenes, out):
    rows = sorted(r for (fill, r) in scenes if fill == 0.3)
    others = [(f, r) for (f, r) in sorted(scenes) if f != 0.3 and r in (0.0, 2.0)]
    panels = [(0.3, r) for r in rows] + others
    if not panels:
        return
    cols = 3
    fig, axes = plt.subplots(math.ceil(len(panels) / cols), cols, figsize=(12, 3.2 *
                             math.ceil(len(panels) / cols)), squeeze=False)
    for ax, key in zip(axes.flat, panels):
        with h5py.File(first(scenes[key]), "r") as f:
            b = f["band"]
            x, z = b["x"][:], b["z"][:]
            c = b["compacity"][:]
            ax.contour(x, z, c, levels=[0.2, 0.3, 0.4], colors=["C0", "C1", "C3"])
            # Up to the axis, or above it as far as the band goes (a 50% bed's reaches past it).
            rows = np.flatnonzero(np.nanmax(np.nan_to_num(c), axis=1) >= 0.2)
            top = max(0.0, float(z[rows.max()]) + 0.005) if rows.size else 0.0
            ax.axvline(b.attrs["x_min"], ls="--", c="k", lw=0.8)
            ax.axvline(b.attrs["x_max"], ls="--", c="k", lw=0.8)
            n = b.attrs["circulations"]
            # NaN: no recirculation measured (the 20% smooth bed rolls on its wall), so the
            # snapshot is the last one, a time after the tagging rather than circulations.
            shown = (f"after {n:g} circulations" if math.isfinite(n) else
                     f"{b.attrs['time_s'] - b.attrs['tag_time_s']:.1f} s on, no circulation")
        ax.add_patch(plt.Circle((0, 0), 0.07, fill=False, ls=":", lw=0.8))
        ax.set(xlim=(-0.07, 0.0), ylim=(-0.07, top), aspect="equal",
               title=f"{key[0]:.0%} fill, {label(key[1])}, {shown}")
        ax.title.set_fontsize(9)
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    save(fig, out, "shear30")


def fig_topography(scenes, fill, planes, out, name):
    keys = [(fill, r) for r in (0.0, 1.0, 2.0, 4.0) if (fill, r) in scenes]
    if not keys:
        return
    fig, axes = plt.subplots(1, len(planes), figsize=(5 * len(planes), 4), squeeze=False)
    for ax, plane in zip(axes[0], planes):
        for i, key in enumerate(keys):
            with h5py.File(first(scenes[key]), "r") as f:
                g = f["topography"][plane]
                x = g["x"][:]
                ax.plot(x, g["surface_z"][:], f"C{i}-", label=label(key[1]))
                ax.plot(x, g["lower_z"][:], f"C{i}--")
                y = g.attrs["plane_y_m"]
        xs = np.linspace(-0.07, 0.07, 200)
        inside = 0.07 ** 2 - y ** 2 - xs ** 2
        ax.plot(xs, np.where(inside >= 0, -np.sqrt(np.abs(inside)), np.nan), "k:", lw=0.8)
        ax.set(xlabel="x (m)", ylabel="z (m)", title=f"y = {y:g} m, {fill:.0%} fill")
        ax.legend(fontsize=7)
    save(fig, out, name)


def fig_angle(scenes, out):
    fig, ax = plt.subplots(figsize=(6, 4))
    for i, (fill, r) in enumerate(sorted(k for k in scenes if k[1] in (0.0, 1.0, 2.0, 4.0))):
        with h5py.File(first(scenes[(fill, r)]), "r") as f:
            g = f["profiles/free_surface_equator"]
            ax.plot(g["y"][:], g["z"][:], ["-", "--", "-.", ":"][[0.0, 1.0, 2.0, 4.0].index(r)],
                    color={0.2: "C0", 0.3: "C1", 0.5: "C2"}.get(fill, "k"),
                    label=f"{fill:.0%}, {label(r)}")
    ax.set(xlabel="y (m)", ylabel="z (m)", title="free surface at the equator x = 0")
    ax.legend(fontsize=7)
    save(fig, out, "angle")


def fig_wall_profiles(scenes, out):
    keys = [(0.3, r) for r in sorted(r for (f, r) in scenes if f == 0.3)]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for ax, line in zip(axes, "abc"):
        for key in keys:
            with h5py.File(first(scenes[key]), "r") as f:
                g = f[f"profiles/wall_{line}"]
                ax.plot(1e3 * g["distance"][:], g["velocity"][:], "-o", ms=3, label=label(key[1]))
        ax.set(xlabel="distance from the wall (mm)", ylabel="v_f (m/s)", title=f"line {line}, 30%")
        ax.legend(fontsize=7)
    save(fig, out, "wall30combine")


def fig_slip(scenes, out):
    fig, ax = plt.subplots(figsize=(6, 4))
    for (fill, r), seeds in sorted(scenes.items()):
        if fill != 0.3:
            continue
        for p in seeds.values():
            with h5py.File(p, "r") as f:
                a = f["profiles/wall_c"].attrs
                ax.plot(r, a["slip_extrapolated_m_s"], "bo", ms=4)
                ax.plot(r, a["slip_particles_m_s"], "rs", ms=4)
    ax.plot([], [], "bo", label="extrapolated profile")
    ax.plot([], [], "rs", label="particles within 1.5 radii")
    ax.set(xlabel="wall roughness d_w (mm; 0 = smooth)", ylabel="slip velocity at line c (m/s)",
           title="30% fill (every seed)")
    ax.legend()
    save(fig, out, "wallslip30")


def fig_streamwise(scenes, out):
    fig, ax = plt.subplots(figsize=(6, 4))
    for r in (0.0, 1.0, 2.0, 4.0):
        if (0.3, r) in scenes:
            with h5py.File(first(scenes[(0.3, r)]), "r") as f:
                g = f["profiles/streamwise"]
                ax.plot(g["x"][:], g["streamwise"][:], "-o", ms=3, label=label(r))
    ax.set(xlabel="x (m)", ylabel="streamwise velocity (m/s)",
           title="y = 0, 2 mm below the surface, 30% fill")
    ax.legend()
    save(fig, out, "meanprofile")


def fig_depth(scenes, out):
    keys = [k for k in ((0.3, 0.0), (0.3, 2.0), (0.3, 4.0)) if k in scenes]
    if not keys:
        return
    # Only the 2 mm paths are stored; the other heights are integrated through the stored mean
    # fields by core/analysis (dem_fields_observables --depth), and this figure shows their
    # displacement and drift against the seed's height rather than the paths.
    fig, ax = plt.subplots(figsize=(6, 4))
    heights = "0.002,0.006,0.01,0.014,0.018"
    for i, key in enumerate(keys):
        rows = json.loads(subprocess.run([TOOL, first(scenes[key]), "--depth", "-0.03", heights],
                                         check=True, capture_output=True, text=True).stdout)
        d = rows["depth_trajectories"]
        h = [1e3 * r["height_m"] for r in d]
        ax.plot(h, [1e3 * (r["drift_m"] or math.nan) for r in d], f"C{i}-o", label=f"drift, {label(key[1])}")
        ax.plot(h, [1e3 * (r["displacement_m"] or math.nan) for r in d], f"C{i}--s", ms=3,
                label=f"displacement, {label(key[1])}")
    ax.axhline(0, c="k", lw=0.5)
    ax.set(xlabel="seed height above the wall (mm)", ylabel="mm (poleward > 0)",
           title="x0 = -3 cm, 30% fill")
    ax.legend(fontsize=7)
    save(fig, out, "depth30")


def main():
    out, paths = sys.argv[1], sys.argv[2:]
    os.makedirs(out, exist_ok=True)
    scenes = load(paths)
    fig_pair_top(scenes, 0.3, out, "comparetrajroughsmooth")
    for fill in (0.2, 0.5):
        fig_pair_top(scenes, fill, out, f"comparetraj2050ptop_{int(100 * fill)}")
    fig_roughness_top(scenes, out)
    fig_roughness5(scenes, out)
    fig_band(scenes, out)
    fig_topography(scenes, 0.3, ["y_0.035", "y_0", "y_-0.035"], out, "vzero30p")
    fig_topography(scenes, 0.2, ["y_-0.035"], out, "vzero2050_20")
    fig_topography(scenes, 0.5, ["y_-0.035"], out, "vzero2050_50")
    fig_angle(scenes, out)
    fig_wall_profiles(scenes, out)
    fig_slip(scenes, out)
    fig_streamwise(scenes, out)
    fig_depth(scenes, out)


if __name__ == "__main__":
    main()
