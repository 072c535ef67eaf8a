"""Faults demd does not produce on demand, against a stand-in DemService in this process (a real
gRPC server on loopback): UNAVAILABLE once, and a server older than validate_only. The real
server's BadRequest details are tested in test_sweep.py."""
import socket
from concurrent import futures

import grpc
import pytest

import tumbler_dem
from tumbler_dem import dem_pb2
from tumbler_dem._proto.dem.v1 import dem_pb2_grpc as stubs


class StandIn(stubs.DemServiceServicer):
    """SubmitJob: UNAVAILABLE on the first call of a request_id starting with "flaky", then the
    job; else the job queued,
    whatever the request asks (as a server older than validate_only). CancelJob: cancelled."""

    def __init__(self):
        self.request_ids = []
        self.cancelled = []

    def CancelJob(self, request, context):
        self.cancelled.append(request.id)
        return dem_pb2.Job(id=request.id, state=dem_pb2.JOB_STATE_CANCELLED)

    def SubmitJob(self, request, context):
        self.request_ids.append(request.request_id)
        if request.request_id.startswith("flaky") and len(self.request_ids) == 1:
            context.abort(grpc.StatusCode.UNAVAILABLE, "connection reset")
        job = dem_pb2.Job(id="j-000001", request_id=request.request_id,
                          state=dem_pb2.JOB_STATE_QUEUED)
        return dem_pb2.SubmitJobResponse(job=job)


@pytest.fixture
def stand_in():
    servicer = StandIn()
    server = grpc.server(futures.ThreadPoolExecutor(max_workers=2))
    stubs.add_DemServiceServicer_to_server(servicer, server)
    port = server.add_insecure_port("127.0.0.1:0")
    server.start()
    yield servicer, f"127.0.0.1:{port}"
    server.stop(0)


def test_submit_is_retried_on_unavailable_with_the_same_request_id(stand_in):
    servicer, address = stand_in
    with tumbler_dem.Client(address, token="", reconnect_backoff=0.01) as client:
        job = client.submit(request_id="flaky-1", fill=0.3, rpm=15, d=0.004)
    assert servicer.request_ids == ["flaky-1", "flaky-1"]
    assert job.id == "j-000001" and job.state is tumbler_dem.JobState.QUEUED


def test_no_server_is_unavailable_after_the_retries():
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with tumbler_dem.Client(f"127.0.0.1:{port}", token="", max_reconnects=2,
                            reconnect_backoff=0.01) as client:
        with pytest.raises(tumbler_dem.UnavailableError) as err:
            client.submit(fill=0.3, rpm=15, d=0.004)
    assert err.value.code == grpc.StatusCode.UNAVAILABLE


@pytest.mark.skipif(not hasattr(dem_pb2.SubmitJobRequest(), "validate_only"),
                    reason="dem.proto has no SubmitJobRequest.validate_only yet")
def test_a_dry_run_that_a_server_queued_is_cancelled(stand_in):
    servicer, address = stand_in
    with tumbler_dem.Client(address, token="") as client:
        with pytest.raises(NotImplementedError, match="as job j-000001; it was cancelled"):
            client.dry_run(fill=0.3, rpm=15, d=0.004)
    assert servicer.cancelled == ["j-000001"]
