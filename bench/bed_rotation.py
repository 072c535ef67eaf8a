#!/usr/bin/env python3
"""How much of the tumbler's rotation a bed follows, from its final particles.

Prints, per file: the bed's solid-body angular velocity about the axis (the least-squares fit
sum(y v_z - z v_y) / sum(y^2 + z^2)) against the wall's; for the particles touching the wall, the
mean speed relative to the wall beside them and their mean surface speed from spin (|w| d/2): when
the two are about equal the wall layer rolls on the wall instead of being carried; and the share
of the bed moving faster than 5 cm/s. Reads our result files (/particles) or a LAMMPS data file
written by write_data (atom_style sphere). Usage: bed_rotation.py [--rpm 15] [--radius 0.07] FILE...
"""
import argparse

import numpy as np


def load(path):
    if path.endswith(".h5"):
        import h5py

        with h5py.File(path) as h:
            p = h["particles"]
            return p["position"][:], p["velocity"][:], p["angular_velocity"][:], p["diameter"][:]
    lines = open(path).read().split("\n")

    def section(name, ncols):
        i = next(k for k, line in enumerate(lines) if line.startswith(name)) + 2
        rows = []
        while i < len(lines) and lines[i].strip():
            rows.append([float(x) for x in lines[i].split()[:ncols]])
            i += 1
        return np.array(sorted(rows))  # by atom id, so that the two sections line up

    atoms, vel = section("Atoms", 7), section("Velocities", 7)
    return atoms[:, 4:7], vel[:, 1:4], vel[:, 4:7], atoms[:, 2]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rpm", type=float, default=15.0)
    ap.add_argument("--radius", type=float, default=0.07, help="tumbler radius, m")
    ap.add_argument("files", nargs="+")
    args = ap.parse_args()
    omega = args.rpm * 2 * np.pi / 60
    for path in args.files:
        x, v, w, d = load(path)
        y, z = x[:, 1], x[:, 2]
        bed = (y * v[:, 2] - z * v[:, 1]).sum() / (y * y + z * z).sum()
        wall = np.linalg.norm(x, axis=1) > args.radius - d / 2 - 0.0005
        v_wall = np.cross(np.array([omega, 0.0, 0.0]), x[wall])
        slip = np.linalg.norm(v[wall] - v_wall, axis=1).mean()
        roll = (np.linalg.norm(w[wall], axis=1) * d[wall] / 2).mean()
        moving = (np.linalg.norm(v, axis=1) > 0.05).mean()
        print(f"{path}: bed {bed:.3f} rad/s of the wall's {omega:.3f} ({bed / omega:.2f}); "
              f"{wall.sum()} particles at the wall: |v - v_wall| {slip:.4f} m/s, |w| d/2 {roll:.4f} m/s; "
              f"{moving:.2f} of the bed faster than 5 cm/s")


if __name__ == "__main__":
    main()
