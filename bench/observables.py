#!/usr/bin/python3
"""Observables of the tumbler flow from time-averaged fields, computed the same way for both programs.

  observables.py ours RESULT.h5                  fields from demd's /fields
  observables.py lammps DUMP --grid RESULT.h5    LAMMPS dump snapshots binned on RESULT.h5's grid
      [--write-fields OUT.h5]                    also writes them as OUT.h5's /fields (a copy of
                                                 RESULT.h5), for bench/fields_observables.cc

Binning matches core's mean-field accumulator: each particle's volume and mass-weighted velocity go
to the cell that holds its centre. Prints JSON: dynamic angle of repose (degrees, from a straight-line
fit of the 0.3 iso-compacity free surface z(y) in the equatorial slab, |y| <= 0.6 of the section
radius) and the mean speed of the free surface at the equator: the column speed |v| interpolated
linearly in z at the free-surface height, over the columns with |y| <= 0.02 m (also reported 2 mm
below the surface, the depth core/field_analysis uses for its surface speed)."""
import json
import sys

import h5py
import numpy as np


def load_ours(path):
    with h5py.File(path, "r") as f:
        g = f["fields"]
        return dict(comp=g["compacity"][...], vel=g["velocity"][...], x=g["x"][...], y=g["y"][...],
                    z=g["z"][...], spacing=float(g.attrs["spacing"]), R=float(f["spec"].attrs["tumbler_diameter"]) / 2,
                    samples=int(g["samples"][...].sum()))


def read_dump(path):
    """Yields (radius, xyz, v) arrays per snapshot of a LAMMPS `dump custom id radius x y z vx vy vz`."""
    with open(path) as f:
        while True:
            line = f.readline()
            if not line:
                return
            if line.startswith("ITEM: NUMBER OF ATOMS"):
                n = int(f.readline())
            elif line.startswith("ITEM: ATOMS"):
                a = np.loadtxt([f.readline() for _ in range(n)])
                yield a[:, 1], a[:, 2:5], a[:, 5:8]


def load_lammps(dump, grid_file, density=1308.0):
    ref = load_ours(grid_file)
    x, y, z, h = ref["x"], ref["y"], ref["z"], ref["spacing"]
    shape = (len(z), len(y), len(x))
    vol = np.zeros(shape)
    mom = np.zeros(shape + (3,))
    mass = np.zeros(shape)
    count = np.zeros(shape, dtype=np.int64)
    snaps = 0
    for r, p, v in read_dump(dump):
        idx = [np.floor((p[:, a] - (c[0] - h / 2)) / h).astype(int) for a, c in enumerate((x, y, z))]
        ok = np.all([(i >= 0) & (i < n) for i, n in zip(idx, (len(x), len(y), len(z)))], axis=0)
        ix, iy, iz = (i[ok] for i in idx)
        pv = 4.0 / 3.0 * np.pi * r[ok] ** 3
        np.add.at(vol, (iz, iy, ix), pv)
        np.add.at(mass, (iz, iy, ix), pv * density)
        np.add.at(count, (iz, iy, ix), 1)
        for a in range(3):
            np.add.at(mom[..., a], (iz, iy, ix), pv * density * v[ok, a])
        snaps += 1
    comp = vol / (snaps * h ** 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        vel = np.where(mass[..., None] > 0, mom / mass[..., None], 0.0)
    return dict(comp=comp, vel=vel, x=x, y=y, z=z, spacing=h, R=ref["R"], samples=snaps,
                count=count)


def write_fields(fl, grid_file, out):
    """A copy of grid_file whose /fields compacity, velocity and samples are fl's (same grid)."""
    import shutil
    shutil.copyfile(grid_file, out)
    with h5py.File(out, "r+") as f:
        g = f["fields"]
        g["compacity"][...] = fl["comp"]
        g["velocity"][...] = fl["vel"]
        g["samples"][...] = fl["count"]


def observables(fl, level=0.3):
    x, y, z, h, R = fl["x"], fl["y"], fl["z"], fl["spacing"], fl["R"]
    slab = np.abs(x) <= 0.5 * h + 1e-12          # cells whose slab contains x = 0
    if not slab.any():
        slab = np.abs(x) == np.abs(x).min()
    comp = fl["comp"][:, :, slab].mean(axis=2)   # (nz, ny)
    vel = fl["vel"][:, :, slab, :].mean(axis=2)  # (nz, ny, 3)
    ys, zs, speeds, speeds_2mm = [], [], [], []
    for j, yj in enumerate(y):
        col = comp[:, j]
        above = np.nonzero(col >= level)[0]
        if len(above) == 0:
            continue
        k = above.max()
        if k + 1 >= len(z):
            continue
        # Linear interpolation of the upward crossing between cell k (>= level) and k + 1 (< level).
        c0, c1 = col[k], col[k + 1]
        zc = z[k] + h * (c0 - level) / (c0 - c1)
        if abs(yj) <= 0.6 * np.sqrt(max(R ** 2 - zc ** 2, 0.0)):
            ys.append(yj)
            zs.append(zc)
        if abs(yj) <= 0.02:
            # Interpolated at the surface height rather than the top dense cell's value, which
            # depends on where the surface sits inside that cell.
            column_speed = np.linalg.norm(vel[:, j, :], axis=1)
            speeds.append(np.interp(zc, z, column_speed))
            speeds_2mm.append(np.interp(zc - 0.002, z, column_speed))
    slope = np.polyfit(ys, zs, 1)[0] if len(ys) >= 3 else float("nan")
    return dict(angle_of_repose_deg=float(np.degrees(np.arctan(abs(slope)))),
                surface_slope_sign=float(np.sign(slope)),
                surface_speed_m_s=float(np.mean(speeds)) if speeds else float("nan"),
                speed_2mm_below_surface_m_s=float(np.mean(speeds_2mm)) if speeds_2mm else float("nan"),
                surface_points=len(ys), samples=fl["samples"], grid_cell_m=h)


if __name__ == "__main__":
    kind = sys.argv[1]
    if kind == "ours":
        fields = load_ours(sys.argv[2])
    elif kind == "lammps":
        grid = sys.argv[sys.argv.index("--grid") + 1]
        fields = load_lammps(sys.argv[2], grid)
        if "--write-fields" in sys.argv:
            write_fields(fields, grid, sys.argv[sys.argv.index("--write-fields") + 1])
    else:
        sys.exit(__doc__)
    print(json.dumps(observables(fields)))
