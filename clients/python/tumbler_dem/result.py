"""`open_result`: a demd result file (docs/hdf5_layout.md) as xarray Datasets.

The datasets are built here from the arrays and attributes read with h5py, not from the file's
HDF5 dimension scales, so the same code reads files with or without them: grid coordinates come
from the `origin` and `spacing` attributes, array axes from the layout document. Every variable
and coordinate carries a `units` attribute. Everything is read into memory and the file is closed.
"""
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional

import h5py
import numpy as np
import xarray as xr

# Attributes that HDF5 dimension scales and netCDF add to datasets: bookkeeping, not data.
_RESERVED_ATTRS = {"CLASS", "NAME", "DIMENSION_LIST", "REFERENCE_LIST", "_Netcdf4Dimid",
                   "_Netcdf4Coordinates", "_nc3_strict"}
# Labels of a vector's last axis.
COMPONENTS = ["x", "y", "z"]
# Coordinates of the 1-D profiles, in the order tried: the first one a group holds indexes it.
_PROFILE_INDEX = ("distance", "x", "y")


@dataclass
class Result:
    """The contents of one result file.

    Attributes:
        fields: the mean fields (velocity, compacity, samples, valid) on dims (z, y, x[,
            component]) with coordinates x, y, z (cell centres, m); the /summary scalars and the
            grid's origin, spacing and window are its attributes. None when the job stored none.
        summary: /summary as a dict (units in docs/hdf5_layout.md).
        spec: /spec, the effective spec the engine used (`outputs.*` for the nested choices).
        provenance: /provenance (build, host, times, spec hash).
        trajectories: the mean trajectories in seed order (the order of
            outputs.trajectory_seeds_x), each with x, y, z (m) along dim `step` and the
            trajectory's attributes (start, drift_m, circulation_time_s, end, ...).
        profiles: /profiles by name (free_surface_equator, streamwise, wall_a, wall_b, wall_c).
        topography: /topography planes by group name ("y_0.035", ...), attribute plane_y_m.
        band: /band, the tagged band's initial and shown compacity on (z, x); None if absent.
        particles: /particles at the end of the run on dims (particle[, component]); None if absent.
    """

    path: Path
    summary: dict
    spec: dict
    provenance: dict
    fields: Optional[xr.Dataset] = None
    trajectories: List[xr.Dataset] = field(default_factory=list)
    profiles: Dict[str, xr.Dataset] = field(default_factory=dict)
    topography: Dict[str, xr.Dataset] = field(default_factory=dict)
    band: Optional[xr.Dataset] = None
    particles: Optional[xr.Dataset] = None


def open_result(path) -> Result:
    """Reads the result file at `path` (what `Job.fetch` wrote)."""
    path = Path(path)
    with h5py.File(path, "r") as f:
        summary = _attrs(f["summary"]) if "summary" in f else {}
        result = Result(path=path, summary=summary,
                        spec=_attrs(f["spec"]) if "spec" in f else {},
                        provenance=_attrs(f["provenance"]) if "provenance" in f else {})
        if "fields" in f:
            result.fields = _fields(f["fields"], summary)
        if "trajectories" in f:
            result.trajectories = _trajectories(f["trajectories"])
        if "profiles" in f:
            result.profiles = {name: _profile(g) for name, g in f["profiles"].items()
                               if isinstance(g, h5py.Group)}
        if "topography" in f:
            result.topography = {name: _profile(g) for name, g in f["topography"].items()
                                 if isinstance(g, h5py.Group)}
        if "band" in f:
            result.band = _band(f["band"])
        if "particles" in f:
            result.particles = _particles(f["particles"])
    return result


def _value(v):
    """An attribute as a plain Python value (str, int, float) or a numpy array."""
    if isinstance(v, (bytes, np.bytes_)):
        return v.decode("utf-8", "replace")
    if isinstance(v, np.ndarray):
        if v.dtype.kind == "S":
            return [s.decode("utf-8", "replace") for s in v.ravel()]
        return v
    if isinstance(v, np.generic):
        return v.item()
    return v


def _attrs(obj) -> dict:
    return {k: _value(v) for k, v in obj.attrs.items() if k not in _RESERVED_ATTRS}


def _units(ds, default: str) -> str:
    units = ds.attrs.get("units")
    return _value(units) if units is not None else default


def _data_attrs(ds, default_units: str) -> dict:
    attrs = _attrs(ds)
    attrs["units"] = _units(ds, default_units)
    return attrs


def _axis(origin: float, spacing: float, n: int) -> np.ndarray:
    return origin + spacing * np.arange(n)


def _is_data(ds) -> bool:
    """A dataset that holds values, not an HDF5 dimension scale (coordinates)."""
    return isinstance(ds, h5py.Dataset) and not _is_scale(ds)


def _is_scale(ds) -> bool:
    return h5py.h5ds.is_scale(ds.id)


