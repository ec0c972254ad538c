"""Mission files: QGC WPL 110 (``.waypoints``, ``.txt``) and QGroundControl ``.plan`` (JSON); pure.

Reading checks every line (or item) before anything reaches a vehicle: a file with an error raises
:class:`MissionFileError`, whose message names the line (WPL) or the item (``mission.items[i]``, .plan)
and the field. Writing produces files that QGroundControl and MAVProxy read.

Conventions (MAVLink mission protocol; MAVLINK_REQUIREMENTS.md §0.3):
  - WPL line 0 (the first line after the header) is the home position by convention; it is read into
    :attr:`Mission.home` and is *not* a mission item. Lines 1..n become mission items seq 0..n-1.
  - A ``.plan`` file's ``mission.plannedHomePosition`` ([lat, lon, alt AMSL]) is the home; its
    ``mission.items`` of type ``SimpleItem`` are the mission items. ``ComplexItem`` (survey, corridor scan,
    structure scan) is refused: expanding it into waypoints is QGroundControl's planner logic.
  - :class:`MissionItem` keeps the file's frame and command. Coordinates: for global frames (0, 3, 5, 6,
    10, 11) ``x``/``y`` are latitude/longitude in degrees and ``z`` is altitude in metres (AMSL or
    relative to home, as the frame says); for local frames ``x``/``y``/``z`` are metres; for other frames
    (2 MISSION) ``x``/``y`` are params 5 and 6, carried as integers in MISSION_ITEM_INT.
  - On the wire (``MISSION_ITEM_INT``) x and y are integers: degE7 for global frames, metres*1e4 for local
    frames, unscaled otherwise (:func:`to_int_xy`, :func:`from_int_xy`); params and z are float32.

What is refused (so the vehicle never sees it): a wrong header; a missing or extra column; a value that is
not a number; an index out of order; a frame or command that MAVLink does not define; a latitude outside
-90..90 or a longitude outside -180..180 in a global frame; a non-finite coordinate where a position is
needed; infinite params; a ``current``/``autocontinue`` other than 0 or 1; x/y values MISSION_ITEM_INT
cannot carry.

Imports: the standard library and pymavlink's generated MAVLink 2 ``common`` dialect (for the MAV_CMD and
MAV_FRAME definitions) only.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as mavlink2

from groundstation.errors import FileFieldError

WPL_HEADER = "QGC WPL 110"
WPL_COLUMNS = ("index", "current", "frame", "command", "param1", "param2", "param3", "param4",
               "x", "y", "z", "autocontinue")
WPL_EXTENSIONS = (".waypoints", ".txt")
PLAN_EXTENSIONS = (".plan",)

GLOBAL_FRAMES = frozenset({0, 3, 5, 6, 10, 11})
"""MAV_FRAME_GLOBAL, _GLOBAL_RELATIVE_ALT, _GLOBAL_INT, _GLOBAL_RELATIVE_ALT_INT, _GLOBAL_TERRAIN_ALT(_INT)."""
RELATIVE_ALT_FRAMES = frozenset({3, 6})
LOCAL_FRAMES = frozenset({1, 4, 7, 8, 9, 12, 20, 21})
_INT32_MAX = 2**31 - 1

_MAV_CMD = {k: v for k, v in mavlink2.enums["MAV_CMD"].items() if not v.name.endswith("ENUM_END")}
_MAV_FRAME = {k: v for k, v in mavlink2.enums["MAV_FRAME"].items()
              if not v.name.endswith("ENUM_END") and "RESERVED" not in v.name}


class MissionFileError(FileFieldError):
    """A mission file that cannot be uploaded; ``location`` is "line N" or "mission.items[i]", ``field`` the field."""


@dataclass(frozen=True)
class HomePosition:
    """The home position: latitude and longitude in degrees, altitude in metres above mean sea level."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float


