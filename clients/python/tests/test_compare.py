"""client.compare and tumbler_dem.compare: the same table and overlays as `demctl compare`."""
import os

import pytest

import tumbler_dem
from conftest import tiny_spec


def test_compare_two_walls(client, tmp_path):
    jobs = client.sweep("py-compare", tiny_spec(), roughness=[0.0, 0.006])
    for job in jobs:
        assert job.wait(timeout=120).state is tumbler_dem.JobState.SUCCEEDED
    table = client.compare([j.id for j in jobs], tmp_path)
    assert [r["label"] for r in table["results"]] == [j.id for j in jobs]
    assert [r["spec.roughness"] for r in table["results"]] == [0.0, 0.006]
    assert all("angle_of_repose_deg" in r for r in table["results"])
    assert {os.path.basename(p) for p in table["figures"]} == {
        "compare_trajectories_top.png", "compare_topography.png", "compare_profiles.png"}
    assert all(os.path.getsize(p) > 1000 for p in table["figures"])
    # The module-level function on the files alone; a file that is not a result is refused.
    again = tumbler_dem.compare([tmp_path / f"{j.id}.h5" for j in jobs], tmp_path / "again")
    assert again["results"] == table["results"]
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    with pytest.raises(ValueError, match="cannot open"):
        tumbler_dem.compare([tmp_path / "junk.h5", tmp_path / f"{jobs[0].id}.h5"], tmp_path)
