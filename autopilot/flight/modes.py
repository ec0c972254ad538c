"""Flight modes and the MAVLink enums of the flight core: the one place they are defined.

Flight modes (issue 4) and how they appear on the wire:

- ``HEARTBEAT.custom_mode`` uses the PX4 layout (MAVLINK_REQUIREMENTS.md section 0.1):
  ``custom_mode = main_mode << 16 | sub_mode << 24``. Our modes map to PX4's as

  ========  ==========================  =========
  mode      PX4 main / sub              meaning
  ========  ==========================  =========
  READY     AUTO (4) / READY (1)        on the ground, not flying (disarmed, or armed and idle)
  TAKEOFF   AUTO (4) / TAKEOFF (2)      vertical climb to the takeoff altitude, then hold
  HOLD      AUTO (4) / LOITER (3)       hold a position (brakes smoothly first)
  MISSION   AUTO (4) / MISSION (4)      fly the uploaded mission
  RTL       AUTO (4) / RTL (5)          climb to the return altitude, fly home, land
  LAND      AUTO (4) / LAND (6)         descend and land where the vehicle is
  OFFBOARD  OFFBOARD (6) / 0            follow position/velocity setpoints from a companion or GCS
  ========  ==========================  =========

- ``MAV_CMD_DO_SET_MODE`` is accepted in the PX4 layout (p2 = main mode, p3 = sub mode) and with
  ArduCopter mode numbers (p2 = number, p3 = 0 or NaN), because MAVProxy and pymavlink send those to a
  ``MAV_AUTOPILOT_GENERIC`` vehicle (MAVLINK_REQUIREMENTS.md section 0.2). See :func:`decode_do_set_mode`.

  Unsupported on purpose: the PX4 manual main modes MANUAL (1), ALTCTL (2), POSCTL (3), ACRO (5),
  STABILIZED (7), RATTITUDE (8), and the AUTO sub modes RTGS (7), FOLLOW_TARGET (8), PRECLAND (9):
  this vehicle has no pilot stick input. The numbers 3, 5 and 6 collide with ArduCopter's AUTO, LOITER
  and RTL when p3 = 0; they are read as ArduCopter numbers, except that ``p2 = 6, p3 = 0`` (PX4 OFFBOARD,
  which MAVSDK's ``offboard.start()`` sends) means OFFBOARD while an offboard setpoint stream is live
  and ArduCopter RTL otherwise (PX4 itself refuses OFFBOARD without a live setpoint stream).

The MAVLink enums the core and the shell share (MAV_RESULT, MAV_LANDED_STATE, MAV_SEVERITY, and
MISSION_STATE, which :mod:`autopilot.mission.items` defines and this module re-exports) are IntEnums
with the values of MAVLink's common.xml. Pure: no pymavlink.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum, IntEnum

from autopilot.mission.items import MissionState

__all__ = [
    "ARDUCOPTER_MODES",
    "CommandReason",
    "CommandResult",
    "FlightMode",
    "MavLandedState",
    "MavResult",
    "MavSeverity",
    "MissionState",
    "PX4_MAIN_AUTO",
    "PX4_MAIN_OFFBOARD",
    "Px4AutoSub",
    "decode_do_set_mode",
    "decode_px4_custom_mode",
    "mode_from_arducopter",
    "mode_from_px4",
    "px4_custom_mode",
]


class FlightMode(Enum):
    """What the vehicle is doing; the value is the name (for scripts, logs and the CLI)."""

    READY = "READY"
    TAKEOFF = "TAKEOFF"
    HOLD = "HOLD"
    MISSION = "MISSION"
    RTL = "RTL"
    LAND = "LAND"
    OFFBOARD = "OFFBOARD"

    @classmethod
    def from_name(cls, name: str) -> FlightMode:
        """Case-insensitive lookup by name; raises ValueError listing the names."""
        try:
            return cls[name.strip().upper()]
        except KeyError:
            raise ValueError(f"unknown flight mode {name!r}; known: {', '.join(m.name for m in cls)}") from None

    @property
    def is_auto(self) -> bool:
        """True for the modes that fly themselves (MAV_MODE_FLAG_AUTO_ENABLED in HEARTBEAT.base_mode)."""
        return self in (FlightMode.TAKEOFF, FlightMode.MISSION, FlightMode.RTL, FlightMode.LAND)


# ---- PX4 custom_mode layout --------------------------------------------------------------------

PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6


class Px4AutoSub(IntEnum):
    """PX4's AUTO sub modes (``px4_custom_mode.h``) that this vehicle flies."""

    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6