@dataclass(frozen=True)
class MissionItem:
    """One mission item as a file holds it (see the module docstring for the meaning of x, y, z per frame).

    ``param1``..``param4`` may be NaN ("default"); ``command`` is a MAV_CMD, ``frame`` a MAV_FRAME.
    """

    command: int
    frame: int
    x: float
    y: float
    z: float
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    autocontinue: bool = True
    current: bool = False

    @property
    def params(self) -> tuple[float, float, float, float]:
        return (self.param1, self.param2, self.param3, self.param4)

    @property
    def is_global(self) -> bool:
        return self.frame in GLOBAL_FRAMES

    @property
    def has_location(self) -> bool:
        """True when the command flies to (or acts at) the position in x, y, z (per MAVLink's definition)."""
        entry = _MAV_CMD.get(self.command)
        return bool(entry is not None and getattr(entry, "has_location", False))


@dataclass(frozen=True)
class Mission:
    """Mission items in upload order (seq 0..n-1) and the home position the file names, if any.

    ``notes`` lists what the file held that is not uploaded. ``fence`` and ``rally`` are a .plan's geofence and
    rally points as fence and rally list items (MAV_MISSION_TYPE 1 and 2; :func:`plan_fence_items`,
    :func:`plan_rally_items`); None when the file has no such section (then those lists are left alone).
    """

    items: tuple[MissionItem, ...]
    home: HomePosition | None = None
    notes: tuple[str, ...] = field(default=())
    fence: tuple[MissionItem, ...] | None = None
    rally: tuple[MissionItem, ...] | None = None
    locations: tuple[str, ...] = field(default=())
    """Where each item is in its file ("line 5", "mission.items[3]"); empty for a mission not read from a file."""

    def location_of(self, seq: int) -> str:
        return self.locations[seq] if 0 <= seq < len(self.locations) else f"item {seq}"


def command_name(command: int) -> str:
    """``MAV_CMD_NAV_WAYPOINT`` -> ``NAV_WAYPOINT``; unknown numbers as ``CMD_<n>``."""
    entry = _MAV_CMD.get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry is not None else f"CMD_{command}"


def frame_name(frame: int) -> str:
    entry = _MAV_FRAME.get(frame)
    return entry.name.removeprefix("MAV_FRAME_") if entry is not None else f"FRAME_{frame}"


# ---------------------------------------------------------------------------------------------------------
# validation shared by both formats


def _xy_scale(frame: int) -> float:
    if frame in GLOBAL_FRAMES:
        return 1e7
    if frame in LOCAL_FRAMES:
        return 1e4
    return 1.0


def to_int_xy(item: MissionItem) -> tuple[int, int]:
    """x and y as MISSION_ITEM_INT carries them: degE7 (global), metres*1e4 (local), unscaled (other frames)."""
    scale = _xy_scale(item.frame)
    return (round(item.x * scale), round(item.y * scale))


def from_int_xy(frame: int, x: int, y: int) -> tuple[float, float]:
    """Inverse of :func:`to_int_xy`."""
    scale = _xy_scale(frame)
    if scale == 1.0:
        return (float(x), float(y))
    return (x / scale, y / scale)


def check_item(item: MissionItem, location: str, names: dict[str, str], source: str = "") -> None:
    """Raise :class:`MissionFileError` if ``item`` cannot be uploaded; ``names`` maps x/y/z/paramN to the
    field names the file uses (so the message speaks the file's language)."""

    def fail(key: str, message: str) -> MissionFileError:
        return MissionFileError(location, names.get(key, key), message, source)

    if item.frame not in _MAV_FRAME:
        raise fail("frame", f"{item.frame} is not a MAV_FRAME that MAVLink defines")
    if item.command not in _MAV_CMD:
        raise fail("command", f"{item.command} is not a MAV_CMD that MAVLink defines (unknown command)")
    for i, value in enumerate(item.params, start=1):
        if math.isinf(value):
            raise fail(f"param{i}", f"{value} is not finite (NaN means 'default'; infinity is not allowed)")
    if item.frame in GLOBAL_FRAMES:
        if not math.isfinite(item.x) or not -90.0 <= item.x <= 90.0:
            raise fail("x", f"latitude {item.x} is outside -90..90 degrees")
        if not math.isfinite(item.y) or not -180.0 <= item.y <= 180.0:
            raise fail("y", f"longitude {item.y} is outside -180..180 degrees")
        if not math.isfinite(item.z):
            raise fail("z", f"altitude {item.z} is not a finite number")
    else:
        scale = _xy_scale(item.frame)
        for key, value in (("x", item.x), ("y", item.y)):
            if not math.isfinite(value):
                raise fail(key, f"{value} is not finite: MISSION_ITEM_INT carries it as an integer")
            if scale == 1.0 and value != round(value):
                raise fail(key, f"{value} is not an integer: in frame {frame_name(item.frame)} "
                                "MISSION_ITEM_INT carries it unscaled as an integer")
        if math.isinf(item.z):
            raise fail("z", f"{item.z} is not finite")
    xi, yi = to_int_xy(item)
    for key, value in (("x", xi), ("y", yi)):
        if abs(value) > _INT32_MAX:
            raise fail(key, f"{getattr(item, key)} does not fit MISSION_ITEM_INT's int32 {key}")


