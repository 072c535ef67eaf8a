#!/usr/bin/python3
"""The result file as users open it (docs/hdf5_layout.md): `demd run` writes a tiny real job with
every output on, and every group opens with xarray (engine h5netcdf) without phony dimensions, its
coordinates labelled and in units; h5py reads every string as str; trajectories keep seed order.

  result_file_test.py DEMD        (what ctest runs: pytest on this file against that demd;
                                   exit 77, skipped, without pytest, xarray or h5netcdf)
"""
import json
import os
import subprocess
import sys
import tempfile

try:
    import h5netcdf  # noqa: F401  (xarray's engine)
    import h5py
    import numpy as np
    import pytest
    import xarray
except ImportError as e:
    if __name__ == "__main__":
        print("result_file_test: skipped: %s (scripts/install-deps installs it)" % e)
        sys.exit(77)
    raise

SPEC = {"fill": 0.05, "roughness": 0.006, "rpm": 60, "d": 0.008, "settleTime": 0.05,
        "warmupRevolutions": 0, "sampleRevolutions": 0.05, "threads": 1, "name": "béton",
        # more than 10 seeds, not sorted: the order of the file is theirs
        "outputs": {"trajectorySeedsX": [0.0, -0.05, -0.01, -0.04, -0.02, -0.03, -0.045, -0.015,
                                         -0.025, -0.035, -0.005]}}


def make_result(directory):
    spec = os.path.join(directory, "spec.json")
    with open(spec, "w") as f:
        json.dump(SPEC, f)
    out = os.path.join(directory, "r.h5")
    subprocess.run([os.environ["DEMD_PATH"], "run", "--spec", spec, "--out", out], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out


@pytest.fixture(scope="module")
def result():
    with tempfile.TemporaryDirectory() as d:
        yield make_result(d)


def groups(path):
    names = ["/"]
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: names.append("/" + n) if isinstance(o, h5py.Group) else None)
    return names


def open_group(path, group):
    return xarray.open_dataset(path, engine="h5netcdf", group=group)


def test_the_file_has_every_group(result):
    g = set(groups(result))
    for name in ("/spec", "/provenance", "/summary", "/particles", "/fields", "/trajectories",
                 "/topography", "/profiles/free_surface_equator", "/profiles/streamwise",
                 "/profiles/wall_a", "/profiles/wall_b", "/profiles/wall_c", "/band", "/wall"):
        assert name in g
    with h5py.File(result, "r") as f:
        assert f.attrs["format"] == "dem.v1.result"
        assert f.attrs["format_version"] == 2


def test_every_group_opens_without_phony_dimensions(result):
    for group in groups(result):
        with open_group(result, group) as ds:
            assert not [d for d in ds.dims if str(d).startswith("phony_dim")], group
            for name, coord in ds.coords.items():
                if coord.dtype.kind in "fiu":
                    assert "units" in coord.attrs, (group, name)
            for name, var in ds.data_vars.items():
                if var.dtype.kind in "fiu":
                    assert var.attrs.get("units"), (group, name)
                for dim in var.dims:  # every axis named by a coordinate
                    assert dim in ds.coords, (group, name, dim)


def test_every_string_is_str_in_h5py(result):
    # HDF5's own dimension-scale bookkeeping (CLASS, NAME) is ASCII by its convention.
    bookkeeping = {"CLASS", "NAME", "DIMENSION_LIST", "REFERENCE_LIST"}
    found = []

    def check(name, obj):
        for key, value in obj.attrs.items():
            if key not in bookkeeping:
                assert not isinstance(value, (bytes, np.bytes_)), (name, key)
                found.append(isinstance(value, str))
        if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "OS":
            assert h5py.check_string_dtype(obj.dtype).encoding == "utf-8", name
            assert isinstance(obj.asstr()[0], str), name

    with h5py.File(result, "r") as f:
        check("/", f)
        f.visititems(check)
        assert f["spec"].attrs["name"] == "béton"
        assert f["provenance"].attrs["job_id"] == "run"
        assert f["spec"].attrs["fidelity"] == "FIDELITY_UNSPECIFIED"  # as submitted
        assert f["provenance"].attrs["fidelity"] == "REFERENCE"
    assert any(found)


def test_fields_coordinates_are_cell_centres_in_metres(result):
    with open_group(result, "fields") as ds:
        assert ds.compacity.dims == ("z", "y", "x")
        assert ds.velocity.dims == ("z", "y", "x", "component")
        assert list(ds.component.values) == ["x", "y", "z"]
        h = float(ds.attrs["spacing"])
        origin = ds.attrs["origin"]
        for i, axis in enumerate("xyz"):
            c = ds[axis]
            assert c.attrs["units"] == "m"
            np.testing.assert_allclose(c.values, origin[i] + h * np.arange(c.size))
        assert ds.velocity.attrs["units"] == "m/s"
        assert ds.compacity.attrs["units"] == "1"
        vz = ds.velocity.sel(component="z")
        assert vz.dims == ("z", "y", "x")


