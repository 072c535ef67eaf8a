"""open_result against the same file read with h5py."""
import shutil

import h5py
import numpy as np
import pytest

import tumbler_dem
from conftest import SEEDS_X


@pytest.fixture(scope="module")
def result(result_file):
    return tumbler_dem.open_result(result_file)


def text(v):
    return v.decode() if isinstance(v, bytes) else v


def test_fields_coordinates_and_units_match_the_file(result, result_file):
    fields = result.fields
    with h5py.File(result_file, "r") as f:
        g = f["fields"]
        for axis in ("x", "y", "z"):
            np.testing.assert_allclose(fields[axis].values, g[axis][...], rtol=0, atol=1e-12)
            assert fields[axis].attrs["units"] == "m"
        origin, spacing = g.attrs["origin"], g.attrs["spacing"]
        assert fields.x.values[0] == pytest.approx(origin[0])
        assert fields.z.values[1] - fields.z.values[0] == pytest.approx(spacing)
        assert set(fields.data_vars) == {"velocity", "compacity", "samples", "valid"}
        for name, var in fields.data_vars.items():
            assert var.attrs["units"] == text(g[name].attrs["units"]), name
            np.testing.assert_array_equal(var.values, g[name][...])
        assert fields.velocity.dims == ("z", "y", "x", "component")
        assert fields.valid.dtype == bool
        for name, value in f["summary"].attrs.items():
            np.testing.assert_equal(fields.attrs[name], value)
            np.testing.assert_equal(result.summary[name], value)
        assert result.spec["d"] == pytest.approx(0.008)
        assert result.provenance["job_id"].startswith("j-")
    for coord in fields.coords.values():
        assert "units" in coord.attrs, coord.name
    # Label-based selection works on the metre coordinates.
    assert fields.compacity.sel(x=0, y=0, z=-0.05, method="nearest").size == 1


def test_trajectories_in_seed_order(result, result_file):
    assert len(result.trajectories) == len(SEEDS_X) == 12
    with h5py.File(result_file, "r") as f:
        g = f["trajectories"]
        for k, t in enumerate(result.trajectories):
            assert t.attrs["index"] == k
            assert t.attrs["start"][0] == pytest.approx(SEEDS_X[k])
            path = g["path"][k, : g["length"][k]]
            assert not np.isnan(path).any()
            for c, axis in enumerate("xyz"):
                np.testing.assert_array_equal(t[axis].values, path[:, c])
                assert t[axis].attrs["units"] == "m"
            assert t.attrs["end"] in ("circulated", "left_field", "max_steps", "max_time")


def test_profiles_topography_band_and_particles(result):
    names = {"free_surface_equator", "streamwise", "wall_a", "wall_b", "wall_c"}
    assert names <= set(result.profiles)
    surface = result.profiles["free_surface_equator"]
    assert list(surface.coords) == ["y"] and surface.z.attrs["units"] == "m"
    streamwise = result.profiles["streamwise"]
    assert streamwise.velocity.dims == ("x", "component")
    assert streamwise.streamwise.attrs["units"] == "m/s"
    assert result.profiles["wall_c"].velocity.dims == ("distance",)
    assert set(result.topography) == {"y_0.035", "y_0", "y_-0.035"}
    assert result.topography["y_0"].attrs["plane_y_m"] == 0
    for ds in [*result.profiles.values(), *result.topography.values(), result.particles]:
        for name, var in ds.variables.items():
            assert "units" in var.attrs, name
    assert result.particles.position.dims == ("particle", "component")
    assert result.particles.position.attrs["units"] == "m"
    if result.band is not None:
        assert result.band.compacity.dims == ("z", "x")


def test_a_file_without_dimension_scales_reads_the_same(result, result_file, tmp_path):
    """The datasets are built from origin and spacing, not from the file's dimension scales."""
    bare = tmp_path / "bare.h5"
    shutil.copy(result_file, bare)
    with h5py.File(bare, "r+") as f:
        g = f["fields"]
        for name in ("velocity", "compacity", "samples", "valid"):
            for dim in g[name].dims:
                for scale in list(dim.values()):
                    dim.detach_scale(scale)
        for axis in ("x", "y", "z", "component"):
            del g[axis]
    again = tumbler_dem.open_result(bare)
    assert again.fields.identical(result.fields)
    assert len(again.trajectories) == len(result.trajectories)
