#!/usr/bin/python3
"""Compares demd result files side by side (what `demctl compare ID... -o DIR` runs on the files it
fetched; also `tumbler_dem.compare`).

  dem_compare.py A.h5 B.h5 ... -o DIR [--json]

Prints the scene (fill, roughness, rpm, d) and every /summary observable of each file, one column
per file, then the figures' paths (with --json: {"results": [one object per file], "figures":
[paths]}), and draws overlays, one colour per file:
  compare_trajectories_top.png   mean trajectories seen from above (x-y)
  compare_topography.png         free surface (solid) and lower boundary (dashed) z(x) at the plane
                                 y nearest 0
  compare_profiles.png           streamwise velocity v_s(x) below the free surface
An overlay is drawn from the files that hold its group. Exit status: 0 on success, 1 when a figure
fails or no file holds any group to draw, 2 when a file cannot be read as a result file.
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 120
FORMAT_VERSION = 2  # as dem_plot.py
SCENE = ("fill", "roughness", "rpm", "d", "tumbler_diameter", "sample_revolutions", "seed")


def plain(v):
    if isinstance(v, bytes):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def label_of(f, path):
    job = plain(f["provenance"].attrs.get("job_id", "")) if "provenance" in f else ""
    return job or os.path.splitext(os.path.basename(path))[0]


def summary_of(f):
    """Scene and scalar observables, in file order: {name: value}."""
    out = {"spec." + k: plain(f["spec"].attrs[k]) for k in SCENE if k in f["spec"].attrs}
    for k, v in f["summary"].attrs.items():
        v = plain(v)
        if isinstance(v, (int, float, str)):
            out[k] = v
    return out


def table(labels, summaries):
    rows = []
    for s in summaries:
        rows += [k for k in s if k not in rows]
    def cell(v):
        if v is None:
            return "-"
        if isinstance(v, float):
            return "%.6g" % v
        return str(v)
    lines = [["observable"] + labels] + [[r] + [cell(s.get(r)) for s in summaries] for r in rows]
    width = [max(len(line[c]) for line in lines) for c in range(len(lines[0]))]
    return "\n".join("  ".join(v.ljust(width[c]) for c, v in enumerate(line)).rstrip()
                     for line in lines) + "\n"


def save(fig, out_dir, name):
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    return path


def trajectories(files, colours, out_dir):
    fig, ax = plt.subplots(figsize=(7, 4))
    for (label, f), c in zip(files, colours):
        g = f["trajectories"]
        for k in range(g["path"].shape[0]):
            p = g["path"][k, :int(g["length"][k])]
            if len(p):
                ax.plot(p[:, 0] * 1e3, p[:, 1] * 1e3, color=c, lw=1, label=label if k == 0 else None)
                ax.plot(p[0, 0] * 1e3, p[0, 1] * 1e3, "o", color=c, ms=3)
    ax.set(xlabel="x (mm, axial)", ylabel="y (mm)", title="Mean trajectories, top view (o start)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save(fig, out_dir, "compare_trajectories_top.png")


def topography(files, colours, out_dir):
    fig, ax = plt.subplots(figsize=(7, 4))
    for (label, f), c in zip(files, colours):
        g = f["topography"]
        planes = [k for k in g if isinstance(g[k], h5py.Group)]
        if not planes:
            continue
        k = min(planes, key=lambda k: abs(float(g[k].attrs["plane_y_m"])))
        p = g[k]
        x = p["x"][...] * 1e3
        ax.plot(x, p["surface_z"][...] * 1e3, "-", color=c,
                label="%s (y = %.0f mm)" % (label, float(p.attrs["plane_y_m"]) * 1e3))
        ax.plot(x, p["lower_z"][...] * 1e3, "--", color=c)
    ax.set(xlabel="x (mm, axial)", ylabel="z (mm)",
           title="Flowing layer: free surface (solid), lower boundary (dashed)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save(fig, out_dir, "compare_topography.png")


def profiles(files, colours, out_dir):
    fig, ax = plt.subplots(figsize=(7, 4))
    for (label, f), c in zip(files, colours):
        s = f["profiles"]["streamwise"]
        ax.plot(s["x"][...] * 1e3, s["streamwise"][...], "o-", ms=3, color=c, label=label)
    ax.set(xlabel="x (mm, axial)", ylabel="v_s (m/s)", title="Streamwise velocity below the surface")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return save(fig, out_dir, "compare_profiles.png")


def has(f, path):
    return path in f


def main(argv):
    parser = argparse.ArgumentParser(prog="demctl compare", description=__doc__.split("\n\n")[0])
    parser.add_argument("results", nargs="+", help="HDF5 result files of demd")
    parser.add_argument("-o", "--output", default=".", help="directory for the PNG files (created)")
    parser.add_argument("--json", action="store_true", help="the table as JSON, one object per file")
    args = parser.parse_args(argv)
    files = []
    try:
        for path in args.results:
            try:
                f = h5py.File(path, "r")
            except OSError as e:
                print("demctl compare: cannot open %s: %s" % (path, e), file=sys.stderr)
                return 2
            files.append((label_of(f, path) if "provenance" in f else path, f))
            if (f.attrs.get("format", "") != "dem.v1.result" or "summary" not in f
                    or f.attrs.get("format_version", 0) != FORMAT_VERSION):
                print("demctl compare: %s is not a demd result file of format_version %d"
                      % (path, FORMAT_VERSION), file=sys.stderr)
                return 2
        labels = [label for label, _ in files]
        summaries = [summary_of(f) for _, f in files]
        os.makedirs(args.output, exist_ok=True)
        colours = plt.cm.tab10(np.arange(len(files)) % 10)
        figures, failed = [], False
        for path, draw in (("trajectories/path", trajectories), ("topography", topography),
                           ("profiles/streamwise", profiles)):
            chosen = [(fc, c) for fc, c in zip(files, colours) if has(fc[1], path)]
            if not chosen:
                continue
            try:
                figures.append(draw([fc for fc, _ in chosen], [c for _, c in chosen], args.output))
            except Exception as e:  # one broken figure does not lose the others
                print("demctl compare: %s: %s: %s" % (path, type(e).__name__, e), file=sys.stderr)
                failed = True
        if args.json:
            print(json.dumps({"results": [dict(file=p, label=lab, **s) for p, lab, s
                                          in zip(args.results, labels, summaries)],
                              "figures": figures}, indent=1))
        else:
            sys.stdout.write(table(labels, summaries))
            for path in figures:
                print(path)
        if not figures:
            print("demctl compare: no file holds trajectories, topography or profiles",
                  file=sys.stderr)
        return 1 if failed or not figures else 0
    finally:
        for _, f in files:
            f.close()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