def _fields(g: h5py.Group, summary: dict) -> xr.Dataset:
    origin = np.asarray(g.attrs["origin"], dtype=float)  # x, y, z of cell (0, 0, 0), m
    spacing = float(g.attrs["spacing"])
    grids = [ds for ds in g.values() if _is_data(ds) and ds.ndim >= 3]
    nz, ny, nx = grids[0].shape[:3]
    coords = {
        "x": ("x", _axis(origin[0], spacing, nx), {"units": "m", "long_name": "cell centre x"}),
        "y": ("y", _axis(origin[1], spacing, ny), {"units": "m", "long_name": "cell centre y"}),
        "z": ("z", _axis(origin[2], spacing, nz), {"units": "m", "long_name": "cell centre z"}),
        "component": ("component", COMPONENTS, {"units": "1"}),
    }
    data = {}
    for ds in grids:
        if ds.shape[:3] != (nz, ny, nx):
            continue
        values = ds[...]
        if ds.name.rsplit("/", 1)[-1] == "valid":
            values = values.astype(bool)
        dims = ("z", "y", "x", "component")[: ds.ndim]
        data[ds.name.rsplit("/", 1)[-1]] = (dims, values, _data_attrs(ds, "1"))
    attrs = dict(summary)
    attrs.update(_attrs(g))
    return xr.Dataset(data, coords=coords, attrs=attrs)


# /trajectories per-trajectory datasets (format 2) and the attribute each becomes, with its unit.
_TRAJECTORY_SCALARS = {"displacement": "displacement_m", "drift": "drift_m",
                       "circulation_time": "circulation_time_s", "closure": "closure_m"}


def _trajectories(g: h5py.Group) -> List[xr.Dataset]:
    # Rows along the `trajectory` axis are in seed order; each path is padded with NaN to the
    # longest, `length` says how many points are its own.
    if "path" not in g:
        return []
    path, time, length = g["path"][...], g["time"][...], g["length"][...]
    start = g["start"][...]
    ends = [_value(e) for e in g["end"][...]]
    out = []
    for k in range(path.shape[0]):
        n = int(length[k])
        attrs = {"index": k, "start": start[k], "end": ends[k]}
        for name, key in _TRAJECTORY_SCALARS.items():
            attrs[key] = float(g[name][k])
        data = {axis: ("step", path[k, :n, c], {"units": "m"}) for c, axis in enumerate(COMPONENTS)}
        data["time"] = ("step", time[k, :n], {"units": "s"})
        out.append(xr.Dataset(data, coords={"step": ("step", np.arange(n), {"units": "1"})},
                              attrs=attrs))
    return out


def _profile(g: h5py.Group) -> xr.Dataset:
    """A group of 1-D datasets along one coordinate (and n x 3 vectors) as one Dataset."""
    arrays = {name: ds for name, ds in g.items() if isinstance(ds, h5py.Dataset)}
    index = next((n for n in _PROFILE_INDEX if n in arrays and arrays[n].ndim == 1), None)
    n = len(arrays[index]) if index else None
    coords = {}
    if index:
        coords[index] = (index, arrays[index][...], _data_attrs(arrays[index], "m"))
    data = {}
    for name, ds in arrays.items():
        if name == index or (_is_scale(ds) and ds.ndim == 1 and len(ds) != n):
            continue  # the index itself, or the scale of another axis (e.g. component)
        if index and ds.ndim >= 1 and len(ds) == n:
            dims = (index, "component")[: ds.ndim]
        else:
            dims = tuple(f"{name}_{k}" for k in range(ds.ndim))
        data[name] = (dims, ds[...], _data_attrs(ds, "m"))
    if any("component" in d[0] for d in data.values()):
        coords["component"] = ("component", COMPONENTS, {"units": "1"})
    return xr.Dataset(data, coords=coords, attrs=_attrs(g))


def _band(g: h5py.Group) -> xr.Dataset:
    origin = np.asarray(g.attrs["origin"], dtype=float)  # x, z of cell (0, 0), m
    spacing = float(g.attrs["spacing"])
    grids = {name: ds for name, ds in g.items() if _is_data(ds) and ds.ndim == 2}
    nz, nx = next(iter(grids.values())).shape
    coords = {"x": ("x", _axis(origin[0], spacing, nx), {"units": "m"}),
              "z": ("z", _axis(origin[1], spacing, nz), {"units": "m"})}
    data = {name: (("z", "x"), ds[...], _data_attrs(ds, "1")) for name, ds in grids.items()}
    return xr.Dataset(data, coords=coords, attrs=_attrs(g))


def _particles(g: h5py.Group) -> xr.Dataset:
    data = {}
    for name, ds in g.items():
        if not _is_data(ds):
            continue
        data[name] = (("particle", "component")[: ds.ndim], ds[...], _data_attrs(ds, "1"))
    coords = {"component": ("component", COMPONENTS, {"units": "1"})}
    return xr.Dataset(data, coords=coords)
