#!/usr/bin/env python3
"""Issue 18 items 5-8: the observables of the paper-2mm campaign, read from the results' HDF5 files.

    bench/paper_report.py [--tool build/bench/dem_fields_observables] [--json OUT]
                          [--rows DIR] [--save-rows DIR] [--into FILE.md] [FILE.h5...]

Prints markdown tables (docs/paper.md quotes them): one row per job, the seed mean and spread of each
scene run at several seeds (the noise floor), the trajectories against x0, the depth dependence at
x0 = -3 cm (through dem_fields_observables --depth, core/analysis's own integrator), the flowing
layer at the wall per plane, and the band deformation. Every number is read from a file or computed
here from its arrays; nothing is typed in.

A result file holds megabytes; the row this script reads from it (every number below) holds a few
kilobytes. --save-rows DIR writes one row per job to DIR/<preset>-d<d>-f<fill>-r<roughness>-s<seed>.json
and --rows DIR reads such rows back, so that seeds run in different sessions, on machines that keep
nothing but the repository (bench/paper/rows/ is committed), still make one noise floor. A result
file wins over a saved row of the same scene and seed. --into FILE.md also writes the tables
between the lines `<!-- paper_report begin -->` and `<!-- paper_report end -->` of FILE.md
(docs/paper.md), a level below its sections.

The band deformation has no number in the paper (it shows iso-compacity contours); ours are
  shift  = poleward motion of the band's compacity-weighted mean x, final minus initial (m);
  widen  = growth of its compacity-weighted standard deviation in x (m);
  shear  = poleward x of the band's upper half minus its lower half (split at the weighted median z),
           final minus initial (m): the tilt that the contours of shear30 show;
  bow    = poleward x of the band's middle third (by weighted z) minus the mean of its upper and
           lower thirds, final minus initial (m): negative for a crescent whose ends run ahead of
           its middle, which the tilt, a difference of halves, cannot see.
"""
import argparse
import collections
import contextlib
import io
import json
import math
import os
import statistics
import subprocess
import warnings

import h5py
import numpy as np

DEPTH_X0 = -0.03
DEPTH_HEIGHTS = [0.002, 0.006, 0.010, 0.014, 0.018]  # the paper's figure depth30


def attr(group, name, default=math.nan):
    v = group.attrs.get(name, default)
    return v.item() if hasattr(v, "item") and np.ndim(v) == 0 else v


def band_metrics(f):
    """shift, widen, shear, bow of /band (definitions in the module docstring); NaN when absent."""
    if "band" not in f:
        return dict(shift=math.nan, widen=math.nan, shear=math.nan, bow=math.nan,
                    circulations=math.nan)
    b = f["band"]
    x, z = b["x"][:], b["z"][:]
    sign = -1.0 if attr(b, "x_min") < 0 else 1.0  # poleward positive

    def moments(c):
        c = np.nan_to_num(np.asarray(c, dtype=float))
        w = c.sum()
        xm = (c.sum(axis=0) * x).sum() / w
        sd = math.sqrt((c.sum(axis=0) * (x - xm) ** 2).sum() / w)
        wz = np.cumsum(c.sum(axis=1)) / w  # rows are z

        def mean_x(rows):  # weighted mean x of the rows where `rows` holds
            part = c[rows]
            return (part.sum(axis=0) * x).sum() / part.sum()

        zmed = z[np.searchsorted(wz, 0.5)]
        z1, z2 = z[np.searchsorted(wz, 1 / 3)], z[np.searchsorted(wz, 2 / 3)]
        tilt = mean_x(z > zmed) - mean_x(z <= zmed)
        bow = mean_x((z > z1) & (z <= z2)) - 0.5 * (mean_x(z > z2) + mean_x(z <= z1))
        return xm, sd, tilt, bow

    m0, s0, t0, b0 = moments(b["initial_compacity"][:])
    m1, s1, t1, b1 = moments(b["compacity"][:])
    return dict(shift=sign * (m1 - m0), widen=s1 - s0, shear=sign * (t1 - t0),
                bow=sign * (b1 - b0), circulations=attr(b, "circulations"))


