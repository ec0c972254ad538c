"""Mission items as uploaded by a ground station, their validation, and the MAVLink mission constants.

A :class:`MissionItem` holds exactly what arrived in a ``MISSION_ITEM_INT`` (or a legacy float
``MISSION_ITEM``, converted once with :meth:`MissionItem.from_float_message`), so that a download
returns it unchanged: same frame, command, params, x, y, z (MAVLINK_REQUIREMENTS.md §4, "Return the
items exactly as uploaded"). MAVLink units live here on purpose: this is the record of the wire
format; the sequencer (:mod:`autopilot.mission.sequencer`) turns an item into SI quantities using
:attr:`MissionItem.lat_deg`, :attr:`MissionItem.lon_deg`, :attr:`MissionItem.alt_m` and
:attr:`MissionItem.alt_is_relative`.

Coordinates (MAVLink's ``MISSION_ITEM_INT`` convention, which also covers the non-INT global frames 0
and 3 that MAVProxy sends inside ``MISSION_ITEM_INT``):
  - global frames (0 GLOBAL, 3 GLOBAL_RELATIVE_ALT, 5 GLOBAL_INT, 6 GLOBAL_RELATIVE_ALT_INT):
    ``x`` = latitude in degE7, ``y`` = longitude in degE7, ``z`` = altitude in metres, above mean sea
    level (frames 0, 5) or above home (frames 3, 6);
  - frame 2 (MISSION): ``x``, ``y`` are the raw integer params 5 and 6, ``z`` is param 7.

Which items the vehicle flies (issue 4; MAVLINK_REQUIREMENTS.md §4): see :data:`SUPPORTED_COMMANDS`.
Items that fly to a position (:data:`POSITION_COMMANDS`: NAV_WAYPOINT, NAV_TAKEOFF, NAV_LAND,
NAV_LOITER_TIME) need a global frame and a valid latitude, longitude and finite altitude. For
NAV_TAKEOFF and NAV_LAND a latitude and longitude of exactly 0, 0 means "here" (the vehicle's
position when the item starts; PX4's convention, QGC and MAVProxy send it); see :meth:`MissionItem.
position_is_here`. Items without a position (NAV_RETURN_TO_LAUNCH, NAV_DELAY, DO_CHANGE_SPEED) may
use frame 2 or a global frame, and their x, y, z are not checked (ground stations fill them with 0).

Params 1-4 may be NaN, meaning "default" (MAVSDK sends NaN for every param it does not set); +-inf is
rejected. What each param means per command is the sequencer's business.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import IntEnum
from typing import Any

from autopilot.model.units import DEG_E7_PER_DEG


class MavCmd(IntEnum):
    """The MAV_CMD values the mission uses (MAVLink common.xml)."""

    NAV_WAYPOINT = 16
    NAV_LOITER_TIME = 19
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    NAV_DELAY = 93
    DO_CHANGE_SPEED = 178


class MavFrame(IntEnum):
    """MAV_FRAME values (MAVLink common.xml); only GLOBAL*, and MISSION for items without a position, are flown."""

    GLOBAL = 0
    LOCAL_NED = 1
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    LOCAL_ENU = 4
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6


class MissionResult(IntEnum):
    """MAV_MISSION_RESULT: the ``type`` of a MISSION_ACK."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_PARAM1 = 6
    INVALID_PARAM2 = 7
    INVALID_PARAM3 = 8
    INVALID_PARAM4 = 9
    INVALID_PARAM5_X = 10
    INVALID_PARAM6_Y = 11
    INVALID_PARAM7 = 12
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15


