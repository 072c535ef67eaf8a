"""Dry runs and sweeps: skipped until proto/dem/v1/dem.proto has SubmitJobRequest.validate_only
and .sweep, Job.sweep and ListJobsRequest.sweep (the server side is being added)."""
import pytest

import tumbler_dem
from tumbler_dem import dem_pb2
from conftest import tiny_spec


def has_fields(message, *names):
    return all(hasattr(message, n) for n in names)


needs_dry_run = pytest.mark.skipif(
    not has_fields(dem_pb2.SubmitJobRequest(), "validate_only")
    or not has_fields(dem_pb2.SubmitJobResponse(), "dry_run"),
    reason="dem.proto has no SubmitJobRequest.validate_only / SubmitJobResponse.dry_run yet")
needs_sweep = pytest.mark.skipif(
    not has_fields(dem_pb2.SubmitJobRequest(), "sweep") or not has_fields(dem_pb2.Job(), "sweep")
    or not has_fields(dem_pb2.ListJobsRequest(), "sweep"),
    reason="dem.proto has no SubmitJobRequest.sweep / Job.sweep / ListJobsRequest.sweep yet")


@needs_dry_run
def test_dry_run_queues_nothing(client):
    before = [j.id for j in client.list()]
    dry = client.dry_run(**tiny_spec(name="dry"))
    assert isinstance(dry, dem_pb2.DryRun)
    assert dry.ByteSize() > 0
    assert [j.id for j in client.list()] == before
    with pytest.raises(tumbler_dem.InvalidArgumentError, match="fill"):
        client.dry_run(**tiny_spec(fill=5.0))


@needs_sweep
def test_sweep_submits_the_cartesian_product(client):
    jobs = client.sweep("py-sweep", tiny_spec(), seed=[1, 2], rpm=[30, 60])
    specs = [(j.spec.seed, j.spec.rpm) for j in jobs]
    assert specs == [(1, 30), (1, 60), (2, 30), (2, 60)]
    assert all(j.sweep == "py-sweep" for j in jobs)
    assert {j.id for j in client.list(sweep="py-sweep")} == {j.id for j in jobs}
    for j in jobs:  # their runs prove nothing more
        try:
            j.cancel()
        except tumbler_dem.FailedPreconditionError:
            pass  # already ended


def test_sweep_checks_every_spec_before_submitting(client):
    before = [j.id for j in client.list()]
    with pytest.raises(tumbler_dem.SpecError, match="unknown JobSpec field 'speed'"):
        client.sweep("bad", tiny_spec(), seed=[1, 2], speed=[1])
    with pytest.raises(tumbler_dem.SpecError, match="rpm must be a list"):
        client.sweep("bad", tiny_spec(), rpm=15)
    assert [j.id for j in client.list()] == before