PATH_POINTS = 120  # a saved path's points: enough for a closest-point distance of 0.1 mm


def subsample(path):
    """PATH_POINTS points of a (points, 3) path, evenly spaced by index, the end kept."""
    idx = np.unique(np.linspace(0, len(path) - 1, PATH_POINTS).round().astype(int))
    return np.asarray(path)[idx]


def path_distance(a, b, axes):
    """Mean closest-point distance between two paths in the plane of `axes` (both directions
    averaged): how far apart they look in that view, whatever the speed along them."""
    a, b = np.asarray(a)[:, axes], np.asarray(b)[:, axes]
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return 0.5 * (d.min(axis=1).mean() + d.min(axis=0).mean())


def wall_thickness(f, plane):
    """Flowing-layer thickness (surface - lower boundary) in the two outermost columns of the plane
    where both are defined, mean of both sides (x < 0 and x > 0), and at the plane's centre."""
    g = f["topography"][plane]
    x, s, l = g["x"][:], g["surface_z"][:], g["lower_z"][:]
    ok = np.isfinite(s) & np.isfinite(l)
    if ok.sum() < 3:
        return math.nan, math.nan
    idx = np.flatnonzero(ok)
    wall = 0.5 * ((s - l)[idx[0]] + (s - l)[idx[-1]])
    centre = (s - l)[np.argmin(np.abs(x))]
    return wall, centre


def streamwise_wall_centre(f):
    g = f["profiles/streamwise"]
    x, v = g["x"][:], g["streamwise"][:]
    idx = np.flatnonzero(np.isfinite(v))
    if idx.size < 3:
        return math.nan, math.nan
    return 0.5 * (v[idx[0]] + v[idx[-1]]), v[np.argmin(np.abs(x))]


def read(path, tool):
    f = h5py.File(path, "r")
    spec, summ, prov = f["spec"], f["summary"], f["provenance"]
    t = f["trajectories"]
    seeds_x = t["start"][:, 0]
    disp, drift = t["displacement"][:], t["drift"][:]
    row = dict(
        path=path, job=attr(prov, "job_id", ""), commit=attr(prov, "git_commit", ""),
        fidelity=attr(prov, "fidelity", ""), threads=attr(prov, "threads"),
        fill=attr(spec, "fill"), roughness_mm=1e3 * attr(spec, "roughness"), seed=attr(spec, "seed"),
        rpm=attr(spec, "rpm"), d_mm=1e3 * attr(spec, "d"),
        grid_mm=1e3 * attr(spec, "outputs.grid_cell"),
        particles=attr(summ, "particle_count"), wall_particles=attr(summ, "wall_particle_count"),
        wall_time_s=attr(summ, "wall_time_s"), simulated_s=attr(summ, "simulated_time_s"),
        psps=attr(summ, "particle_steps_per_second"), resumes=attr(prov, "resumes"),
        angle_deg=attr(summ, "angle_of_repose_deg"), surface_m_s=attr(summ, "surface_speed_m_s"),
        thickness_m=attr(summ, "flowing_layer_thickness_m"),
        recirc_s=attr(summ, "recirculation_time_s"), recirc_se_s=attr(summ, "recirculation_time_se_s"),
        behind_wall=attr(summ, "particles_behind_wall", 0),
        traj={round(float(x0), 4): (float(a), float(b)) for x0, a, b in zip(seeds_x, disp, drift)},
        paths={str(round(float(x0), 4)): subsample(t["path"][i, :n]).round(7).tolist()
               for i, (x0, n) in enumerate(zip(seeds_x, t["length"][:]))},
    )
    for line in "abc":
        g = f[f"profiles/wall_{line}"]
        row[f"slip_{line}_extrap"] = attr(g, "slip_extrapolated_m_s")
        row[f"slip_{line}_particles"] = attr(g, "slip_particles_m_s")
    for plane in f["topography"]:
        row[f"wall_thickness_{plane}"], row[f"centre_thickness_{plane}"] = wall_thickness(f, plane)
    row["streamwise_wall"], row["streamwise_centre"] = streamwise_wall_centre(f)
    fs = f["profiles/free_surface_equator"]
    row["surface_profile"] = (fs["y"][:].tolist(), fs["z"][:].tolist())
    row.update(band_metrics(f))
    out = subprocess.run([tool, path, "--depth", str(DEPTH_X0), ",".join(map(str, DEPTH_HEIGHTS))],
                         check=True, capture_output=True, text=True).stdout
    row["depth"] = [(d["height_m"], d["displacement_m"], d["drift_m"])
                    for d in json.loads(out)["depth_trajectories"]]
    return row