class MissionType(IntEnum):
    """MAV_MISSION_TYPE: which plan a mission message is about. Only MISSION is supported."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


class MissionState(IntEnum):
    """MISSION_STATE, the ``mission_state`` field of MISSION_CURRENT (MAVSDK needs it to finish a mission)."""

    UNKNOWN = 0
    NO_MISSION = 1
    NOT_STARTED = 2
    ACTIVE = 3
    PAUSED = 4
    COMPLETE = 5


SUPPORTED_COMMANDS: frozenset[int] = frozenset(int(c) for c in MavCmd)
"""Every command the vehicle flies; any other item is refused at upload with MAV_MISSION_UNSUPPORTED."""

POSITION_COMMANDS: frozenset[int] = frozenset(
    {MavCmd.NAV_WAYPOINT, MavCmd.NAV_TAKEOFF, MavCmd.NAV_LAND, MavCmd.NAV_LOITER_TIME}
)
"""Commands whose x, y, z are a position (global frame required, coordinates checked)."""

HERE_COMMANDS: frozenset[int] = frozenset({MavCmd.NAV_TAKEOFF, MavCmd.NAV_LAND})
"""Commands for which lat = lon = 0 means "at the vehicle's position when the item starts"."""

GLOBAL_FRAMES: frozenset[int] = frozenset(
    {MavFrame.GLOBAL, MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_INT, MavFrame.GLOBAL_RELATIVE_ALT_INT}
)
RELATIVE_ALT_FRAMES: frozenset[int] = frozenset({MavFrame.GLOBAL_RELATIVE_ALT, MavFrame.GLOBAL_RELATIVE_ALT_INT})
NO_POSITION_FRAMES: frozenset[int] = GLOBAL_FRAMES | {MavFrame.MISSION}
"""Frames accepted for items without a position (RTL, DELAY, DO_CHANGE_SPEED)."""


_INT32_MIN = -(2**31)
_INT32_MAX = 2**31 - 1
_LAT_LIMIT_E7 = 90 * DEG_E7_PER_DEG
_LON_LIMIT_E7 = 180 * DEG_E7_PER_DEG
_PARAM_RESULTS = (
    MissionResult.INVALID_PARAM1,
    MissionResult.INVALID_PARAM2,
    MissionResult.INVALID_PARAM3,
    MissionResult.INVALID_PARAM4,
)


class MissionItemError(ValueError):
    """An item the vehicle will not fly. ``result`` is the MAV_MISSION_RESULT to send in the MISSION_ACK."""

    def __init__(self, result: MissionResult, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.result = MissionResult(result)
        self.field = field
        self.message = message


def deg_to_e7(deg: float) -> int:
    """Degrees to degE7 (nearest integer). Raises ValueError for a non-finite value."""
    if not math.isfinite(deg):
        raise ValueError(f"coordinate {deg!r} is not finite")
    return int(round(deg * DEG_E7_PER_DEG))


def e7_to_deg(value_e7: int) -> float:
    """degE7 to degrees (the division is exact to the nearest double, so deg_to_e7 round-trips 7 decimals)."""
    return value_e7 / DEG_E7_PER_DEG


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One mission item exactly as on the wire (MISSION_ITEM_INT fields; see the module docstring for units)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = math.nan
    param2: float = math.nan
    param3: float = math.nan
    param4: float = math.nan
    x: int = 0
    """Latitude in degE7 for global frames; raw param 5 otherwise."""
    y: int = 0
    """Longitude in degE7 for global frames; raw param 6 otherwise."""
    z: float = 0.0
    """Altitude in metres (AMSL for frames 0, 5; above home for 3, 6); raw param 7 otherwise."""
    mission_type: int = MissionType.MISSION

    # --- interpretation helpers (for the sequencer) ---
    @property
    def is_global(self) -> bool:
        return self.frame in GLOBAL_FRAMES

    @property
    def has_position(self) -> bool:
        """True when the command flies to x, y, z (POSITION_COMMANDS)."""
        return self.command in POSITION_COMMANDS

    @property
    def lat_deg(self) -> float:
        """Latitude in degrees (meaningful for global frames only)."""
        return e7_to_deg(self.x)

    @property
    def lon_deg(self) -> float:
        """Longitude in degrees (meaningful for global frames only)."""
        return e7_to_deg(self.y)

    @property
    def alt_m(self) -> float:
        """z in metres: AMSL if not :attr:`alt_is_relative`, else above home."""
        return self.z

    @property
    def alt_is_relative(self) -> bool:
        """True for frames 3 and 6 (altitude above home), False for 0 and 5 (AMSL)."""
        return self.frame in RELATIVE_ALT_FRAMES

    @property
    def position_is_here(self) -> bool:
        """NAV_TAKEOFF / NAV_LAND with lat = lon = 0: fly it at the vehicle's current horizontal position."""
        return self.command in HERE_COMMANDS and self.x == 0 and self.y == 0

    def with_seq(self, seq: int) -> MissionItem:
        return replace(self, seq=seq)

    # --- wire conversion (duck-typed on decoded message attributes: no pymavlink import here) ---
    @classmethod
    def from_int_message(cls, msg: Any) -> MissionItem:
        """From a decoded MISSION_ITEM_INT (any object with its field attributes)."""
        return cls(
            seq=int(msg.seq),
            frame=int(msg.frame),
            command=int(msg.command),
            current=int(msg.current),
            autocontinue=int(msg.autocontinue),
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=int(msg.x),
            y=int(msg.y),
            z=float(msg.z),
            mission_type=int(getattr(msg, "mission_type", 0)),
        )

    @classmethod
    def from_float_message(cls, msg: Any) -> MissionItem:
        """From a decoded legacy MISSION_ITEM (x, y float degrees in global frames, raw otherwise).

        Raises :class:`MissionItemError` (INVALID_PARAM5_X / INVALID_PARAM6_Y) when a position item's
        x or y is not finite; non-finite x, y of items without a position are stored as 0 (unused).
        """
        frame = int(msg.frame)
        command = int(msg.command)
        scale = DEG_E7_PER_DEG if frame in GLOBAL_FRAMES else 1
        x = _float_coord_to_int(float(msg.x), scale, command, "x", MissionResult.INVALID_PARAM5_X)
        y = _float_coord_to_int(float(msg.y), scale, command, "y", MissionResult.INVALID_PARAM6_Y)
        return cls(
            seq=int(msg.seq),
            frame=frame,
            command=command,
            current=int(msg.current),
            autocontinue=int(msg.autocontinue),
            param1=float(msg.param1),
            param2=float(msg.param2),
            param3=float(msg.param3),
            param4=float(msg.param4),
            x=x,
            y=y,
            z=float(msg.z),
            mission_type=int(getattr(msg, "mission_type", 0)),
        )

    def int_fields(self) -> dict[str, Any]:
        """Keyword arguments for pymavlink's ``mission_item_int_encode`` (add target_system/component)."""
        return {
            "seq": self.seq,
            "frame": self.frame,
            "command": self.command,
            "current": self.current,
            "autocontinue": self.autocontinue,
            "param1": self.param1,
            "param2": self.param2,
            "param3": self.param3,
            "param4": self.param4,
            "x": self.x,
            "y": self.y,
            "z": self.z,
            "mission_type": self.mission_type,
        }

    def float_fields(self) -> dict[str, Any]:
        """Keyword arguments for ``mission_item_encode`` (legacy MISSION_ITEM: x, y in degrees for global frames)."""
        fields = self.int_fields()
        if self.is_global:
            fields["x"] = e7_to_deg(self.x)
            fields["y"] = e7_to_deg(self.y)
        else:
            fields["x"] = float(self.x)
            fields["y"] = float(self.y)
        return fields


