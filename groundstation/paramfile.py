"""Parameter files and parameter value encoding; pure.

File formats:
  - written: QGroundControl's ``.params`` layout, tab-separated ``sysid compid NAME VALUE TYPE`` lines under
    ``#`` comment lines (QGroundControl loads it; so does :func:`parse_param_file`);
  - read: that layout, or MAVProxy's ``NAME VALUE`` lines (``param save`` output; a comma also separates).
Blank lines and ``#`` comments are skipped. Errors raise :class:`ParamFileError` naming the line and the field.

Values on the wire: ``PARAM_VALUE.param_value`` is a float. For ``MAV_PARAM_TYPE_REAL32`` (9) it is the value.
For integer types a PX4/GENERIC vehicle packs the integer's bytes into the float ("bytewise", the
PARAM_ENCODE_BYTEWISE capability), an ArduPilot vehicle casts it (C cast): :func:`decode_value` and
:func:`encode_value` handle both (MAVLINK_REQUIREMENTS.md §0.4).

Imports: the standard library only.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable
from dataclasses import dataclass

from groundstation.errors import FileFieldError

MAV_PARAM_TYPE_REAL32 = 9
MAV_PARAM_TYPE_REAL64 = 10
PARAM_TYPE_NAMES = {1: "UINT8", 2: "INT8", 3: "UINT16", 4: "INT16", 5: "UINT32", 6: "INT32", 7: "UINT64",
                    8: "INT64", 9: "REAL32", 10: "REAL64"}
_INT_FORMATS = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}
MAX_NAME_LEN = 16


class ParamFileError(FileFieldError):
    """A parameter file that cannot be loaded; ``location`` is "line N", ``field`` the field."""


@dataclass(frozen=True)
class ParamValue:
    """One parameter: ``value`` decoded (int for integer types), ``param_type`` a MAV_PARAM_TYPE."""

    name: str
    value: float
    param_type: int = MAV_PARAM_TYPE_REAL32
    index: int = -1


def check_name(name: str) -> str:
    """The name as the wire carries it (<= 16 characters, ASCII); ValueError naming the problem."""
    if not name or len(name) > MAX_NAME_LEN:
        raise ValueError(f"parameter name {name!r} must have 1..{MAX_NAME_LEN} characters")
    if not name.isascii() or any(c.isspace() for c in name):
        raise ValueError(f"parameter name {name!r} must be ASCII without spaces")
    return name


def f32(value: float) -> float:
    if not math.isfinite(value):
        return value
    try:
        return float(struct.unpack("<f", struct.pack("<f", value))[0])
    except OverflowError:
        return math.copysign(math.inf, value)


def decode_value(raw: float, param_type: int, bytewise: bool) -> float:
    """The parameter's value from PARAM_VALUE.param_value (see the module docstring)."""
    fmt = _INT_FORMATS.get(param_type)
    if fmt is None:
        return raw
    if not bytewise:
        return float(int(raw)) if math.isfinite(raw) else raw
    data = struct.pack("<f", raw)
    size = struct.calcsize(fmt)
    return float(struct.unpack(fmt, data[:size])[0])


def encode_value(value: float, param_type: int, bytewise: bool) -> float:
    """PARAM_SET.param_value for ``value`` of ``param_type``; ValueError if the type cannot hold it."""
    fmt = _INT_FORMATS.get(param_type)
    if fmt is None:
        return value
    if value != int(value):
        raise ValueError(f"{value} is not an integer ({PARAM_TYPE_NAMES[param_type]} parameter)")
    try:
        packed = struct.pack(fmt, int(value))
    except struct.error:
        raise ValueError(f"{value} does not fit a {PARAM_TYPE_NAMES[param_type]} parameter") from None
    if not bytewise:
        return float(int(value))
    return float(struct.unpack("<f", packed.ljust(4, b"\0"))[0])


def values_equal(a: float, b: float, param_type: int) -> bool:
    """Equal as the vehicle stores them (float32 for REAL32, exact for integers)."""
    if param_type == MAV_PARAM_TYPE_REAL32:
        return f32(a) == f32(b) or (math.isnan(a) and math.isnan(b))
    return a == b


def format_value(value: float, param_type: int = MAV_PARAM_TYPE_REAL32) -> str:
    """Short text that reads back as the same stored value (float32 shortest for REAL32)."""
    if param_type in _INT_FORMATS:
        return str(int(value))
    if not math.isfinite(value):
        return str(value)
    f = f32(value)
    for digits in range(1, 10):
        text = f"{f:.{digits}g}"
        if f32(float(text)) == f:
            return text
    return repr(value)


def format_param_file(params: Iterable[ParamValue], sysid: int, compid: int = 1, title: str = "") -> str:
    """QGroundControl ``.params`` text (sorted by name)."""
    lines = [f"# Onboard parameters for {title or f'Vehicle {sysid}'}", "#",
             "# Vehicle-Id Component-Id Name Value Type"]
    for p in sorted(params, key=lambda q: q.name):
        lines.append(f"{sysid}\t{compid}\t{p.name}\t{format_value(p.value, p.param_type)}\t{p.param_type}")
    return "\n".join(lines) + "\n"


def parse_param_file(text: str, source: str = "") -> list[ParamValue]:
    """Parameters of a QGroundControl ``.params`` or MAVProxy parameter file; :class:`ParamFileError` on errors.

    A QGC line's TYPE column is kept in :attr:`ParamValue.param_type`; MAVProxy lines give REAL32 (the
    vehicle's type, learnt when setting, wins).
    """
    out: list[ParamValue] = []
    seen: dict[str, int] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        location = f"line {number}"
        cols = line.replace(",", " ").split()
        if len(cols) == 5:
            name, value_text, type_text = cols[2], cols[3], cols[4]
            try:
                param_type = int(type_text)
            except ValueError:
                raise ParamFileError(location, "type (column 5)", f"{type_text!r} is not an integer", source) from None
            if param_type not in PARAM_TYPE_NAMES:
                raise ParamFileError(location, "type (column 5)", f"{param_type} is not a MAV_PARAM_TYPE", source)
            value_field = "value (column 4)"
            name_field = "name (column 3)"
        elif len(cols) == 2:
            name, value_text = cols
            param_type = MAV_PARAM_TYPE_REAL32
            value_field = "value (column 2)"
            name_field = "name (column 1)"
        else:
            raise ParamFileError(location, "columns", f"{len(cols)} columns: expected 'NAME VALUE' or "
                                 "'SYSID COMPID NAME VALUE TYPE'", source)
        try:
            check_name(name)
        except ValueError as exc:
            raise ParamFileError(location, name_field, str(exc), source) from None
        try:
            value = float(value_text)
        except ValueError:
            raise ParamFileError(location, value_field, f"{value_text!r} is not a number", source) from None
        if not math.isfinite(value):
            raise ParamFileError(location, value_field, f"{value_text!r} is not finite", source)
        if name in seen:
            raise ParamFileError(location, name_field, f"{name} already set on line {seen[name]}", source)
        seen[name] = number
        out.append(ParamValue(name=name, value=value, param_type=param_type))
    return out
