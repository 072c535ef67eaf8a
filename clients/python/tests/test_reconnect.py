"""A watch that outlives its server: demd stopped (SIGTERM drains it) and started again on the
same port and data dir while a job runs; the watch reconnects and goes on from the last seq."""
import tumbler_dem
from conftest import Demd, tiny_spec


def test_watch_resumes_across_a_server_restart(tmp_path):
    server = Demd(tmp_path / "data", workers=1)
    try:
        with tumbler_dem.Client(server.address, token="", reconnect_backoff=0.1) as client:
            job = client.submit(**tiny_spec(sample_revolutions=20, name="restarted"))
            seqs, states, restarted, cancelled = [], [], False, False
            for event in job.watch():
                seqs.append(event.seq)
                kind = event.WhichOneof("kind")
                if kind == "state":
                    states.append(tumbler_dem.JobState(event.state))
                if kind == "progress" and not restarted and event.progress.revolutions > 0:
                    server.stop()
                    server = Demd(tmp_path / "data", workers=1, port=server.port)
                    restarted = True
                elif restarted and not cancelled and kind == "progress":
                    job.cancel()  # the resumed run reported: enough
                    cancelled = True
    finally:
        server.stop()
    assert restarted
    assert seqs == sorted(set(seqs)), "no event twice, none out of order"
    assert states[-1] is tumbler_dem.JobState.CANCELLED
    assert job.state is tumbler_dem.JobState.CANCELLED
    assert job.resumes >= 1 or job.attempts >= 2
