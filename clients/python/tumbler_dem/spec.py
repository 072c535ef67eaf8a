"""JobSpec messages from keyword arguments.

The keywords are the field names of dem.v1.JobSpec (proto/dem/v1/dem.proto documents each with its
unit and range), the values in SI units: `build_spec(fill=0.3, rpm=15, d=0.004, roughness=0.002,
outputs=dict(trajectories=True, grid_cell=0.008), fidelity="FAST")`. The server checks the ranges;
this module only maps names and Python types onto the message, and refuses names it does not know.
"""
import difflib
from typing import Any, Mapping

from google.protobuf.descriptor import FieldDescriptor
from google.protobuf.message import Message

from ._proto.dem.v1 import dem_pb2
from .errors import SpecError


def build_spec(**fields) -> dem_pb2.JobSpec:
    """A JobSpec from keyword arguments; see the module's docstring. None leaves a field unset."""
    spec = dem_pb2.JobSpec()
    _fill(spec, fields, prefix="")
    return spec


def spec_field_names(message_type=dem_pb2.JobSpec) -> list:
    """The keyword names `build_spec` accepts for a message type, in the proto's order."""
    return [f.name for f in message_type.DESCRIPTOR.fields]


def _fill(message: Message, fields: Mapping[str, Any], prefix: str) -> None:
    descriptor = message.DESCRIPTOR
    for name, value in fields.items():
        field = descriptor.fields_by_name.get(name)
        if field is None:
            raise SpecError(_unknown(prefix + name, descriptor))
        if value is None:
            continue
        path = prefix + name
        try:
            if field.type == FieldDescriptor.TYPE_MESSAGE:
                _set_message(getattr(message, name), value, path)
            elif field.label == FieldDescriptor.LABEL_REPEATED:
                if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
                    raise SpecError(f"{path}: expected a list of numbers, got {value!r}")
                getattr(message, name)[:] = [_scalar(field, v, path) for v in value]
            else:
                setattr(message, name, _scalar(field, value, path))
        except SpecError:
            raise
        except (TypeError, ValueError) as e:  # protobuf's refusal of a value's type or range
            raise SpecError(f"{path}: {e}") from None


def _set_message(target: Message, value, path: str) -> None:
    if isinstance(value, Message):
        if value.DESCRIPTOR is not target.DESCRIPTOR:
            raise SpecError(f"{path}: expected a {target.DESCRIPTOR.name} or a dict, "
                            f"got a {value.DESCRIPTOR.name}")
        target.CopyFrom(value)
    elif isinstance(value, Mapping):
        _fill(target, value, prefix=path + ".")
    else:
        raise SpecError(f"{path}: expected a dict of {target.DESCRIPTOR.name} fields, "
                        f"got {value!r}")


def _scalar(field: FieldDescriptor, value, path: str):
    """`value` as the field's Python type: enums also by name ("FAST", "fidelity_fast")."""
    if field.type == FieldDescriptor.TYPE_ENUM and isinstance(value, str):
        enum = field.enum_type
        prefix = _enum_prefix(enum)
        name = value.upper()
        number = enum.values_by_name.get(name) or enum.values_by_name.get(prefix + name)
        if number is None:
            allowed = ", ".join(v.name[len(prefix):] for v in enum.values if v.number != 0)
            raise SpecError(f"{path}: {value!r} is not a {enum.name}; allowed: {allowed}")
        return number.number
    if field.type == FieldDescriptor.TYPE_BOOL and not isinstance(value, bool):
        raise SpecError(f"{path}: expected True or False, got {value!r}")
    return value


def _enum_prefix(enum) -> str:
    """"FIDELITY_" for Fidelity: the prefix its value names share, by the proto style guide."""
    zero = enum.values_by_number[0].name
    return zero[: -len("UNSPECIFIED")] if zero.endswith("UNSPECIFIED") else ""


def _unknown(path: str, descriptor) -> str:
    names = [f.name for f in descriptor.fields]
    close = difflib.get_close_matches(path.rsplit(".", 1)[-1], names, n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    return f"unknown {descriptor.name} field {path!r}{hint}; allowed: {', '.join(names)}"
