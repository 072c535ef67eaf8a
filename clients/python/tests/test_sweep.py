"""Dry runs and sweeps against a real demd (SubmitJobRequest.validate_only and .sweep)."""
import pytest

import tumbler_dem
from tumbler_dem import dem_pb2
from conftest import Demd, tiny_spec


def test_dry_run_queues_nothing_and_matches_the_real_submission(client):
    before = [j.id for j in client.list()]
    dry = client.dry_run(**tiny_spec(name="dry"))
    assert isinstance(dry, dem_pb2.DryRun)
    assert dry.particle_count > 0 and dry.total_steps > 0
    assert dry.estimated_particle_steps == dry.particle_count * dry.total_steps
    assert dry.effective_spec.HasField("density"), "defaults are filled in"
    assert [j.id for j in client.list()] == before
    with pytest.raises(tumbler_dem.InvalidArgumentError, match="nothing queued.*fill = 0.9"):
        client.sweep("bad", tiny_spec(), fill=[0.05, 0.9])
    assert [j.id for j in client.list()] == before
    job = client.submit(**tiny_spec(name="dry"))
    assert job.particle_count == dry.particle_count
    assert job.memory_estimate_bytes == dry.memory_estimate_bytes
    job.cancel()


def test_every_bad_field_at_once(client):
    with pytest.raises(tumbler_dem.InvalidArgumentError) as err:
        client.dry_run(**tiny_spec(fill=5.0, rpm=500.0))
    assert [f for f, _ in err.value.field_violations] == ["fill", "rpm"]
    assert "rpm = 500 is outside the allowed range [0.5, 60] rpm" in str(err.value)


def test_sweep_submits_the_cartesian_product_once(client):
    jobs = client.sweep("py-sweep", tiny_spec(), seed=[1, 2], rpm=[30, 60])
    specs = [(j.spec.seed, j.spec.rpm) for j in jobs]
    assert specs == [(1, 30), (1, 60), (2, 30), (2, 60)]
    assert all(j.sweep == "py-sweep" for j in jobs)
    assert {j.id for j in client.list(sweep="py-sweep")} == {j.id for j in jobs}
    again = client.sweep("py-sweep", tiny_spec(), seed=[1, 2], rpm=[30, 60])
    assert [j.id for j in again] == [j.id for j in jobs], "a rerun queues nothing new"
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
    with pytest.raises(tumbler_dem.InvalidArgumentError, match="nothing queued.*fill = 0.9"):
        client.sweep("bad", tiny_spec(), fill=[0.05, 0.9])
    assert [j.id for j in client.list()] == before


def test_sweep_rerun_returns_cancelled_jobs_and_requeue_queues_them_once(client):
    # 100 revolutions: none of these ends during the test.
    base = tiny_spec(sample_revolutions=100.0)
    jobs = client.sweep("py-requeue", base, roughness=[0.0, 0.006])
    jobs[1].cancel().wait(timeout=60)  # a running job stops within a few hundred steps
    again = client.sweep("py-requeue", base, roughness=[0.0, 0.006])
    assert [j.id for j in again] == [j.id for j in jobs]
    assert again[1].state == tumbler_dem.JobState.CANCELLED
    requeued = client.sweep("py-requeue", base, requeue=True, roughness=[0.0, 0.006])
    assert requeued[0].id == jobs[0].id
    assert requeued[1].id not in {j.id for j in jobs}
    assert requeued[1].spec.roughness == 0.006
    assert requeued[1].state != tumbler_dem.JobState.CANCELLED
    twice = client.sweep("py-requeue", base, requeue=True, roughness=[0.0, 0.006])
    assert [j.id for j in twice] == [j.id for j in requeued], "a requeue is queued once"
    assert len(client.list(sweep="py-requeue")) == 3
    for j in twice:
        j.cancel()


def test_sweep_that_fits_its_queue_quota_only_in_part_queues_nothing(tmp_path):
    """Each point's dry run counts the jobs of the points before it, as demctl sweep does."""
    server = Demd(tmp_path / "data", "--max-queued-per-user", "3", workers=1)
    try:
        with tumbler_dem.Client(server.address, token="") as c:
            base = tiny_spec(sample_revolutions=100.0)
            with pytest.raises(tumbler_dem.ResourceExhaustedError,
                               match=r"\{'seed': 4\}\), nothing queued.*this batch's earlier "
                                     r"points 3 more.*--max-queued-per-user 3"):
                c.sweep("py-quota", base, seed=[1, 2, 3, 4])
            assert c.list() == []
            two = c.sweep("py-quota", base, seed=[1, 2])
            # The replayed points count for nothing: the third point fits.
            three = c.sweep("py-quota", base, seed=[1, 2, 3])
            assert [j.id for j in three[:2]] == [j.id for j in two]
            assert len(c.list()) == 3
            for j in three:
                j.cancel()
    finally:
        server.stop()
