"""The one command vocabulary of the flight core (issue 8, item 2).

Every way of commanding the vehicle decodes into one of these frozen records and goes through
:meth:`autopilot.flight.core.AutopilotCore.apply` (``apply(command, t_s) -> CommandResult``): MAVLink
COMMAND_LONG/COMMAND_INT and DO_SET_MODE in both layouts (:mod:`autopilot.shell.commands`), mission DO
items (the mission bridge issues :class:`ChangeSpeed` with ``source=MISSION``), scripts
(:mod:`autopilot.flight.script`, decoded at parse time) and failsafes (the commander issues
:class:`Hold`, :class:`Land`, :class:`ReturnToLaunch` with ``source=FAILSAFE``).

The result (:class:`~autopilot.flight.modes.CommandResult`) carries a MAV_RESULT, an enum reason
(:class:`~autopilot.flight.modes.CommandReason`) that code may branch on, and a human text for STATUSTEXT and
logs that code never branches on.

Pure: records only.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from autopilot.flight.modes import CommandReason, CommandResult, FlightMode
from autopilot.model.frames import Vec3
from autopilot.model.types import SpeedKind


class CommandSource(Enum):
    """Who issued a command (for logs, and for what differs: a mission's speed change keeps its leg)."""

    GCS = "gcs"
    SCRIPT = "script"
    MISSION = "mission"
    FAILSAFE = "failsafe"


_GCS = CommandSource.GCS


@dataclass(frozen=True, slots=True)
class OffboardTarget:
    """An OFFBOARD setpoint (SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT, converted by the shell to NED).

    ``pos_ned_m`` (m, NED around the EKF origin = the first frame's position) and/or ``vel_ned_m_s``
    (m/s, NED); None = not commanded (a type_mask bit set). With both, the velocity is a feed-forward to
    the position. ``yaw_rad`` None keeps the heading; ``yaw_rate_rad_s`` turns at that rate when no yaw
    is given. Limits (MPC_XY_VEL_MAX, MPC_Z_VEL_MAX_*, MPC_ACC_*) are applied by guidance.
    """

    pos_ned_m: Vec3 | None = None
    vel_ned_m_s: Vec3 | None = None
    yaw_rad: float | None = None
    yaw_rate_rad_s: float | None = None


@dataclass(frozen=True, slots=True)
class Arm:
    """Arm on the ground when the checks pass (landed, 3D GPS within 1 s, home)."""

    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class Disarm:
    """Disarm on the ground; in the air only with ``force`` (the motors stop)."""

    force: bool = False
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class Takeoff:
    """Climb here to ``alt_rel_m`` above home (None/NaN: MIS_TAKEOFF_ALT), then HOLD."""

    alt_rel_m: float | None = None
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class Land:
    """Descend and land here."""

    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class ReturnToLaunch:
    """Climb to RTL_RETURN_ALT (if lower), fly home, land."""

    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class Hold:
    """Hold the current position."""

    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class SetMode:
    """Switch to ``mode``; each mode has the rules of its command."""

    mode: FlightMode
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class StartMission:
    """Fly the mission from ``first_seq`` (None: resume where it was)."""

    first_seq: int | None = None
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class SetCurrentItem:
    """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT: fly to ``seq`` next."""

    seq: int
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class ChangeSpeed:
    """DO_CHANGE_SPEED: the ``kind`` speed (m/s); <= 0 or NaN leaves it unchanged; clipped to the maxima."""

    speed_m_s: float
    kind: SpeedKind = SpeedKind.HORIZONTAL
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class Reposition:
    """DO_REPOSITION: fly to a point, then HOLD. NaN lat/lon: here; None/NaN alt (AMSL): keep it."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float | None = None
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class SetOffboardTarget:
    """A new offboard setpoint (also marks the stream live, which OFFBOARD mode needs)."""

    target: OffboardTarget
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class SetController:
    """Select the controller by name (disarmed only)."""

    name: str
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class SetParam:
    """Set one parameter (scripts; the MAVLink parameter protocol writes the store itself)."""

    name: str
    value: float
    source: CommandSource = _GCS


@dataclass(frozen=True, slots=True)
class InjectFailure:
    """MAV_CMD_INJECT_FAILURE: a FAILURE_UNIT, a FAILURE_TYPE and an instance (:mod:`autopilot.hil.failure_injection`);
    refused unless SYS_FAILURE_EN = 1."""

    unit: int
    failure_type: int
    instance: int = 0


@dataclass(frozen=True, slots=True)
class EnableGeofence:
    """MAV_CMD_DO_FENCE_ENABLE: ``enabled`` False disables the geofence (no breach is reported or acted on)."""

    enabled: bool
    source: CommandSource = _GCS


Command = (Arm | Disarm | Takeoff | Land | ReturnToLaunch | Hold | SetMode | StartMission | SetCurrentItem
           | ChangeSpeed | Reposition | SetOffboardTarget | SetController | SetParam | InjectFailure
           | EnableGeofence)
"""Every command the flight core takes."""


__all__ = [
    "Arm",
    "ChangeSpeed",
    "Command",
    "CommandReason",
    "CommandResult",
    "CommandSource",
    "Disarm",
    "EnableGeofence",
    "Hold",
    "InjectFailure",
    "Land",
    "OffboardTarget",
    "Reposition",
    "ReturnToLaunch",
    "SetController",
    "SetCurrentItem",
    "SetMode",
    "SetOffboardTarget",
    "SetParam",
    "StartMission",
    "Takeoff",
]
