#!/usr/bin/python3
"""Draws the paper's figures from a demd result file (docs/hdf5_layout.md) as PNG files.

  dem_plot.py RESULT.h5 -o DIR        (what `demctl plot RESULT.h5 -o DIR` runs)

Writes, for what the file holds (a job that did not ask for an observable gets no figure of it):
  trajectories_top.png    mean trajectories seen from above (x-y), start and end marked
  trajectories_side.png   the same seen along the axis (y-z), in the tumbler's circle
  topography.png          flowing-layer free surface and lower boundary z(x) at each plane y
  profiles.png            streamwise velocity versus x at y = 0, and the near-wall profiles a, b, c
                          with both slip estimates
  compacity_x0.png        compacity in the equatorial plane x = 0 with the 0.2-0.4 iso-contours, the
                          mean velocity in that plane and the fitted free surface
  band.png                the tagged band in the x-z plane (cut at y = 0): iso-compacity 0.2, 0.3,
                          0.4 after the circulations reached (solid) and at the start (dashed)
Prints the path of each file written. Exit status: 0 on success, 1 when there is nothing to plot or
a figure fails, 2 when RESULT.h5 cannot be read as a result file. Needs Python 3 with matplotlib,
h5py and numpy (Debian: python3-matplotlib python3-h5py, see scripts/install-deps).
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 120
FORMAT_VERSION = 2  # the result files this script reads (docs/hdf5_layout.md)


def tumbler_radius(f):
    return float(f["spec"].attrs["tumbler_diameter"]) / 2.0


def attr(obj, name, default=float("nan")):
    return obj.attrs.get(name, default)


def circle(ax, r, **kw):
    t = np.linspace(0, 2 * np.pi, 361)
    ax.plot(r * np.cos(t), r * np.sin(t), color="0.6", lw=0.8, **kw)


def mm(v):
    return v * 1e3


def save(fig, out_dir, name):
    path = os.path.join(out_dir, name)
    fig.savefig(path, dpi=DPI, bbox_inches="tight")
    plt.close(fig)
    print(path)
    return path


def trajectories(f, out_dir, r):
    g = f["trajectories"]  # one row per seed, in seed order; paths padded with NaN
    count = g["path"].shape[0] if "path" in g else 0
    if not count:
        return []
    top, ax_top = plt.subplots(figsize=(7, 4))
    side, ax_side = plt.subplots(figsize=(5.5, 5.5))
    colours = plt.cm.viridis(np.linspace(0, 0.9, count))
    for k, c in zip(range(count), colours):
        p = g["path"][k, :int(g["length"][k])]
        if not len(p):
            continue
        start = g["start"][k]
        drift, period = float(g["drift"][k]), float(g["circulation_time"][k])
        label = "x0 = %.0f mm, drift %s mm, T %s s" % (
            mm(start[0]),
            "%.2f" % mm(drift) if np.isfinite(drift) else "n/a",
            "%.2f" % period if np.isfinite(period) else "n/a")
        ax_top.plot(mm(p[:, 0]), mm(p[:, 1]), color=c, lw=1, label=label)
        ax_top.plot(mm(p[0, 0]), mm(p[0, 1]), "o", color=c, ms=4)
        ax_top.plot(mm(p[-1, 0]), mm(p[-1, 1]), "x", color=c, ms=5)
        ax_side.plot(mm(p[:, 1]), mm(p[:, 2]), color=c, lw=1, label="x0 = %.0f mm" % mm(start[0]))
        ax_side.plot(mm(p[0, 1]), mm(p[0, 2]), "o", color=c, ms=4)
    ax_top.set_xlabel("x (mm, axial)")
    ax_top.set_ylabel("y (mm)")
    ax_top.set_xlim(-mm(r), mm(r))
    ax_top.set_title("Mean trajectories, top view (o start, x end)")
    ax_top.legend(fontsize=7, loc="best")
    ax_top.grid(alpha=0.3)
    circle(ax_side, mm(r))
    ax_side.set_aspect("equal")
    ax_side.set_xlabel("y (mm)")
    ax_side.set_ylabel("z (mm)")
    ax_side.set_title("Mean trajectories, side view")
    ax_side.legend(fontsize=7, loc="upper right")
    return [save(top, out_dir, "trajectories_top.png"), save(side, out_dir, "trajectories_side.png")]


def topography(f, out_dir, r):
    g = f["topography"]
    planes = sorted((k for k in g if isinstance(g[k], h5py.Group)),
                    key=lambda k: -float(g[k].attrs["plane_y_m"]))
    if not planes:
        return []
    fig, ax = plt.subplots(figsize=(7, 4))
    colours = plt.cm.plasma(np.linspace(0, 0.8, len(planes)))
    for k, c in zip(planes, colours):
        p = g[k]
        y = float(p.attrs["plane_y_m"])
        x = mm(p["x"][...])
        ax.plot(x, mm(p["surface_z"][...]), "-", color=c, label="y = %+.0f mm: free surface" % mm(y))
        ax.plot(x, mm(p["lower_z"][...]), "--", color=c, label="y = %+.0f mm: lower boundary" % mm(y))
    ax.set_xlim(-mm(r), mm(r))
    ax.set_xlabel("x (mm, axial)")
    ax.set_ylabel("z (mm)")
    ax.set_title("Flowing-layer topography (centre thickness %s mm)" % (
        "%.1f" % mm(attr(g, "centre_thickness_m")) if np.isfinite(attr(g, "centre_thickness_m")) else "n/a"))
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return [save(fig, out_dir, "topography.png")]


def profiles(f, out_dir, r):
    g = f["profiles"]
    walls = [k for k in ("wall_a", "wall_b", "wall_c") if k in g]
    fig, axes = plt.subplots(1, 2 if walls else 1, figsize=(11 if walls else 6, 4), squeeze=False)
    ax = axes[0][0]
    if "streamwise" in g:
        s = g["streamwise"]
        ax.plot(mm(s["x"][...]), s["streamwise"][...], "o-", ms=3)
        ax.set_title("Streamwise velocity at y = %.0f mm, %.0f mm below the surface" % (
            mm(attr(s, "plane_y_m")), mm(attr(s, "depth_m"))), fontsize=9)
    ax.set_xlim(-mm(r), mm(r))
    ax.set_xlabel("x (mm, axial)")
    ax.set_ylabel("v_s (m/s)")
    ax.grid(alpha=0.3)
    if walls:
        ax = axes[0][1]
        for k, c in zip(walls, ("tab:blue", "tab:green", "tab:red")):
            w = g[k]
            xw = w["distance"][...]
            v = w["velocity"][...]
            ax.plot(mm(xw), v, "o-", color=c, ms=3, label="line %s" % k[-1])
            slip, shear = attr(w, "slip_extrapolated_m_s"), attr(w, "shear_1_s")
            if np.isfinite(slip) and np.isfinite(shear):
                fit_x = np.array([0.0, np.nanmax(np.where(np.isfinite(v), xw, np.nan)) / 3.0])
                ax.plot(mm(fit_x), slip + shear * fit_x, ":", color=c)
                ax.plot(0, slip, "s", color=c, ms=5)
            sp = attr(w, "slip_particles_m_s")
            if np.isfinite(sp):
                ax.plot(0, sp, "*", color=c, ms=9)
        ax.set_xlabel("distance from the wall x_w (mm)")
        ax.set_ylabel("v_f (m/s)")
        ax.set_title("Near-wall profiles (square: extrapolated slip, star: particles)", fontsize=9)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    return [save(fig, out_dir, "profiles.png")]


def compacity_slice(f, out_dir, r):
    g = f["fields"]
    x, y, z = g["x"][...], g["y"][...], g["z"][...]
    ix = int(np.argmin(np.abs(x)))
    comp = g["compacity"][:, :, ix].astype(float)  # (nz, ny)
    valid = g["valid"][:, :, ix] != 0
    samples = g["samples"][:, :, ix]
    vel = g["velocity"][:, :, ix, :]
    comp[~valid] = np.nan
    h = float(g.attrs["spacing"])
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    extent = [mm(y[0] - h / 2), mm(y[-1] + h / 2), mm(z[0] - h / 2), mm(z[-1] + h / 2)]
    im = ax.imshow(comp, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=0.65)
    fig.colorbar(im, ax=ax, label="compacity")
    yy, zz = np.meshgrid(mm(y), mm(z))
    if np.any(np.isfinite(comp)) and np.nanmax(comp) >= 0.2:
        cs = ax.contour(yy, zz, comp, levels=[0.2, 0.3, 0.4], colors=["tab:blue", "tab:red", "tab:green"],
                        linewidths=0.8)
        ax.clabel(cs, fontsize=7)
    moving = samples > 0
    if np.any(moving):
        ax.quiver(yy[moving], zz[moving], vel[..., 1][moving], vel[..., 2][moving], color="tab:orange",
                  scale_units="xy", angles="xy", width=0.003)
    if "profiles" in f and "free_surface_equator" in f["profiles"]:
        e = f["profiles"]["free_surface_equator"]
        beta, z0 = attr(e, "angle_deg"), attr(e, "z0_m")
        if np.isfinite(beta) and np.isfinite(z0):
            ys = np.linspace(-0.6 * r, 0.6 * r, 2)
            ax.plot(mm(ys), mm(z0 + np.tan(np.radians(beta)) * ys), "r--", lw=1,
                    label="fit: beta = %.1f deg" % beta)
            ax.legend(fontsize=8, loc="upper left")
    circle(ax, mm(r))
    ax.set_aspect("equal")
    ax.set_xlabel("y (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title("Compacity and mean velocity at x = %.0f mm" % mm(x[ix]))
    return [save(fig, out_dir, "compacity_x0.png")]


def band(f, out_dir, r):
    g = f["band"]
    x, z = g["x"][...], g["z"][...]
    final = g["compacity"][...].astype(float)  # (nz, nx)
    initial = g["initial_compacity"][...].astype(float)
    h = float(attr(g, "spacing"))
    levels = [0.2, 0.3, 0.4]
    colours = ["tab:blue", "tab:red", "tab:green"]
    fig, ax = plt.subplots(figsize=(7, 5.5))
    extent = [mm(x[0] - h / 2), mm(x[-1] + h / 2), mm(z[0] - h / 2), mm(z[-1] + h / 2)]
    im = ax.imshow(final, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=0.65)
    fig.colorbar(im, ax=ax, label="compacity of the tagged particles")
    xx, zz = np.meshgrid(mm(x), mm(z))
    # contour() warns and draws nothing when no level is crossed (a band too thin for the grid).
    for field, style in ((final, "solid"), (initial, "dashed")):
        if np.nanmax(field) >= levels[0]:
            cs = ax.contour(xx, zz, field, levels=levels, colors=colours, linewidths=1.0,
                            linestyles=style)
            if style == "solid":
                ax.clabel(cs, fontsize=7)
    for xb in (attr(g, "x_min"), attr(g, "x_max")):
        ax.axvline(mm(xb), color="0.3", ls="--", lw=0.8)
    if "profiles" in f and "free_surface_equator" in f["profiles"]:
        z0 = attr(f["profiles"]["free_surface_equator"], "z0_m")
        if np.isfinite(z0):  # the free surface at y = 0, the height of the cut face's top
            ax.axhline(mm(z0), color="0.5", ls=":", lw=0.8)
    circle(ax, mm(r))
    ax.plot([], [], color="k", ls="solid", label="t = %.2f s" % attr(g, "time_s"))
    ax.plot([], [], color="k", ls="dashed", label="t = %.2f s (start)" % attr(g, "initial_time_s"))
    ax.legend(fontsize=8, loc="upper right")
    ax.set_xlim(-mm(r), mm(r))
    ax.set_ylim(-mm(r), mm(r))
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm, axial)")
    ax.set_ylabel("z (mm)")
    n, t = attr(g, "circulations"), attr(g, "circulation_time_s")
    if np.isfinite(n):
        reached = "after %s circulations (T = %.2f s)" % (
            "%d" % round(n) if float(n).is_integer() else "%.2f" % n, t)
    else:
        reached = "circulations unknown (no recirculation time)"
    ax.set_title("Band %.0f to %.0f mm, |y| <= %.1f mm, %s" % (
        mm(attr(g, "x_min")), mm(attr(g, "x_max")), mm(attr(g, "slab_half_width_m")), reached),
        fontsize=9)
    return [save(fig, out_dir, "band.png")]


def main(argv):
    parser = argparse.ArgumentParser(prog="demctl plot", description=__doc__.split("\n\n")[0])
    parser.add_argument("result", help="HDF5 result file of demd")
    parser.add_argument("-o", "--output", default=".", help="directory for the PNG files (created)")
    args = parser.parse_args(argv)
    try:
        f = h5py.File(args.result, "r")
    except OSError as e:
        print("demctl plot: cannot open %s: %s" % (args.result, e), file=sys.stderr)
        return 2
    with f:
        if f.attrs.get("format", "") != "dem.v1.result" or "spec" not in f:
            print("demctl plot: %s is not a demd result file" % args.result, file=sys.stderr)
            return 2
        version = f.attrs.get("format_version", 0)
        if version != FORMAT_VERSION:
            print("demctl plot: %s has format_version %s; this demctl reads %d (fetch it again "
                  "from a demd of the same version, or plot it with that demctl)"
                  % (args.result, version, FORMAT_VERSION), file=sys.stderr)
            return 2
        os.makedirs(args.output, exist_ok=True)
        r = tumbler_radius(f)
        written = []
        failed = False
        for group, draw in (("trajectories", trajectories), ("topography", topography),
                            ("profiles", profiles), ("fields", compacity_slice), ("band", band)):
            if group not in f:
                continue
            try:
                written += draw(f, args.output, r)
            except Exception as e:  # one broken figure does not lose the others
                print("demctl plot: %s: %s: %s" % (group, type(e).__name__, e), file=sys.stderr)
                failed = True
        if not written:
            print("demctl plot: nothing to plot in %s (no /fields, /trajectories, /topography, "
                  "/profiles, /band)"
                  % args.result, file=sys.stderr)
            return 1
        return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
