"""The exceptions of tumbler_dem.

Every error the server returns is a `DemError`, of the subclass for its gRPC code where there is
one (`InvalidArgumentError`, `NotFoundError`, ...), so that callers can catch either the family or
one case. `SpecError` (a bad keyword before anything is sent) and `ChecksumError` (a download that
does not match the server's SHA-256) are raised by the client itself.
"""
from typing import List, Tuple

import grpc

from ._proto import error_details_pb2, status_pb2

# Trailer in which a gRPC server sends a google.rpc.Status with typed details.
STATUS_DETAILS_KEY = "grpc-status-details-bin"
BAD_REQUEST_TYPE = "google.rpc.BadRequest"


class DemError(Exception):
    """An error returned by demd.

    Attributes:
        code: the grpc.StatusCode.
        message: the server's message (for INVALID_ARGUMENT it names the field and its range).
        field_violations: (field, description) pairs of a google.rpc.BadRequest in the status
            details, empty when the server sent none.
    """

    def __init__(self, code: grpc.StatusCode, message: str,
                 field_violations: List[Tuple[str, str]] = ()):
        self.code = code
        self.message = message
        self.field_violations = list(field_violations)
        super().__init__(str(self))

    def __str__(self):
        # Several violations: one per line, as demctl prints them (each description names its
        # field); the message joins the same ones on a single line.
        if len(self.field_violations) > 1:
            return f"{self.code.name}: {len(self.field_violations)} fields are invalid:" + "".join(
                f"\n  {description}" for _, description in self.field_violations)
        return f"{self.code.name}: {self.message}"


class InvalidArgumentError(DemError):
    """INVALID_ARGUMENT: a spec or request field the server refused."""


class NotFoundError(DemError):
    """NOT_FOUND: no such job, or a job of another user."""


class FailedPreconditionError(DemError):
    """FAILED_PRECONDITION: the job is not in a state for this (fetch before SUCCEEDED, ...)."""


class ResourceExhaustedError(DemError):
    """RESOURCE_EXHAUSTED: a quota or limit of the server; the message names it."""


class UnauthenticatedError(DemError):
    """UNAUTHENTICATED: no token or an unknown one, on a server started with --tokens."""


class PermissionDeniedError(DemError):
    """PERMISSION_DENIED."""


class UnavailableError(DemError):
    """UNAVAILABLE: the server cannot be reached (or is draining)."""


class DeadlineExceededError(DemError):
    """DEADLINE_EXCEEDED: no answer within the call's timeout."""


_BY_CODE = {
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgumentError,
    grpc.StatusCode.NOT_FOUND: NotFoundError,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPreconditionError,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhaustedError,
    grpc.StatusCode.UNAUTHENTICATED: UnauthenticatedError,
    grpc.StatusCode.PERMISSION_DENIED: PermissionDeniedError,
    grpc.StatusCode.UNAVAILABLE: UnavailableError,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceededError,
}


def make_error(code: grpc.StatusCode, message: str,
               field_violations: List[Tuple[str, str]] = ()) -> DemError:
    """The DemError subclass for `code`."""
    return _BY_CODE.get(code, DemError)(code, message, field_violations)


def field_violations(trailing_metadata) -> List[Tuple[str, str]]:
    """The BadRequest field violations in a call's trailing metadata (empty when none)."""
    violations = []
    for key, value in trailing_metadata or ():
        if key != STATUS_DETAILS_KEY:
            continue
        status = status_pb2.Status.FromString(value)
        for detail in status.details:
            if detail.type_url.rsplit("/", 1)[-1] != BAD_REQUEST_TYPE:
                continue
            bad_request = error_details_pb2.BadRequest.FromString(detail.value)
            violations += [(v.field, v.description) for v in bad_request.field_violations]
    return violations


def from_rpc_error(error: grpc.RpcError) -> DemError:
    """The DemError for a failed gRPC call (unary or stream)."""
    return make_error(error.code(), error.details() or "",
                      field_violations(error.trailing_metadata()))


class SpecError(ValueError):
    """A JobSpec keyword or value the client cannot turn into the message; nothing was sent."""


class ChecksumError(Exception):
    """A fetched result that is not the server's file: its SHA-256, size or chunk offsets differ
    from what the server announced.

    The partial download is removed, so that the next fetch starts over, and nothing is written at
    `path`. `expected` and `actual` are the two SHA-256 digests when those were compared.
    """

    def __init__(self, path, message: str, expected: str = "", actual: str = ""):
        self.path, self.expected, self.actual = path, expected, actual
        super().__init__(f"{path}: {message}; nothing written")