def scene_key(r):
    """What tells one scene from another: seeds of one scene are pooled, nothing else is."""
    return (r["fidelity"], round(r["d_mm"], 3), round(r["fill"], 3), round(r["roughness_mm"], 3),
            round(r["grid_mm"], 3))


def row_key(r):
    return scene_key(r) + (int(r["seed"]),)


def default_grid(r):
    return abs(r["grid_mm"] - 2 * r["d_mm"]) < 1e-9  # the mean-field grid's default, 2 d


def row_name(r):
    fid, d, fill, rough, grid, seed = row_key(r)
    g = "" if default_grid(r) else f"-g{grid:g}"
    return f"{fid.lower()}-d{d:g}-f{fill:g}-r{rough:g}{g}-s{seed}.json"


def load_rows(directory):
    rows = []
    for name in sorted(os.listdir(directory)):
        if name.endswith(".json"):
            with open(os.path.join(directory, name)) as f:
                r = json.load(f)
            # JSON keys are strings and tuples lists; restore what read() makes.
            r["traj"] = {float(k): tuple(v) for k, v in r["traj"].items()}
            rows.append(r)
    return rows


def mm(v):
    return "nan" if v is None or not math.isfinite(v) else f"{1e3 * v:.2f}"


def num(v, fmt=".3f"):
    return "nan" if v is None or not math.isfinite(v) else format(v, fmt)


def wall_name(r):
    """The wall, and the particle size and mean-field grid where they are not paper-2mm's."""
    name = "smooth" if r["roughness_mm"] == 0 else f"rough {r['roughness_mm']:g} mm"
    if r["d_mm"] != 2:
        name += f", d {r['d_mm']:g} mm"
    if not default_grid(r):
        name += f", grid {r['grid_mm']:g} mm"
    return name


def mean_sd(values):
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return math.nan, math.nan
    return statistics.fmean(v), (statistics.stdev(v) if len(v) > 1 else math.nan)


def pm(values, scale=1.0, fmt=".3f"):
    m, s = mean_sd(values)
    return f"{format(scale * m, fmt)} +- {format(scale * s, fmt)}" if math.isfinite(s) else \
        format(scale * m, fmt)


def paste(path, text):
    begin, end = "<!-- paper_report begin -->", "<!-- paper_report end -->"
    with open(path) as f:
        doc = f.read()
    a, b = doc.index(begin) + len(begin), doc.index(end)
    body = ("\n" + text.strip("\n")).replace("\n## ", "\n### ")
    with open(path, "w") as f:
        f.write(doc[:a] + body + "\n" + doc[b:])


def main():
    warnings.filterwarnings("ignore", "Mean of empty slice")  # columns without a surface point
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*")
    ap.add_argument("--tool", default="build/bench/dem_fields_observables")
    ap.add_argument("--json")
    ap.add_argument("--rows", help="read saved rows (one JSON per job) from this directory")
    ap.add_argument("--save-rows", help="write each result file's row to this directory")
    ap.add_argument("--into", help="markdown file whose paper_report block gets the tables")
    args = ap.parse_args()
    fresh = [read(p, args.tool) for p in args.files]
    if args.save_rows:
        os.makedirs(args.save_rows, exist_ok=True)
        for r in fresh:
            with open(os.path.join(args.save_rows, row_name(r)), "w") as out:
                json.dump(dict(r, path=os.path.basename(r["path"])), out, indent=1, default=float)
    by_key = {row_key(r): r for r in (load_rows(args.rows) if args.rows else [])}
    by_key.update({row_key(r): r for r in fresh})
    if not by_key:
        ap.error("no rows: give result files or --rows")
    rows = sorted(by_key.values(), key=lambda r: (r["fidelity"], r["d_mm"], r["grid_mm"], r["fill"],
                                                  r["roughness_mm"], r["seed"]))
    buf = io.StringIO()  # the tables are made once, for stdout and for --into
    with contextlib.redirect_stdout(buf):
        print_tables(rows)
    if args.into:
        paste(args.into, buf.getvalue())
    print(buf.getvalue(), end="")
    if args.json:
        with open(args.json, "w") as out:
            json.dump(rows, out, indent=1, default=float)


