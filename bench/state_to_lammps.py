#!/usr/bin/env python3
"""A bed state cached by dem_step_bench (bench/step_bench.cc: n, positions, velocities,
diameters, then spins and the wall angle of a spun-up state) as a LAMMPS data file of atom style
sphere (id type diameter density x y z; velocities with spins), inside a box of the tumbler.

Usage: bench/state_to_lammps.py STATE.bin OUT.data [R=0.07] [density=1308]
"""
import struct
import sys


def main():
    path, out = sys.argv[1], sys.argv[2]
    radius = float(sys.argv[3]) if len(sys.argv) > 3 else 0.07
    density = float(sys.argv[4]) if len(sys.argv) > 4 else 1308.0
    with open(path, "rb") as f:
        data = f.read()
    (n,) = struct.unpack_from("<Q", data, 0)
    off = 8
    x = struct.unpack_from("<%dd" % (3 * n), data, off)
    off += 24 * n
    v = struct.unpack_from("<%dd" % (3 * n), data, off)
    off += 24 * n
    d = struct.unpack_from("<%dd" % n, data, off)
    off += 8 * n
    w = struct.unpack_from("<%dd" % (3 * n), data, off) if len(data) >= off + 24 * n else (0.0,) * (3 * n)
    box = 1.01 * radius
    with open(out, "w") as o:
        o.write("bed from %s\n\n%d atoms\n1 atom types\n\n" % (path, n))
        for axis in "xyz":
            o.write("%.6f %.6f %slo %shi\n" % (-box, box, axis, axis))
        o.write("\nAtoms # sphere\n\n")
        for i in range(n):
            o.write("%d 1 %.9g %.6g %.12g %.12g %.12g\n" % (i + 1, d[i], density, x[3 * i], x[3 * i + 1], x[3 * i + 2]))
        o.write("\nVelocities\n\n")
        for i in range(n):
            o.write("%d %.9g %.9g %.9g %.9g %.9g %.9g\n" % (i + 1, v[3 * i], v[3 * i + 1], v[3 * i + 2], w[3 * i], w[3 * i + 1], w[3 * i + 2]))
    print("%d particles written to %s" % (n, out))


if __name__ == "__main__":
    main()
