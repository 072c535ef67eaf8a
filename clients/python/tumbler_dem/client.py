"""`Client` (a connection to demd) and `Job` (one job on it), over the dem.v1 gRPC API.

The calls behave as demctl's (client/commands/): a bearer token in the `authorization` metadata,
TLS when a CA is given, a fresh request_id per submission retried on UNAVAILABLE (the server
returns the job the first try created, so a retry never runs a job twice), watch streams reopened
from the last sequence number seen, and fetches resumed at the byte they stopped at and checked
against the server's size and SHA-256 before the file appears.
"""
import enum
import hashlib
import itertools
import os
import secrets
import time
from pathlib import Path
from typing import Iterator, List, Optional, Union

import grpc

from ._proto.dem.v1 import dem_pb2, dem_pb2_grpc
from .errors import (ChecksumError, DeadlineExceededError, DemError, SpecError,
                     from_rpc_error, make_error)
from .compare import compare
from .spec import build_spec

# A watch or fetch stream gets this deadline and is then reopened where it stopped, so that no
# call waits without one (demctl's --stream-renewal default).
STREAM_RENEWAL_S = 600.0
# After a broken stream, how long GetJob waits for the server to come back.
RECONNECT_WINDOW_S = 60.0
# Longest wait between two reconnects (the backoff doubles up to it).
MAX_BACKOFF_S = 4.0
# Streams broken by the connection or by demd going away (it ends open streams with CANCELLED
# when it shuts down): worth resuming.
_TRANSIENT = (grpc.StatusCode.UNAVAILABLE, grpc.StatusCode.CANCELLED)
# Bytes read at a time when hashing a partial download.
_HASH_BLOCK = 1 << 20


class JobState(enum.IntEnum):
    """dem.v1.JobState, without the JOB_STATE_ prefix."""

    UNSPECIFIED = 0
    QUEUED = 1
    RUNNING = 2
    SUCCEEDED = 3
    FAILED = 4
    CANCELLED = 5

    @property
    def terminal(self) -> bool:
        """True for SUCCEEDED, FAILED and CANCELLED: the job will not change any more."""
        return self in (JobState.SUCCEEDED, JobState.FAILED, JobState.CANCELLED)

    @classmethod
    def of(cls, state: Union["JobState", int, str]) -> "JobState":
        """The state for a JobState, its number, or its name ("running", "JOB_STATE_RUNNING")."""
        if isinstance(state, str):
            name = state.upper()
            name = name[len("JOB_STATE_"):] if name.startswith("JOB_STATE_") else name
            if name not in cls.__members__:
                allowed = ", ".join(s.name.lower() for s in cls if s is not cls.UNSPECIFIED)
                raise ValueError(f"{state!r} is not a job state; expected {allowed}")
            return cls[name]
        return cls(state)


# At most this many runs of one sweep point (each requeue of a cancelled point adds one).
_MAX_REQUEUES = 100


def _request_id() -> str:
    """A fresh idempotency key, as demctl's ("demctl-" and 32 hex digits)."""
    return "tumbler_dem-" + secrets.token_hex(16)


def _require_field(message, field: str) -> None:
    """NotImplementedError when the dem.proto this package was built from lacks `field`."""
    if field not in message.DESCRIPTOR.fields_by_name:
        raise NotImplementedError(
            f"{message.DESCRIPTOR.full_name}.{field} is not in the dem.proto this tumbler_dem "
            "was built from; rebuild it from a newer proto/")


def _read_pem(path: Optional[str]) -> Optional[bytes]:
    return Path(path).read_bytes() if path else None


