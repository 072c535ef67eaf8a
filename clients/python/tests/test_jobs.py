"""Jobs on a real demd: submit, watch, wait, fetch, list, cancel, delete, and refused specs."""
import hashlib

import grpc
import pytest

import tumbler_dem
from tumbler_dem import JobState, dem_pb2
from conftest import FINISHED_SPEC, tiny_spec


def sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_job_state_matches_the_proto():
    assert {s.name: s.value for s in JobState} == {
        v.name[len("JOB_STATE_"):]: v.number for v in dem_pb2.JobState.DESCRIPTOR.values}
    assert JobState.of("running") is JobState.RUNNING
    assert JobState.of("JOB_STATE_FAILED") is JobState.FAILED
    with pytest.raises(ValueError, match="queued, running"):
        JobState.of("sleeping")


def test_watch_streams_the_events_and_wait_returns_the_final_job(finished):
    job, events = finished
    assert job.state is JobState.SUCCEEDED and job.done
    assert job.id.startswith("j-")
    assert [e.seq for e in events] == list(range(1, len(events) + 1)), "watched from the start"
    kinds = [e.WhichOneof("kind") for e in events]
    assert "progress" in kinds
    assert events[-1].state == dem_pb2.JOB_STATE_SUCCEEDED
    assert job.last_event_seq == events[-1].seq, "proto fields are Job attributes"
    assert job.result_size_bytes > 0 and len(job.result_sha256) == 64
    # A later watch from a sequence number starts there and still ends with the terminal state.
    replay = list(job.watch(from_seq=events[-1].seq))
    assert [e.seq for e in replay] == [events[-1].seq]


def test_fetch_checks_the_sha256(finished, result_file):
    job, _ = finished
    assert result_file.stat().st_size == job.result_size_bytes
    assert sha256(result_file) == job.result_sha256
    assert not result_file.with_name(result_file.name + ".partial").exists()


def test_fetch_resumes_a_partial_download(finished, result_file, tmp_path):
    job, _ = finished
    whole = result_file.read_bytes()
    target = tmp_path / "resumed.h5"
    (tmp_path / "resumed.h5.partial").write_bytes(whole[: len(whole) // 2])
    assert job.fetch(target) == target
    assert target.read_bytes() == whole
    # A partial file longer than the result cannot be a prefix of it: it is started over.
    (tmp_path / "long.h5.partial").write_bytes(whole + b"extra")
    assert job.fetch(tmp_path / "long.h5").read_bytes() == whole


def test_fetch_detects_a_corrupted_partial_file(finished, result_file, tmp_path):
    job, _ = finished
    whole = result_file.read_bytes()
    target = tmp_path / "corrupt.h5"
    partial = tmp_path / "corrupt.h5.partial"
    partial.write_bytes(b"\0" * 1000)  # not the file's first 1000 bytes
    with pytest.raises(tumbler_dem.ChecksumError, match="SHA-256 mismatch") as err:
        job.fetch(target)
    assert err.value.expected == job.result_sha256 and err.value.actual != job.result_sha256
    assert not target.exists() and not partial.exists(), "nothing written, the partial removed"
    assert job.fetch(target).read_bytes() == whole, "the next fetch starts over"


def test_each_submission_gets_its_own_request_id(client, finished):
    job, _ = finished
    first = client.submit(**FINISHED_SPEC)
    second = client.submit(**FINISHED_SPEC)
    assert first.id != second.id
    assert first.request_id != second.request_id
    assert first.request_id.startswith("tumbler_dem-")
    again = client.submit(request_id=first.request_id, **tiny_spec())
    assert again.id == first.id, "a retried request_id returns the job it created"


def test_list_follows_the_pages(client, finished):
    job, _ = finished
    # Identical to a finished job: each returns its result at once, as a new job.
    copies = [client.submit(**FINISHED_SPEC) for _ in range(4)]
    for c in copies:
        assert c.wait(timeout=60).cached_from == job.id
    everything = [j.id for j in client.list()]
    assert len(everything) >= 5
    assert everything == sorted(everything, key=lambda i: int(i[2:]), reverse=True), "newest first"
    assert [j.id for j in client.list(page_size=2)] == everything
    assert [j.id for j in client.list(limit=3, page_size=2)] == everything[:3]
    succeeded = client.list(state="succeeded", page_size=2)
    assert {c.id for c in copies} | {job.id} <= {j.id for j in succeeded}
    assert all(j.state is JobState.SUCCEEDED for j in succeeded)


def test_cancel_wait_timeout_and_delete(client):
    job = client.submit(**tiny_spec(sample_revolutions=20, name="long"))
    with pytest.raises(TimeoutError, match=f"job {job.id} did not end within 0.3 s"):
        job.wait(timeout=0.3)
    for event in job.watch():
        if event.WhichOneof("kind") == "progress":
            break  # running
    assert job.cancel().id == job.id
    assert job.wait(timeout=60).state is JobState.CANCELLED
    with pytest.raises(tumbler_dem.FailedPreconditionError) as err:
        job.cancel()
    assert err.value.code == grpc.StatusCode.FAILED_PRECONDITION
    with pytest.raises(tumbler_dem.FailedPreconditionError, match="CANCELLED"):
        job.fetch("never.h5")
    assert job.delete() >= 0
    with pytest.raises(tumbler_dem.NotFoundError):
        job.refresh()


def test_unknown_spec_keys_are_refused_before_sending(client):
    with pytest.raises(tumbler_dem.SpecError) as err:
        client.submit(fill=0.3, rpm=15, diameter=0.004)
    assert "'diameter'" in str(err.value) and "allowed: fill, roughness, rpm, d," in str(err.value)
    with pytest.raises(tumbler_dem.SpecError, match="did you mean 'grid_cell'"):
        client.submit(fill=0.3, rpm=15, d=0.004, outputs=dict(grid_size=0.01))
    with pytest.raises(tumbler_dem.SpecError, match="Fidelity; allowed: REFERENCE, BALANCED, FAST"):
        client.submit(fill=0.3, rpm=15, d=0.004, fidelity="quick")


def test_invalid_argument_names_the_field(client):
    with pytest.raises(tumbler_dem.InvalidArgumentError) as err:
        client.submit(**tiny_spec(fill=5.0))
    e = err.value
    assert isinstance(e, tumbler_dem.DemError)
    assert e.code == grpc.StatusCode.INVALID_ARGUMENT
    assert "fill" in e.message and "fill" in str(e)
    # Where the server sends google.rpc.BadRequest details, they name the same field.
    assert all(field == "fill" for field, _ in e.field_violations)


def test_unknown_job_is_not_found(client):
    with pytest.raises(tumbler_dem.NotFoundError) as err:
        client.job("j-999999")
    assert err.value.code == grpc.StatusCode.NOT_FOUND