_AUTO_SUB_OF: dict[FlightMode, Px4AutoSub] = {
    FlightMode.READY: Px4AutoSub.READY,
    FlightMode.TAKEOFF: Px4AutoSub.TAKEOFF,
    FlightMode.HOLD: Px4AutoSub.LOITER,
    FlightMode.MISSION: Px4AutoSub.MISSION,
    FlightMode.RTL: Px4AutoSub.RTL,
    FlightMode.LAND: Px4AutoSub.LAND,
}
_MODE_OF_AUTO_SUB: dict[int, FlightMode] = {int(sub): mode for mode, sub in _AUTO_SUB_OF.items()}


def px4_custom_mode(mode: FlightMode) -> int:
    """``HEARTBEAT.custom_mode`` for ``mode`` in the PX4 layout (``main << 16 | sub << 24``)."""
    if mode is FlightMode.OFFBOARD:
        return PX4_MAIN_OFFBOARD << 16
    return PX4_MAIN_AUTO << 16 | int(_AUTO_SUB_OF[mode]) << 24


def decode_px4_custom_mode(custom_mode: int) -> tuple[int, int]:
    """(main_mode, sub_mode) of a PX4-layout ``custom_mode``."""
    if not 0 <= custom_mode <= 0xFFFFFFFF:
        raise ValueError(f"custom_mode {custom_mode!r} is not a uint32")
    return (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF


def mode_from_px4(main: int, sub: int) -> FlightMode | None:
    """The flight mode of PX4 (main, sub), or None when this vehicle does not support it."""
    if main == PX4_MAIN_AUTO:
        return _MODE_OF_AUTO_SUB.get(sub)
    if main == PX4_MAIN_OFFBOARD and sub == 0:
        return FlightMode.OFFBOARD
    return None


ARDUCOPTER_MODES: dict[int, FlightMode] = {
    3: FlightMode.MISSION,  # AUTO
    4: FlightMode.HOLD,  # GUIDED (a reposition target is flown with DO_REPOSITION)
    5: FlightMode.HOLD,  # LOITER
    6: FlightMode.RTL,  # RTL
    9: FlightMode.LAND,  # LAND
    17: FlightMode.HOLD,  # BRAKE
}
"""ArduCopter mode numbers (``mode_mapping_acm``) this vehicle maps to its own modes."""


def mode_from_arducopter(number: int) -> FlightMode | None:
    """The flight mode for an ArduCopter mode number, or None when unsupported (STABILIZE, ACRO, ...)."""
    return ARDUCOPTER_MODES.get(number)


def _as_int(value: float) -> int | None:
    """A DO_SET_MODE param as an integer; None for NaN (= not given). Raises for non-integral values."""
    if math.isnan(value):
        return None
    if not math.isfinite(value) or value != int(value):
        raise ValueError(f"DO_SET_MODE parameter {value!r} is not an integer")
    return int(value)


def decode_do_set_mode(param1: float, param2: float, param3: float, offboard_stream_live: bool = False
                       ) -> FlightMode | None:
    """The mode a ``MAV_CMD_DO_SET_MODE`` (176) asks for, or None when unsupported (ACK UNSUPPORTED/DENIED).

    ``param1`` is the MAV_MODE base mode: the CUSTOM_MODE_ENABLED bit (1) must be set (MAVSDK sends 1 or
    129, MAVProxy 1); a command without it asks for a base-mode-only change, which this vehicle does not
    do. ``param2``/``param3``: PX4 main/sub mode when ``param3`` is 1..8 (or ``param2`` is 6 with a live
    offboard stream), else an ArduCopter mode number in ``param2`` (``param3`` 0 or NaN). Raises
    ValueError for non-integral params.
    """
    base = _as_int(param1)
    if base is None or not base & 1:
        return None
    main = _as_int(param2)
    sub = _as_int(param3)
    if main is None:
        return None
    if sub is not None and sub != 0:
        return mode_from_px4(main, sub)
    if main == PX4_MAIN_OFFBOARD and offboard_stream_live:
        return FlightMode.OFFBOARD
    return mode_from_arducopter(main)


# ---- MAVLink enums (common.xml) ----------------------------------------------------------------

class MavResult(IntEnum):
    """MAV_RESULT: the ``result`` of a COMMAND_ACK."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6
    COMMAND_LONG_ONLY = 7
    COMMAND_INT_ONLY = 8
    COMMAND_UNSUPPORTED_MAV_FRAME = 9


class MavLandedState(IntEnum):
    """MAV_LANDED_STATE: ``EXTENDED_SYS_STATE.landed_state`` (MAVSDK counts TAKEOFF and LANDING as in air)."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class MavSeverity(IntEnum):
    """MAV_SEVERITY: ``STATUSTEXT.severity`` (0 is the most severe)."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


class CommandReason(Enum):
    """Why a command had the result it had: what code branches on (never on the text)."""

    NONE = "none"
    """Done as asked."""
    # accepted, nothing (more) to do: duplicates are idempotent (MAVLINK_REQUIREMENTS.md section 3)
    ALREADY_ARMED = "already armed"
    ALREADY_DISARMED = "already disarmed"
    ALREADY_TAKING_OFF = "already taking off"
    ALREADY_LANDED = "already landed"
    ALREADY_LANDING = "already landing"
    ALREADY_RETURNING = "already returning"
    ALREADY_HOLDING = "already holding"
    ALREADY_OFFBOARD = "already in offboard"
    MISSION_ALREADY_RUNNING = "mission already running"
    MISSION_STARTS_WHEN_ARMED = "mission starts when armed"
    TAKEOFF_STARTS_WHEN_ARMED = "takeoff starts when armed"
    SPEED_UNCHANGED = "speed unchanged"
    # not now (TEMPORARILY_REJECTED) or not allowed (DENIED)
    NO_FRAME = "no simulator data yet"
    NOT_LANDED = "not landed"
    NO_GPS = "no 3D GPS fix"
    NO_HOME = "no home position"
    ESTIMATOR_NOT_READY = "estimator not ready"
    NOT_ARMED = "not armed"
    ARMED = "armed"
    IN_AIR = "in the air"
    ON_GROUND = "on the ground"
    NO_MISSION = "no mission"
    NO_SUCH_ITEM = "no such mission item"
    NO_OFFBOARD_STREAM = "no offboard setpoint stream"
    INVALID_ARGUMENT = "invalid argument"
    NOT_AVAILABLE = "not available"
    OUTSIDE_GEOFENCE = "outside the geofence"
    BATTERY_CRITICAL = "battery critical"
    MISSION_LEAVES_GEOFENCE = "the mission leaves the geofence"
    # failed / unsupported
    PLAN_FAILED = "cannot plan"
    UNSUPPORTED_COMMAND = "unsupported command"
    UNSUPPORTED_MODE = "unsupported mode"
    UNSUPPORTED_FRAME = "unsupported frame"


_NONE = CommandReason.NONE


@dataclass(frozen=True, slots=True)
class CommandResult:
    """The outcome of a command to the core: the MAV_RESULT for the COMMAND_ACK, why (an enum, for code) and a
    text for people (STATUSTEXT, logs; "" when there is nothing to say)."""

    result: MavResult
    reason: CommandReason = _NONE
    text: str = ""

    @property
    def accepted(self) -> bool:
        return self.result is MavResult.ACCEPTED

    @classmethod
    def ok(cls, reason: CommandReason = _NONE, text: str = "") -> CommandResult:
        return cls(MavResult.ACCEPTED, reason, text or ("" if reason is _NONE else reason.value))

    @classmethod
    def denied(cls, reason: CommandReason, text: str = "") -> CommandResult:
        return cls(MavResult.DENIED, reason, text)

    @classmethod
    def rejected(cls, reason: CommandReason, text: str = "") -> CommandResult:
        """TEMPORARILY_REJECTED: valid, but not now (e.g. arming checks not yet passing)."""
        return cls(MavResult.TEMPORARILY_REJECTED, reason, text)

    @classmethod
    def failed(cls, reason: CommandReason, text: str = "") -> CommandResult:
        return cls(MavResult.FAILED, reason, text)

    @classmethod
    def unsupported(cls, reason: CommandReason, text: str = "") -> CommandResult:
        return cls(MavResult.UNSUPPORTED, reason, text)