class Client:
    """A connection to demd.

    Args:
        address: host:port of demd, e.g. "127.0.0.1:50051".
        token: bearer token of a server started with --tokens; default $DEMCTL_TOKEN.
        ca: PEM file of the CA of a TLS server; giving it (or cert and key) turns TLS on. Default
            $DEMCTL_CA.
        cert, key: PEM client certificate and its key, for mutual TLS; default $DEMCTL_CERT and
            $DEMCTL_KEY.
        timeout: deadline of each unary call, s (demctl's --timeout); None for none.
        max_reconnects: resumes in a row of a broken watch or fetch, and retries of a submission
            that found the server UNAVAILABLE, before giving up.
        reconnect_backoff: first wait before such a retry, s; doubled each time, at most 4 s.

    Usable as a context manager, which closes the channel.
    """

    def __init__(self, address: str, token: Optional[str] = None, ca: Optional[str] = None,
                 cert: Optional[str] = None, key: Optional[str] = None, *,
                 timeout: Optional[float] = 10.0, max_reconnects: int = 5,
                 reconnect_backoff: float = 0.5):
        token = token if token is not None else os.environ.get("DEMCTL_TOKEN", "")
        ca = ca or os.environ.get("DEMCTL_CA")
        cert = cert or os.environ.get("DEMCTL_CERT")
        key = key or os.environ.get("DEMCTL_KEY")
        if bool(cert) != bool(key):
            raise ValueError("cert and key go together (mutual TLS)")
        self.address = address
        self.timeout = timeout
        self.max_reconnects = max_reconnects
        self.reconnect_backoff = reconnect_backoff
        self._metadata = (("authorization", "Bearer " + token),) if token else ()
        if ca or cert:
            credentials = grpc.ssl_channel_credentials(root_certificates=_read_pem(ca),
                                                       private_key=_read_pem(key),
                                                       certificate_chain=_read_pem(cert))
            self._channel = grpc.secure_channel(address, credentials)
        else:
            self._channel = grpc.insecure_channel(address)
        self._stub = dem_pb2_grpc.DemServiceStub(self._channel)

    def close(self) -> None:
        """Closes the channel; calls in flight are cancelled."""
        self._channel.close()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Client({self.address!r})"

    # --- submission ---------------------------------------------------------------------------

    def submit(self, *, new_run: bool = False, request_id: Optional[str] = None,
               **spec) -> "Job":
        """Validates and queues a job; returns it as queued (with its id and particle count).

        The keywords are JobSpec's fields in SI units (`tumbler_dem.spec`), e.g.
        `submit(fill=0.3, rpm=15, d=0.004, roughness=0.002, outputs=dict(band=False))`.
        new_run: compute again even when an identical job already succeeded (else that result is
        returned at once, as a new job marked cached_from). request_id: the idempotency key; a
        fresh one by default.
        Raises SpecError for an unknown keyword (before anything is sent), InvalidArgumentError
        naming the field and range the server refused, ResourceExhaustedError for a quota.
        """
        request = dem_pb2.SubmitJobRequest(spec=build_spec(**spec), new_run=new_run,
                                           request_id=request_id or _request_id())
        return Job(self, self._submit(request).job)

    def dry_run(self, **spec):
        """What the server would make of the spec, without queuing it: SubmitJobResponse.dry_run
        (a dem.v1.DryRun message). Raises as submit does."""
        request = dem_pb2.SubmitJobRequest(spec=build_spec(**spec), request_id=_request_id())
        _require_field(request, "validate_only")
        request.validate_only = True
        response = self._submit(request)
        if not response.HasField("dry_run"):
            # A server older than validate_only drops the field and queues the job: undo that.
            job = Job(self, response.job)
            try:
                job.cancel()
                undone = "it was cancelled"
            except DemError as e:
                undone = f"it could not be cancelled ({e})"
            raise NotImplementedError(
                f"the server at {self.address} does not know dry runs (SubmitJobRequest."
                f"validate_only): it queued the spec as job {job.id}; {undone}")
        return response.dry_run

    def sweep(self, name: str, base_spec: dict, *, requeue: bool = False,
              **lists) -> List["Job"]:
        """Submits one job per combination of `lists` (their Cartesian product, the first keyword
        varying slowest), each base_spec updated with that combination and labelled with the sweep
        `name` (list them with `list(sweep=name)`). Every spec is built before the first is sent,
        so a bad keyword submits nothing. Run again, a sweep returns the jobs it made before, in
        whatever state they are (cancelled and failed included); requeue=True queues the cancelled
        and failed ones again (as demctl sweep --requeue: once, however often it is run).

        Example: `sweep("rpm-d", dict(fill=0.3, roughness=0), rpm=[5, 15], d=[0.002, 0.004])`.
        """
        for key, values in lists.items():
            if isinstance(values, (str, bytes, dict)) or not hasattr(values, "__iter__"):
                raise SpecError(f"sweep {name!r}: {key} must be a list of values, got {values!r}")
        keys = list(lists)
        specs = [build_spec(**{**base_spec, **dict(zip(keys, combo))})
                 for combo in itertools.product(*(list(lists[k]) for k in keys))]
        requests = []
        for spec in specs:
            # Same sweep name and spec, same request_id (as demctl sweep): running the sweep again
            # after an interruption returns the jobs already queued instead of queuing them twice.
            digest = hashlib.sha256(spec.SerializeToString(deterministic=True)).hexdigest()[:32]
            request = dem_pb2.SubmitJobRequest(spec=spec, request_id=f"{name}-{digest}")
            _require_field(request, "sweep")
            request.sweep = name
            requests.append(request)
        # The server checks every spec (validate_only, quotas included) before the first is
        # queued, so that a combination out of range queues nothing; each point's quotas with
        # the jobs that the points before it would queue (as demctl sweep).
        jobs_before, steps_before = 0, 0
        for request, combo in zip(requests, itertools.product(*(list(lists[k]) for k in keys))):
            check = dem_pb2.SubmitJobRequest()
            check.CopyFrom(request)
            check.validate_only = True
            if "batch_jobs_before" in check.DESCRIPTOR.fields_by_name:  # an older proto's build
                check.batch_jobs_before = jobs_before
                check.batch_particle_steps_before = steps_before
            try:
                dry = self._submit(check).dry_run
            except DemError as e:
                e.message = f"sweep {name!r} ({dict(zip(keys, combo))}), nothing queued: {e.message}"
                raise
            if not getattr(dry, "replays", "") and not dry.cached_from:
                jobs_before += 1
                steps_before += dry.estimated_particle_steps
        return [Job(self, self._submit_point(request, requeue).job) for request in requests]

    def _submit_point(self, request, requeue: bool) -> dem_pb2.SubmitJobResponse:
        # As demctl's SubmitPoint (client/commands/sweep.cc): a replayed cancelled or failed job
        # is followed by a request_id salted with its id, so that the requeue is idempotent too.
        base = request.request_id
        for _ in range(_MAX_REQUEUES + 1):
            response = self._submit(request)
            stopped = response.job.state in (dem_pb2.JOB_STATE_CANCELLED, dem_pb2.JOB_STATE_FAILED)
            if not (requeue and getattr(response, "replayed", False) and stopped):
                return response
            request.request_id = f"{base}-after-{response.job.id}"
        raise make_error(grpc.StatusCode.RESOURCE_EXHAUSTED,
                         f"sweep point {base} was requeued {_MAX_REQUEUES} times; submit it instead")

    def compare(self, job_ids, out_dir=".") -> dict:
        """Fetches each job's result into out_dir/<id>.h5 and compares them as `demctl compare`
        does (tumbler_dem.compare): the observables side by side and the overlays' paths."""
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        return compare([self.job(i).fetch(out / f"{i}.h5") for i in job_ids], out)

    def _submit(self, request) -> dem_pb2.SubmitJobResponse:
        # A reply lost to a broken connection is retried with the same request_id.
        for attempt in itertools.count(1):
            try:
                return self._stub.SubmitJob(request, timeout=self.timeout, metadata=self._metadata)
            except grpc.RpcError as e:
                if e.code() != grpc.StatusCode.UNAVAILABLE or attempt > self.max_reconnects:
                    raise from_rpc_error(e) from None
            time.sleep(self._backoff(attempt))

    # --- jobs ---------------------------------------------------------------------------------

    def job(self, job_id: str) -> "Job":
        """The job with this id. NotFoundError for an unknown id or another user's job."""
        return Job(self, self._get_job(job_id))

    def list(self, state=None, owner: Optional[str] = None, limit: Optional[int] = None,
             sweep: Optional[str] = None, page_size: int = 1000) -> List["Job"]:
        """The caller's jobs (an admin's: everyone's), newest first, following the pages.

        state: only jobs in this state (a JobState, or a name such as "running"). owner: admins
        only, this user's jobs. limit: at most this many jobs (None: all). sweep: only the jobs of
        this sweep. page_size: jobs asked for per ListJobs call, [1, 1000].
        """
        if limit is not None and limit < 1:
            raise ValueError(f"limit must be at least 1, got {limit}")
        if not 1 <= page_size <= 1000:
            raise ValueError(f"page_size must be in [1, 1000], got {page_size}")
        request = dem_pb2.ListJobsRequest(owner=owner or "")
        if state is not None:
            request.state = JobState.of(state)
        if sweep is not None:
            _require_field(request, "sweep")
            request.sweep = sweep
        jobs = []
        while limit is None or len(jobs) < limit:
            request.limit = page_size if limit is None else min(page_size, limit - len(jobs))
            page = self._unary(self._stub.ListJobs, request)
            jobs += [Job(self, j) for j in page.jobs]
            if not page.next_page_token:
                break
            request.page_token = page.next_page_token
        return jobs

    # --- plumbing -----------------------------------------------------------------------------

    def _unary(self, method, request, timeout: Optional[float] = None,
               wait_for_ready: Optional[bool] = None):
        try:
            return method(request, timeout=timeout or self.timeout, metadata=self._metadata,
                          wait_for_ready=wait_for_ready)
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    def _get_job(self, job_id: str, wait_for_server: bool = False,
                 deadline: Optional[float] = None) -> dem_pb2.Job:
        """GetJob; after a broken stream, waiting up to RECONNECT_WINDOW_S (and at most until the
        monotonic `deadline`) for the server to be back."""
        request = dem_pb2.GetJobRequest(id=job_id)
        if not wait_for_server:
            return self._unary(self._stub.GetJob, request)
        window = RECONNECT_WINDOW_S
        if deadline is not None:
            window = max(0.001, min(window, deadline - time.monotonic()))
        return self._unary(self._stub.GetJob, request, timeout=window, wait_for_ready=True)

    def _backoff(self, attempt: int) -> float:
        return min(MAX_BACKOFF_S, self.reconnect_backoff * 2 ** (attempt - 1))