def test_particles_carry_their_ids(result):
    with open_group(result, "particles") as ds, h5py.File(result, "r") as f:
        n = int(f["summary"].attrs["particle_count"])
        assert ds.position.dims == ("id", "component")
        assert ds.diameter.dims == ("id",)
        np.testing.assert_array_equal(ds.id.values, np.arange(n))
        assert ds.id.attrs["units"] == "1"
        assert ds.position.attrs["units"] == "m"
        assert ds.velocity.attrs["units"] == "m/s"
        assert ds.angular_velocity.attrs["units"] == "rad/s"
        assert ds.diameter.attrs["units"] == "m"
        r = np.sqrt((ds.position ** 2).sum("component"))
        assert float(r.max()) < 0.07 + SPEC["roughness"]  # at most behind the wall spheres


def test_trajectories_keep_the_seed_order(result):
    seeds = SPEC["outputs"]["trajectorySeedsX"]
    with open_group(result, "trajectories") as ds:
        assert ds.path.dims == ("trajectory", "point", "component")
        assert ds.time.dims == ("trajectory", "point")
        np.testing.assert_array_equal(ds.trajectory.values, np.arange(len(seeds)))
        np.testing.assert_allclose(ds.start.sel(component="x").values, seeds)
        assert ds.path.attrs["units"] == "m" and ds.time.attrs["units"] == "s"
        assert ds.circulation_time.attrs["units"] == "s"
        assert ds.displacement.attrs["units"] == "m" and ds.drift.attrs["units"] == "m"
        for k in range(len(seeds)):
            n = int(ds.length[k])
            p = ds.path[k].values
            assert n >= 1 and np.isfinite(p[:n]).all() and np.isnan(p[n:]).all()
            np.testing.assert_allclose(p[0], ds.start[k].values)
            assert ds.time[k, 0] == 0
        assert set(str(e) for e in ds.end.values) <= {"circulated", "left_field", "max_steps",
                                                       "max_time"}


def test_profiles_and_topography_along_their_axes(result):
    with open_group(result, "profiles/free_surface_equator") as ds:
        assert ds.z.dims == ("y",) and ds.y.attrs["units"] == "m"
    with open_group(result, "profiles/streamwise") as ds:
        assert ds.streamwise.dims == ("x",) and ds.velocity.dims == ("x", "component")
        assert ds.streamwise.attrs["units"] == "m/s" and ds.x.attrs["units"] == "m"
    for wall in ("wall_a", "wall_b", "wall_c"):
        with open_group(result, "profiles/" + wall) as ds:
            assert ds.velocity.dims == ("distance",)
            assert ds.distance.attrs["units"] == "m"
            assert abs(abs(ds.attrs["line_angle_rad"]) - np.pi / 4) < 1e-12 or \
                ds.attrs["line_angle_rad"] == 0
    with h5py.File(result, "r") as f:
        planes = [k for k in f["topography"]]
    assert len(planes) == 3
    for p in planes:
        with open_group(result, "topography/" + p) as ds:
            assert ds.surface_z.dims == ("x",) and ds.lower_z.dims == ("x",)
            assert ds.x.attrs["units"] == "m" and ds.surface_z.attrs["units"] == "m"


def test_wall_layer_in_the_tumbler_frame(result):
    dw = SPEC["roughness"]
    with open_group(result, "wall") as ds, h5py.File(result, "r") as f:
        summary = f["summary"].attrs
        assert ds.position.dims == ("index", "component")
        assert ds.diameter.dims == ("index",)
        assert ds.position.attrs["units"] == "m" and ds.diameter.attrs["units"] == "m"
        assert ds.sizes["index"] == int(summary["wall_particle_count"]) > 100
        r = np.sqrt((ds.position ** 2).sum("component")).values
        np.testing.assert_allclose(r, 0.07 + dw / 2, rtol=1e-12)
        np.testing.assert_array_equal(ds.diameter.values, dw)
        assert ds.attrs["backing_shell_radius_m"] == summary["backing_shell_radius_m"]
        np.testing.assert_allclose(summary["backing_shell_radius_m"], 0.07 + dw, rtol=1e-12)
        hole = summary["wall_largest_hole_m"]
        assert 0 < hole < dw and ds.attrs["largest_hole_m"] == hole
        np.testing.assert_allclose(np.linalg.norm(ds.attrs["largest_hole_position_m"]),
                                   0.07 + dw / 2, rtol=1e-12)
        smallest = float(f["particles/diameter"][:].min())
        assert summary["bed_smallest_diameter_m"] == smallest
        assert 0 <= summary["particles_behind_wall"] <= summary["particle_count"]


def test_band_on_the_x_z_grid(result):
    with open_group(result, "band") as ds:
        assert ds.compacity.dims == ("z", "x")
        assert ds.initial_compacity.dims == ("z", "x")
        assert ds.x.attrs["units"] == "m" and ds.z.attrs["units"] == "m"
        assert ds.compacity.attrs["units"] == "1"


if __name__ == "__main__":
    os.environ["DEMD_PATH"] = os.path.abspath(sys.argv[1])
    sys.exit(pytest.main([__file__, "-q", "-p", "no:cacheprovider"]))
