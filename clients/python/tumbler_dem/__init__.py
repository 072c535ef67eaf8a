"""tumbler_dem: the Python client of demd, the tumbler DEM service.

    import tumbler_dem
    with tumbler_dem.Client("127.0.0.1:50051") as client:
        job = client.submit(fill=0.3, rpm=15, d=0.004, roughness=0.002)
        job.wait()
        result = tumbler_dem.open_result(job.fetch("result.h5"))
        result.fields.compacity.where(result.fields.valid).sel(x=0, method="nearest")

`Client` and `Job` make the rpcs of proto/dem/v1/dem.proto (`dem_pb2` holds its messages);
`open_result` reads a result file (docs/hdf5_layout.md) into xarray Datasets, `compare` puts several
side by side (as `demctl compare`); errors from the server
are `DemError`s (see `tumbler_dem.errors`).
"""
from ._proto.dem.v1 import dem_pb2
from .client import Client, Job, JobState
from .compare import compare
from .errors import (ChecksumError, DeadlineExceededError, DemError, FailedPreconditionError,
                     InvalidArgumentError, NotFoundError, PermissionDeniedError,
                     ResourceExhaustedError, SpecError, UnauthenticatedError, UnavailableError)
from .result import Result, open_result
from .spec import build_spec, spec_field_names

__all__ = [
    "ChecksumError", "Client", "DeadlineExceededError", "DemError", "FailedPreconditionError",
    "InvalidArgumentError", "Job", "JobState", "NotFoundError", "PermissionDeniedError",
    "ResourceExhaustedError", "Result", "SpecError", "UnauthenticatedError", "UnavailableError",
    "build_spec", "compare", "dem_pb2", "open_result", "spec_field_names",
]