def print_tables(rows):
    """The markdown tables of the module docstring, to stdout."""
    print("## Jobs\n")
    print("| fill | wall | seed | preset | particles | angle (deg) | surface (m/s) | recirc (s) "
          "| disp x0=-3cm (mm) | drift x0=-3cm (mm) | slip c extrap / particles (m/s) "
          "| band shift / widen / shear / bow (mm) | wall time (s) | M p-steps/s | commit |")
    print("| " + " | ".join(["---"] * 15) + " |")
    for r in rows:
        d, dr = r["traj"].get(DEPTH_X0, (math.nan, math.nan))
        print(f"| {r['fill']:g} | {wall_name(r)} | {r['seed']} | {r['fidelity']} | {r['particles']} "
              f"| {num(r['angle_deg'], '.2f')} | {num(r['surface_m_s'])} "
              f"| {num(r['recirc_s'])} +- {num(r['recirc_se_s'])} | {mm(d)} | {mm(dr)} "
              f"| {num(r['slip_c_extrap'])} / {num(r['slip_c_particles'])} "
              f"| {mm(r['shift'])} / {mm(r['widen'])} / {mm(r['shear'])} / {mm(r['bow'])} "
              f"| {num(r['wall_time_s'], '.0f')} | {num(r['psps'] / 1e6, '.1f')} | {r['commit'][:7]} |")

    groups = collections.defaultdict(list)
    for r in rows:
        groups[scene_key(r)].append(r)
    print("\n## Scenes: seed mean +- seed-to-seed SD (the noise floor); one value = one seed\n")
    print("| preset | fill | wall | seeds | angle (deg) | surface (m/s) | recirc (s) | disp -3cm (mm) "
          "| drift -3cm (mm) | slip a / b / c extrap (m/s) | slip c particles (m/s) "
          "| band shift (mm) | band widen (mm) | band shear (mm) | band bow (mm) | wall thickness y=-0.035 / 0 / +0.035 (mm) "
          "| streamwise wall / centre (m/s) |")
    print("| " + " | ".join(["---"] * 17) + " |")
    for (fid, d, fill, rough, grid), g in sorted(groups.items()):
        col = lambda k: [r[k] for r in g]  # noqa: E731
        disp = [r["traj"].get(DEPTH_X0, (math.nan,) * 2)[0] for r in g]
        drift = [r["traj"].get(DEPTH_X0, (math.nan,) * 2)[1] for r in g]
        thick = " / ".join(pm(col(f"wall_thickness_{p}"), 1e3, ".1f")
                           for p in ("y_-0.035", "y_0", "y_0.035"))
        slips = " / ".join(pm(col(f"slip_{c}_extrap")) for c in "abc")
        print(f"| {fid} | {fill:g} | {wall_name(g[0])} | {','.join(str(r['seed']) for r in g)} "
              f"| {pm(col('angle_deg'), 1, '.2f')} | {pm(col('surface_m_s'))} | {pm(col('recirc_s'))} "
              f"| {pm(disp, 1e3, '.2f')} | {pm(drift, 1e3, '.2f')} | {slips} "
              f"| {pm(col('slip_c_particles'))} | {pm(col('shift'), 1e3, '.2f')} "
              f"| {pm(col('widen'), 1e3, '.2f')} | {pm(col('shear'), 1e3, '.2f')} "
              f"| {pm(col('bow'), 1e3, '.2f')} | {thick} "
              f"| {pm(col('streamwise_wall'))} / {pm(col('streamwise_centre'))} |")

    print("\n## Trajectories against the seed's x0 (displacement / drift, mm; seed mean)\n")
    xs = sorted({x for r in rows for x in r["traj"]})
    print("| preset | fill | wall | seeds | " + " | ".join(f"x0 = {100 * x:g} cm" for x in xs) + " |")
    print("| " + " | ".join(["---"] * (4 + len(xs))) + " |")
    for (fid, d, fill, rough, grid), g in sorted(groups.items()):
        cells = []
        for x in xs:
            dsp = mean_sd([r["traj"].get(x, (math.nan,) * 2)[0] for r in g])[0]
            drf = mean_sd([r["traj"].get(x, (math.nan,) * 2)[1] for r in g])[0]
            cells.append(f"{mm(dsp)} / {mm(drf)}")
        print(f"| {fid} | {fill:g} | {wall_name(g[0])} | {len(g)} | " + " | ".join(cells) + " |")

    print(f"\n## Depth: trajectories from x0 = {100 * DEPTH_X0:g} cm at heights above the wall "
          "(displacement / drift, mm; seed mean)\n")
    print("| preset | fill | wall | seeds | " +
          " | ".join(f"h = {1e3 * h:g} mm" for h in DEPTH_HEIGHTS) + " | drift surface - deepest |")
    print("| " + " | ".join(["---"] * (5 + len(DEPTH_HEIGHTS))) + " |")
    for (fid, d, fill, rough, grid), g in sorted(groups.items()):
        cells = []
        for i in range(len(DEPTH_HEIGHTS)):
            dsp = mean_sd([r["depth"][i][1] for r in g])[0]
            drf = mean_sd([r["depth"][i][2] for r in g])[0]
            cells.append(f"{mm(dsp)} / {mm(drf)}")
        diff = pm([r["depth"][0][2] - r["depth"][-1][2] for r in g], 1e3, ".2f")
        print(f"| {fid} | {fill:g} | {wall_name(g[0])} | {len(g)} | " + " | ".join(cells) +
              f" | {diff} |")

    print("\n## Paths of smooth against rough walls, side view (y, z) and top view (x, y): mean "
          "closest-point distance (mm), lowest seed of each scene\n")
    print("| preset | fill | wall | " + " | ".join(f"x0 = {100 * x:g} cm side / top" for x in xs) + " |")
    print("| " + " | ".join(["---"] * (3 + len(xs))) + " |")
    for (fid, d, fill, rough, grid), g in sorted(groups.items()):
        ref = groups.get((fid, d, fill, 0.0, grid))
        if not ref or rough == 0 or "paths" not in g[0] or "paths" not in ref[0]:
            continue
        a = min(ref, key=lambda r: r["seed"])["paths"]
        b = min(g, key=lambda r: r["seed"])["paths"]
        cells = []
        for x in xs:
            k = str(round(x, 4))
            if k in a and k in b:
                cells.append(f"{mm(path_distance(a[k], b[k], [1, 2]))} / "
                             f"{mm(path_distance(a[k], b[k], [0, 1]))}")
            else:
                cells.append("-")
        print(f"| {fid} | {fill:g} | {wall_name(g[0])} | " + " | ".join(cells) + " |")

    print("\n## Free surface at the equator: rms difference from the smooth wall's profile (mm)\n")
    print("| preset | fill | wall | rms vs smooth (mm) | points |")
    print("| --- | --- | --- | --- | --- |")
    for (fid, d, fill, rough, grid), g in sorted(groups.items()):
        ref = groups.get((fid, d, fill, 0.0, grid))
        if not ref or rough == 0:
            continue
        z0 = np.nanmean([np.array(r["surface_profile"][1]) for r in ref], axis=0)
        z1 = np.nanmean([np.array(r["surface_profile"][1]) for r in g], axis=0)
        ok = np.isfinite(z0) & np.isfinite(z1)
        rms = math.sqrt(np.mean((z1[ok] - z0[ok]) ** 2)) if ok.any() else math.nan
        print(f"| {fid} | {fill:g} | {wall_name(g[0])} | {mm(rms)} | {int(ok.sum())} |")


if __name__ == "__main__":
    main()