class Job:
    """One job of a Client, with the server's record of it as of the last call.

    `job.proto` is that record (a dem.v1.Job); its fields are also attributes of the Job
    (`job.message`, `job.progress.revolutions`, `job.result_sha256`, ...), except `state`, which
    is a JobState. `refresh()` asks the server again.
    """

    def __init__(self, client: Client, proto: dem_pb2.Job):
        self._client = client
        self.proto = proto

    @property
    def id(self) -> str:
        return self.proto.id

    @property
    def state(self) -> JobState:
        return JobState(self.proto.state)

    @property
    def done(self) -> bool:
        """True once the job has ended (SUCCEEDED, FAILED or CANCELLED)."""
        return self.state.terminal

    def __getattr__(self, name):
        if name == "proto":  # not set yet (copy, pickle): no delegation
            raise AttributeError(name)
        return getattr(self.proto, name)

    def __repr__(self) -> str:
        return f"Job({self.id!r}, {self.state.name})"

    def refresh(self) -> "Job":
        """Reads the job from the server again; returns self."""
        self.proto = self._client._get_job(self.id)
        return self

    def cancel(self) -> "Job":
        """Cancels the queued or running job (a running one stops within a few hundred steps);
        FailedPreconditionError if it has already ended. Returns self, updated."""
        self.proto = self._client._unary(self._client._stub.CancelJob,
                                         dem_pb2.CancelJobRequest(id=self.id))
        return self

    def delete(self) -> int:
        """Removes the ended job from the server (record, result, checkpoint); returns the bytes
        freed. FailedPreconditionError while it is queued or running."""
        return self._client._unary(self._client._stub.DeleteJob,
                                   dem_pb2.DeleteJobRequest(id=self.id)).freed_bytes

    def watch(self, from_seq: int = 0) -> Iterator[dem_pb2.JobEvent]:
        """The job's events (dem.v1.JobEvent) from `from_seq` until it ends: progress about once a
        second, mean-field frames while sampling, state changes, the terminal state last.

        A broken stream is reopened from the last sequence number seen (from the start when the
        server restarted the job); UnavailableError after max_reconnects failures in a row.
        """
        return self._events(from_seq)

    def wait(self, timeout: Optional[float] = None) -> "Job":
        """Blocks until the job ends and returns it (self, updated; see `state` and `message`).
        Raises TimeoutError naming the job when it has not ended within `timeout` seconds."""
        self.refresh()
        if self.done:
            return self
        deadline = None if timeout is None else time.monotonic() + timeout
        for _ in self._events(self.proto.last_event_seq, deadline, timeout):
            pass
        return self

    def _events(self, from_seq: int, deadline: Optional[float] = None,
                timeout: Optional[float] = None) -> Iterator[dem_pb2.JobEvent]:
        client = self._client
        # The first GetJob gives a plain NOT_FOUND, and the attempt count that tells the server's
        # restart of the job apart from a mere reconnect.
        self.refresh()
        attempts = self.proto.attempts
        next_seq = from_seq
        failures = 0
        while True:
            stream_timeout = STREAM_RENEWAL_S
            if deadline is not None:
                stream_timeout = min(stream_timeout, deadline - time.monotonic())
                if stream_timeout <= 0:
                    raise self._timeout(timeout)
            call = client._stub.WatchJob(dem_pb2.WatchJobRequest(id=self.id, from_seq=next_seq),
                                         timeout=stream_timeout, metadata=client._metadata)
            ended = False
            broken = None
            try:
                for event in call:
                    failures = 0
                    if event.seq:
                        next_seq = event.seq + 1
                    yield event
                    if event.WhichOneof("kind") == "state" and JobState(event.state).terminal:
                        ended = True
            except grpc.RpcError as e:
                if e.code() == grpc.StatusCode.DEADLINE_EXCEEDED:
                    if deadline is not None and time.monotonic() >= deadline:
                        raise self._timeout(timeout) from None
                    continue  # the stream's renewal: reopen from next_seq at once
                if e.code() not in _TRANSIENT:
                    raise from_rpc_error(e) from None
                broken = e
            finally:
                call.cancel()
            if ended:
                self.refresh()
                return
            # A broken connection, or a clean end without a terminal state (the server going
            # down): ask the server, waiting for it to be back, then resume.
            failures += 1
            if failures > client.max_reconnects:
                why = broken.details() if broken else "the stream keeps ending before the job"
                raise make_error(grpc.StatusCode.UNAVAILABLE,
                                 f"watch {self.id}: gave up after {client.max_reconnects} "
                                 f"reconnects in a row: {why}")
            time.sleep(client._backoff(failures))
            try:
                self.proto = client._get_job(self.id, wait_for_server=True, deadline=deadline)
            except DeadlineExceededError:
                if deadline is not None and time.monotonic() >= deadline:
                    raise self._timeout(timeout) from None
                raise
            if self.done:
                return
            if self.proto.attempts > attempts:
                # The server restarted and runs the job again; its events start over.
                attempts = self.proto.attempts
                next_seq = 0

    def _timeout(self, timeout: Optional[float]) -> TimeoutError:
        try:
            state = self.refresh().state.name
        except Exception as e:  # the server may be what is slow; the timeout is the news
            state = f"unknown ({e})"
        return TimeoutError(f"job {self.id} did not end within {timeout:g} s; its state: {state}")

    def fetch(self, path: Union[str, os.PathLike]) -> Path:
        """Downloads the result of the SUCCEEDED job to `path` and returns it.

        The bytes go to `<path>.partial` first; a partial file left by an interrupted fetch is
        resumed at its size, and a stream broken mid-way is reopened at the byte reached. The file
        is renamed to `path` only once its size and SHA-256 match the server's; otherwise the
        partial file is removed and ChecksumError is raised. FailedPreconditionError when the job
        has not succeeded.
        """
        path = Path(path)
        partial = path.with_name(path.name + ".partial")
        self.refresh()
        if self.state != JobState.SUCCEEDED:
            raise make_error(grpc.StatusCode.FAILED_PRECONDITION,
                             f"job {self.id} is {self.state.name}: only a SUCCEEDED job has a "
                             "result")
        total, expected = self.proto.result_size_bytes, self.proto.result_sha256.lower()
        if partial.exists() and partial.stat().st_size > total:
            partial.unlink()  # not a prefix of this file
        try:
            with open(partial, "ab+") as out:
                out.seek(0)
                sha = hashlib.sha256()
                for block in iter(lambda: out.read(_HASH_BLOCK), b""):
                    sha.update(block)
                written = out.tell()
                self._download(out, sha, written, total, expected, partial)
                out.flush()
                os.fsync(out.fileno())
            actual = sha.hexdigest()
            if actual != expected:
                raise ChecksumError(path, f"SHA-256 mismatch: received {actual}, the server "
                                    f"announced {expected}", expected, actual)
        except ChecksumError:
            partial.unlink(missing_ok=True)
            raise
        os.replace(partial, path)
        return path

    def _download(self, out, sha, written: int, total: int, expected: str, partial: Path) -> None:
        """Appends the file's bytes from `written` to `total` to `out` and `sha`."""
        client = self._client
        failures = 0
        while written < total:
            call = client._stub.FetchResult(
                dem_pb2.FetchResultRequest(id=self.id, offset=written),
                timeout=STREAM_RENEWAL_S, metadata=client._metadata)
            got_data = False
            try:
                for chunk in call:
                    got_data = True
                    if chunk.total_size != total or chunk.sha256.lower() != expected:
                        raise ChecksumError(partial, "the server's file changed: "
                                            f"{chunk.total_size} bytes, sha256 {chunk.sha256}, "
                                            f"after {total} bytes, sha256 {expected}")
                    if chunk.offset != written:
                        raise ChecksumError(partial, f"chunk at offset {chunk.offset}, "
                                            f"expected {written}")
                    if written + len(chunk.data) > total:
                        raise ChecksumError(partial, f"more than the announced {total} bytes")
                    out.write(chunk.data)
                    sha.update(chunk.data)
                    written += len(chunk.data)
                if written < total:
                    raise ChecksumError(partial, f"the server ended the transfer at byte "
                                        f"{written} of {total}")
            except grpc.RpcError as e:
                if got_data:
                    failures = 0
                if e.code() == grpc.StatusCode.DEADLINE_EXCEEDED and got_data:
                    continue  # the stream's renewal: resume at the offset
                if e.code() not in _TRANSIENT or failures >= client.max_reconnects:
                    raise from_rpc_error(e) from None
                failures += 1
                time.sleep(client._backoff(failures))
                client._get_job(self.id, wait_for_server=True)
            finally:
                call.cancel()