def _float_coord_to_int(value: float, scale: int, command: int, field: str, result: MissionResult) -> int:
    if not math.isfinite(value):
        if command in POSITION_COMMANDS:
            raise MissionItemError(result, field, f"coordinate {value!r} is not finite")
        return 0
    scaled = int(round(value * scale))
    if not _INT32_MIN <= scaled <= _INT32_MAX:
        if command in POSITION_COMMANDS:
            raise MissionItemError(result, field, f"coordinate {value!r} out of range")
        return 0
    return scaled


def validate_item(item: MissionItem) -> MissionItem:
    """Check that the vehicle can fly ``item``; return it unchanged, or raise :class:`MissionItemError`.

    Checks, in this order, with the MAV_MISSION_RESULT of MAVLINK_REQUIREMENTS.md §4:
    mission_type is MISSION (else ERROR); the command is supported (UNSUPPORTED); the frame suits the
    command (UNSUPPORTED_FRAME); params 1-4 are finite or NaN (INVALID_PARAM1..4); for position items,
    |lat| <= 90 deg (INVALID_PARAM5_X), |lon| <= 180 deg (INVALID_PARAM6_Y) and z finite (INVALID_PARAM7).
    """
    if item.mission_type != MissionType.MISSION:
        raise MissionItemError(
            MissionResult.ERROR, "mission_type", f"item {item.seq}: mission_type {item.mission_type} is not MISSION (0)"
        )
    if item.seq < 0:
        raise MissionItemError(MissionResult.INVALID_SEQUENCE, "seq", f"seq {item.seq} is negative")
    if item.command not in SUPPORTED_COMMANDS:
        raise MissionItemError(
            MissionResult.UNSUPPORTED, "command", f"item {item.seq}: command {item.command} is not supported"
        )
    allowed_frames = GLOBAL_FRAMES if item.command in POSITION_COMMANDS else NO_POSITION_FRAMES
    if item.frame not in allowed_frames:
        raise MissionItemError(
            MissionResult.UNSUPPORTED_FRAME,
            "frame",
            f"item {item.seq}: frame {item.frame} not supported for command {item.command}"
            f" (allowed {sorted(allowed_frames)})",
        )
    for i, (value, result) in enumerate(
        zip((item.param1, item.param2, item.param3, item.param4), _PARAM_RESULTS, strict=True), start=1
    ):
        if math.isinf(value):
            raise MissionItemError(result, f"param{i}", f"item {item.seq}: param{i} = {value!r} (NaN = default is ok)")
    if item.command in POSITION_COMMANDS:
        if abs(item.x) > _LAT_LIMIT_E7:
            raise MissionItemError(
                MissionResult.INVALID_PARAM5_X, "x", f"item {item.seq}: latitude {item.x} degE7 outside +-90 deg"
            )
        if abs(item.y) > _LON_LIMIT_E7:
            raise MissionItemError(
                MissionResult.INVALID_PARAM6_Y, "y", f"item {item.seq}: longitude {item.y} degE7 outside +-180 deg"
            )
        if not math.isfinite(item.z):
            raise MissionItemError(MissionResult.INVALID_PARAM7, "z", f"item {item.seq}: altitude {item.z!r} m")
    return item