# ---------------------------------------------------------------------------------------------------------
# QGC WPL 110


def _wpl_names(frame: int | None) -> dict[str, str]:
    global_frame = frame in GLOBAL_FRAMES
    return {
        "x": "latitude (column 9)" if global_frame else "x/param5 (column 9)",
        "y": "longitude (column 10)" if global_frame else "y/param6 (column 10)",
        "z": "altitude (column 11)" if global_frame else "z/param7 (column 11)",
        **{f"param{i}": f"param{i} (column {i + 4})" for i in range(1, 5)},
        "frame": "frame (column 3)",
        "command": "command (column 4)",
    }


def _parse_int(text: str, location: str, field_name: str, source: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise MissionFileError(location, field_name, f"{text!r} is not a number", source) from None
    if not math.isfinite(value) or value != int(value):
        raise MissionFileError(location, field_name, f"{text!r} is not an integer", source)
    return int(value)


def _parse_float(text: str, location: str, field_name: str, source: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise MissionFileError(location, field_name, f"{text!r} is not a number", source) from None


def _parse_flag(text: str, location: str, field_name: str, source: str) -> bool:
    value = _parse_int(text, location, field_name, source)
    if value not in (0, 1):
        raise MissionFileError(location, field_name, f"{text!r} must be 0 or 1", source)
    return value == 1


def parse_wpl(text: str, source: str = "") -> Mission:
    """Parse a QGC WPL 110 file: header line, then one tab-separated line of 12 columns per item.

    Line 0 (index 0) is the home position and is returned as :attr:`Mission.home`, not as an item.
    Blank lines and lines starting with ``#`` are skipped. Raises :class:`MissionFileError`.
    """
    lines = text.splitlines()
    header_seen = False
    home: HomePosition | None = None
    items: list[MissionItem] = []
    locations: list[str] = []
    expected_index = 0
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        location = f"line {number}"
        if not header_seen:
            if line != WPL_HEADER:
                raise MissionFileError(location, "header", f"{line[:40]!r} is not {WPL_HEADER!r}", source)
            header_seen = True
            continue
        cols = line.split()
        if len(cols) != len(WPL_COLUMNS):
            if len(cols) < len(WPL_COLUMNS):
                missing = WPL_COLUMNS[len(cols)]
                raise MissionFileError(location, missing, f"{len(cols)} columns, expected {len(WPL_COLUMNS)} "
                                       f"({', '.join(WPL_COLUMNS)}): {missing} is missing", source)
            raise MissionFileError(location, "columns", f"{len(cols)} columns, expected {len(WPL_COLUMNS)} "
                                   f"({', '.join(WPL_COLUMNS)})", source)
        index = _parse_int(cols[0], location, "index (column 1)", source)
        if index != expected_index:
            raise MissionFileError(location, "index (column 1)",
                                   f"{index} out of order: expected {expected_index}", source)
        expected_index += 1
        current = _parse_flag(cols[1], location, "current (column 2)", source)
        frame = _parse_int(cols[2], location, "frame (column 3)", source)
        names = _wpl_names(frame)
        command = _parse_int(cols[3], location, names["command"], source)
        p = [_parse_float(cols[4 + i], location, names[f"param{i + 1}"], source) for i in range(4)]
        x = _parse_float(cols[8], location, names["x"], source)
        y = _parse_float(cols[9], location, names["y"], source)
        z = _parse_float(cols[10], location, names["z"], source)
        autocontinue = _parse_flag(cols[11], location, "autocontinue (column 12)", source)
        item = MissionItem(command=command, frame=frame, x=x, y=y, z=z, param1=p[0], param2=p[1], param3=p[2],
                           param4=p[3], autocontinue=autocontinue, current=current)
        if index == 0:
            if frame in GLOBAL_FRAMES:
                check_item(item, location + " (home)", names, source)
            home = HomePosition(lat_deg=x, lon_deg=y, alt_amsl_m=z)
            continue
        check_item(item, location, names, source)
        items.append(item)
        locations.append(location)
    if not header_seen:
        raise MissionFileError("line 1", "header", f"empty file: expected {WPL_HEADER!r}", source)
    return Mission(items=tuple(items), home=home, locations=tuple(locations))


def _f32(value: float) -> float:
    """``value`` rounded to float32 (what MAVLink carries), NaN and infinities kept."""
    if not math.isfinite(value):
        return value
    try:
        return float(struct.unpack("<f", struct.pack("<f", value))[0])
    except OverflowError:
        return math.copysign(math.inf, value)


def format_number(value: float) -> str:
    """The shortest decimal text that reads back as the same float32 (so 0.1 after a round trip is "0.1")."""
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    f = _f32(value)
    if f == value:
        for digits in range(1, 10):
            text = f"{f:.{digits}g}"
            if _f32(float(text)) == f:
                return text
    return repr(value)


def _format_coordinate(value: float) -> str:
    """Latitude/longitude/metres: the shortest text that reads back as the same float64."""
    text = repr(float(value))
    return text[:-2] if text.endswith(".0") else text


def format_wpl(mission: Mission) -> str:
    """QGC WPL 110 text: the header, home as line 0 (frame 0, AMSL; zeros when unknown), then the items."""
    home = mission.home or HomePosition(0.0, 0.0, 0.0)
    out = [WPL_HEADER]
    out.append("\t".join(["0", "1", "0", "16", "0", "0", "0", "0", _format_coordinate(home.lat_deg),
                          _format_coordinate(home.lon_deg), format_number(home.alt_amsl_m), "1"]))
    for i, item in enumerate(mission.items, start=1):
        out.append("\t".join([
            str(i), "1" if item.current else "0", str(item.frame), str(item.command),
            *(format_number(v) for v in item.params),
            _format_coordinate(item.x), _format_coordinate(item.y), format_number(item.z),
            "1" if item.autocontinue else "0",
        ]))
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------------------------------------
# QGroundControl .plan (JSON)

_PLAN_PARAM_NAMES = ("param1", "param2", "param3", "param4", "x", "y", "z")
_QGC_ALT_MODE_RELATIVE = 1  # QGroundControl's AltitudeMode values in a .plan
_QGC_ALT_MODE_AMSL = 2


def _plan_names(location: str) -> dict[str, str]:
    labels = {"x": "params[4] (latitude/x)", "y": "params[5] (longitude/y)", "z": "params[6] (altitude/z)"}
    names = {f"param{i + 1}": f"params[{i}]" for i in range(4)}
    names.update(labels)
    names.update({"frame": "frame", "command": "command"})
    return names


def _json_number(value: Any, location: str, field_name: str, source: str, allow_null: bool) -> float:
    if value is None:
        if allow_null:
            return math.nan
        raise MissionFileError(location, field_name, "null is not allowed here", source)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MissionFileError(location, field_name, f"{value!r} is not a number", source)
    return float(value)


def _json_int(value: Any, location: str, field_name: str, source: str) -> int:
    number = _json_number(value, location, field_name, source, allow_null=False)
    if not math.isfinite(number) or number != int(number):
        raise MissionFileError(location, field_name, f"{value!r} is not an integer", source)
    return int(number)


def _plan_home(raw_home: Any, source: str) -> HomePosition | None:
    """A .plan file's ``plannedHomePosition`` [latitude, longitude, altitude], if present."""
    if raw_home is None:
        return None
    if not isinstance(raw_home, list) or len(raw_home) != 3:
        raise MissionFileError("mission", "plannedHomePosition", "expected [latitude, longitude, altitude]",
                               source)
    lat, lon, alt = (_json_number(v, "mission", f"plannedHomePosition[{i}]", source, allow_null=False)
                     for i, v in enumerate(raw_home))
    if not -90.0 <= lat <= 90.0:
        raise MissionFileError("mission", "plannedHomePosition[0] (latitude)", f"{lat} is outside -90..90", source)
    if not -180.0 <= lon <= 180.0:
        raise MissionFileError("mission", "plannedHomePosition[1] (longitude)", f"{lon} is outside -180..180",
                               source)
    return HomePosition(lat, lon, alt)


def _plan_item(raw: Any, location: str, source: str) -> MissionItem:
    """One ``SimpleItem`` of a .plan file's mission, validated."""
    if not isinstance(raw, dict):
        raise MissionFileError(location, "type", "an item is a JSON object", source)
    kind = raw.get("type")
    if kind == "ComplexItem":
        complex_type = raw.get("complexItemType", "?")
        raise MissionFileError(location, "type", f"ComplexItem ({complex_type!r}) is not supported: only "
                               "SimpleItem items can be uploaded (a survey, corridor or structure scan must "
                               "first be turned into waypoints)", source)
    if kind != "SimpleItem":
        raise MissionFileError(location, "type", f"{kind!r} is not 'SimpleItem'", source)
    for key in ("command", "frame", "params"):
        if key not in raw:
            raise MissionFileError(location, key, "missing", source)
    command = _json_int(raw["command"], location, "command", source)
    frame = _json_int(raw["frame"], location, "frame", source)
    params = raw["params"]
    if not isinstance(params, list) or len(params) != 7:
        raise MissionFileError(location, "params", "expected a list of 7 numbers (null = default)", source)
    names = _plan_names(location)
    values = [_json_number(v, location, names[_PLAN_PARAM_NAMES[k]], source, allow_null=True)
              for k, v in enumerate(params)]
    autocontinue_raw = raw.get("autoContinue", True)
    if not isinstance(autocontinue_raw, bool):
        raise MissionFileError(location, "autoContinue", f"{autocontinue_raw!r} is not true or false", source)
    item = MissionItem(command=command, frame=frame, param1=values[0], param2=values[1], param3=values[2],
                       param4=values[3], x=values[4], y=values[5], z=values[6], autocontinue=autocontinue_raw,
                       current=False)
    if not item.is_global:
        # null in params[4..6] of a non-positional item means 0 on the wire (MISSION_ITEM_INT x, y are int)
        item = replace(item, x=0.0 if math.isnan(item.x) else item.x, y=0.0 if math.isnan(item.y) else item.y)
    check_item(item, location, names, source)
    return item


def parse_plan(text: str, source: str = "") -> Mission:
    """Parse a QGroundControl .plan file (JSON, ``fileType`` "Plan"). Raises :class:`MissionFileError`."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MissionFileError(f"line {exc.lineno}", "json", f"not valid JSON: {exc.msg}", source) from None
    if not isinstance(doc, dict):
        raise MissionFileError("top level", "fileType", "a .plan file is a JSON object", source)
    if doc.get("fileType") != "Plan":
        raise MissionFileError("top level", "fileType", f"{doc.get('fileType')!r} is not 'Plan'", source)
    mission = doc.get("mission")
    if not isinstance(mission, dict):
        raise MissionFileError("top level", "mission", "missing or not an object", source)
    raw_items = mission.get("items")
    if not isinstance(raw_items, list):
        raise MissionFileError("mission", "items", "missing or not a list", source)
    home = _plan_home(mission.get("plannedHomePosition"), source)
    items = [_plan_item(raw, f"mission.items[{i}]", source) for i, raw in enumerate(raw_items)]
    fence = plan_fence_items(doc["geoFence"], source) if "geoFence" in doc else None
    rally = plan_rally_items(doc["rallyPoints"], source) if "rallyPoints" in doc else None
    return Mission(items=tuple(items), home=home, fence=fence, rally=rally,
                   locations=tuple(f"mission.items[{i}]" for i in range(len(items))))


# QGroundControl .plan geoFence and rallyPoints (QGC GeoFenceController.h, RallyPointController.h,
# QGCMapCircle.h): "geoFence": {"version": 2, "polygons": [{"inclusion": true, "polygon": [[lat, lon], ...],
# "version": 1}], "circles": [{"inclusion": false, "circle": {"center": [lat, lon], "radius": r}, "version": 1}],
# "breachReturn": [lat, lon, alt]} and "rallyPoints": {"version": 2, "points": [[lat, lon, alt], ...]}.
# On the wire (MAVLink common.xml MAV_CMD_NAV_FENCE_*): polygons, then circles, then the return point, in frame
# GLOBAL as QGroundControl sends them; rally points in GLOBAL_RELATIVE_ALT (QGC's rally altitudes are above home).

CMD_FENCE_RETURN_POINT = 5000
CMD_FENCE_POLYGON_VERTEX_INCLUSION = 5001
CMD_FENCE_POLYGON_VERTEX_EXCLUSION = 5002
CMD_FENCE_CIRCLE_INCLUSION = 5003
CMD_FENCE_CIRCLE_EXCLUSION = 5004
CMD_RALLY_POINT = 5100
_FRAME_GLOBAL = 0
_FRAME_GLOBAL_RELATIVE_ALT = 3


def _latlon(value: Any, location: str, field_name: str, source: str, n: int = 2) -> list[float]:
    if not isinstance(value, list) or len(value) != n:
        what = "[latitude, longitude]" if n == 2 else "[latitude, longitude, altitude]"
        raise MissionFileError(location, field_name, f"expected {what}", source)
    out = [_json_number(v, location, f"{field_name}[{i}]", source, allow_null=False) for i, v in enumerate(value)]
    if not -90.0 <= out[0] <= 90.0:
        raise MissionFileError(location, f"{field_name}[0] (latitude)", f"{out[0]} is outside -90..90", source)
    if not -180.0 <= out[1] <= 180.0:
        raise MissionFileError(location, f"{field_name}[1] (longitude)", f"{out[1]} is outside -180..180", source)
    if not all(math.isfinite(v) for v in out):
        raise MissionFileError(location, field_name, "not finite", source)
    return out


def _inclusion(raw: dict[str, Any], location: str, source: str) -> bool:
    value = raw.get("inclusion", True)
    if not isinstance(value, bool):
        raise MissionFileError(location, "inclusion", f"{value!r} is not true or false", source)
    return value


def _section(raw: Any, name: str, source: str) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise MissionFileError("top level", name, "not an object", source)
    return raw


def plan_fence_items(raw: Any, source: str = "") -> tuple[MissionItem, ...]:
    """A .plan ``geoFence`` section as fence list items; raises MissionFileError naming the polygon or circle."""
    fence = _section(raw, "geoFence", source)
    items: list[MissionItem] = []
    polygons = fence.get("polygons", [])
    circles = fence.get("circles", [])
    if not isinstance(polygons, list) or not isinstance(circles, list):
        raise MissionFileError("geoFence", "polygons/circles", "expected lists", source)
    for i, poly in enumerate(polygons):
        location = f"geoFence.polygons[{i}]"
        if not isinstance(poly, dict) or not isinstance(poly.get("polygon"), list):
            raise MissionFileError(location, "polygon", "expected an object with a list of [lat, lon]", source)
        vertices = [_latlon(v, location, f"polygon[{k}]", source) for k, v in enumerate(poly["polygon"])]
        if len(vertices) < 3:
            raise MissionFileError(location, "polygon", f"{len(vertices)} vertices (a polygon needs >= 3)", source)
        cmd = CMD_FENCE_POLYGON_VERTEX_INCLUSION if _inclusion(poly, location, source) \
            else CMD_FENCE_POLYGON_VERTEX_EXCLUSION
        items += [MissionItem(command=cmd, frame=_FRAME_GLOBAL, x=lat, y=lon, z=0.0, param1=float(len(vertices)),
                              autocontinue=False) for lat, lon in vertices]
    for i, circ in enumerate(circles):
        location = f"geoFence.circles[{i}]"
        if not isinstance(circ, dict) or not isinstance(circ.get("circle"), dict):
            raise MissionFileError(location, "circle", "expected an object with a circle {center, radius}", source)
        lat, lon = _latlon(circ["circle"].get("center"), location, "circle.center", source)
        radius = _json_number(circ["circle"].get("radius"), location, "circle.radius", source, allow_null=False)
        if not (math.isfinite(radius) and radius > 0.0):
            raise MissionFileError(location, "circle.radius", f"{radius} m (need > 0)", source)
        cmd = CMD_FENCE_CIRCLE_INCLUSION if _inclusion(circ, location, source) else CMD_FENCE_CIRCLE_EXCLUSION
        items.append(MissionItem(command=cmd, frame=_FRAME_GLOBAL, x=lat, y=lon, z=0.0, param1=radius,
                                 autocontinue=False))
    if fence.get("breachReturn") is not None:
        lat, lon, alt = _latlon(fence["breachReturn"], "geoFence", "breachReturn", source, n=3)
        items.append(MissionItem(command=CMD_FENCE_RETURN_POINT, frame=_FRAME_GLOBAL_RELATIVE_ALT, x=lat, y=lon,
                                 z=alt, autocontinue=False))
    return tuple(items)


def plan_rally_items(raw: Any, source: str = "") -> tuple[MissionItem, ...]:
    """A .plan ``rallyPoints`` section as rally list items (GLOBAL_RELATIVE_ALT)."""
    rally = _section(raw, "rallyPoints", source)
    points = rally.get("points", [])
    if not isinstance(points, list):
        raise MissionFileError("rallyPoints", "points", "expected a list of [lat, lon, alt]", source)
    return tuple(MissionItem(command=CMD_RALLY_POINT, frame=_FRAME_GLOBAL_RELATIVE_ALT, x=lat, y=lon, z=alt,
                             autocontinue=False)
                 for lat, lon, alt in (_latlon(p, f"rallyPoints.points[{i}]", "point", source, n=3)
                                       for i, p in enumerate(points)))


def fence_document(items: Sequence[MissionItem]) -> dict[str, Any]:
    """The .plan ``geoFence`` section of fence list items (the inverse of :func:`plan_fence_items`)."""
    polygons: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    doc: dict[str, Any] = {"circles": circles, "polygons": polygons, "version": 2}
    i = 0
    while i < len(items):
        item = items[i]
        if item.command in (CMD_FENCE_POLYGON_VERTEX_INCLUSION, CMD_FENCE_POLYGON_VERTEX_EXCLUSION):
            n = max(1, int(item.param1)) if math.isfinite(item.param1) else 1
            run = items[i:i + n]
            polygons.append({"inclusion": item.command == CMD_FENCE_POLYGON_VERTEX_INCLUSION,
                             "polygon": [[v.x, v.y] for v in run], "version": 1})
            i += len(run)
            continue
        if item.command in (CMD_FENCE_CIRCLE_INCLUSION, CMD_FENCE_CIRCLE_EXCLUSION):
            circles.append({"circle": {"center": [item.x, item.y], "radius": _json_value(item.param1)},
                            "inclusion": item.command == CMD_FENCE_CIRCLE_INCLUSION, "version": 1})
        elif item.command == CMD_FENCE_RETURN_POINT:
            doc["breachReturn"] = [item.x, item.y, _json_value(item.z)]
        i += 1
    return doc


def rally_document(items: Sequence[MissionItem]) -> dict[str, Any]:
    """The .plan ``rallyPoints`` section of rally list items."""
    return {"points": [[p.x, p.y, _json_value(p.z)] for p in items if p.command == CMD_RALLY_POINT], "version": 2}


def _json_value(value: float) -> float | None:
    if math.isnan(value):
        return None
    if math.isinf(value):
        raise ValueError(f"cannot write {value} to a .plan file")
    f = _f32(value)
    if f == value:
        return float(format_number(value))
    return value


def plan_document(mission: Mission, firmware_type: int = 0, vehicle_type: int = 2) -> dict[str, Any]:
    """The .plan JSON document for ``mission`` (``firmware_type`` = HEARTBEAT.autopilot, ``vehicle_type`` = .type)."""
    home = mission.home or HomePosition(0.0, 0.0, 0.0)
    items: list[dict[str, Any]] = []
    for i, item in enumerate(mission.items):
        entry: dict[str, Any] = {
            "autoContinue": item.autocontinue,
            "command": item.command,
            "doJumpId": i + 1,
            "frame": item.frame,
            "params": [_json_value(v) for v in item.params]
                      + [item.x if item.is_global else _json_value(item.x),
                         item.y if item.is_global else _json_value(item.y),
                         _json_value(item.z)],
            "type": "SimpleItem",
        }
        if item.is_global:
            entry["AMSLAltAboveTerrain"] = None
            entry["Altitude"] = _json_value(item.z)
            entry["AltitudeMode"] = _QGC_ALT_MODE_RELATIVE if item.frame in RELATIVE_ALT_FRAMES else _QGC_ALT_MODE_AMSL
        items.append(entry)
    return {
        "fileType": "Plan",
        "geoFence": fence_document(mission.fence or ()),
        "groundStation": "quadpilot",
        "mission": {
            "cruiseSpeed": 5,
            "firmwareType": firmware_type,
            "globalPlanAltitudeMode": _QGC_ALT_MODE_RELATIVE,
            "hoverSpeed": 3,
            "items": items,
            "plannedHomePosition": [home.lat_deg, home.lon_deg, _json_value(home.alt_amsl_m)],
            "vehicleType": vehicle_type,
            "version": 2,
        },
        "rallyPoints": rally_document(mission.rally or ()),
        "version": 1,
    }


def format_plan(mission: Mission, firmware_type: int = 0, vehicle_type: int = 2) -> str:
    return json.dumps(plan_document(mission, firmware_type, vehicle_type), indent=4) + "\n"


# ---------------------------------------------------------------------------------------------------------
# by file name


def mission_format(path: str | Path) -> str:
    """"wpl" or "plan" from the file extension; ValueError naming the extension otherwise."""
    suffix = Path(path).suffix.lower()
    if suffix in WPL_EXTENSIONS:
        return "wpl"
    if suffix in PLAN_EXTENSIONS:
        return "plan"
    raise ValueError(f"{path}: unknown mission file type {suffix or '(no extension)'!r}: use "
                     f"{', '.join(WPL_EXTENSIONS + PLAN_EXTENSIONS)}")


def parse_mission(text: str, fmt: str, source: str = "") -> Mission:
    if fmt == "wpl":
        return parse_wpl(text, source)
    if fmt == "plan":
        return parse_plan(text, source)
    raise ValueError(f"unknown mission format {fmt!r}")


def format_mission(mission: Mission, fmt: str, firmware_type: int = 0, vehicle_type: int = 2) -> str:
    if fmt == "wpl":
        return format_wpl(mission)
    if fmt == "plan":
        return format_plan(mission, firmware_type, vehicle_type)
    raise ValueError(f"unknown mission format {fmt!r}")


def same_items(a: Sequence[MissionItem], b: Sequence[MissionItem]) -> list[str]:
    """Differences between two missions as MAVLink carries them (frame, command, float32 params and z,
    integer x/y, autocontinue; ``current`` ignored); an empty list when equal."""
    problems: list[str] = []
    if len(a) != len(b):
        problems.append(f"{len(a)} items vs {len(b)}")
    for seq, (p, q) in enumerate(zip(a, b, strict=False)):
        for name in ("command", "frame", "autocontinue"):
            if getattr(p, name) != getattr(q, name):
                problems.append(f"seq {seq}: {name} {getattr(p, name)} vs {getattr(q, name)}")
        for name in ("param1", "param2", "param3", "param4", "z"):
            u, v = _f32(getattr(p, name)), _f32(getattr(q, name))
            if not (u == v or (math.isnan(u) and math.isnan(v))):
                problems.append(f"seq {seq}: {name} {getattr(p, name)} vs {getattr(q, name)}")
        if to_int_xy(p) != to_int_xy(q):
            problems.append(f"seq {seq}: x/y {to_int_xy(p)} vs {to_int_xy(q)}")
    return problems
