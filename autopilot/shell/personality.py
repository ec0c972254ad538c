"""Who the vehicle says it is on MAVLink: the ``px4`` personality (default) or ``generic``.

A ground station picks its behaviour from ``HEARTBEAT.autopilot`` (SAFETY.md section 3, QGroundControl):

- ``px4``: ``MAV_AUTOPILOT_PX4``. QGroundControl loads its PX4 firmware plugin (``PX4FirmwarePlugin.cc``): a
  mode list, mode changes with the SET_MODE message (checked in the next HEARTBEAT: 1.3 s, three tries),
  guided actions (takeoff, land, RTL, go-to, pause) and the Start Mission slider. MAVSDK uses its PX4 paths
  (``MIS_TAKEOFF_ALT``, ``RTL_RETURN_ALT``, Hold before arming); MAVProxy and pymavlink decode the modes with
  their PX4 table (``mavutil.px4_map``) and send ``DO_SET_MODE(1, main, sub)``.
- ``generic``: ``MAV_AUTOPILOT_GENERIC``, the behaviour before the PX4 personality
  (MAVLINK_REQUIREMENTS.md section 0.1): QGroundControl shows no modes and refuses guided actions.

``custom_mode`` is in the PX4 layout in both (:mod:`autopilot.flight.modes`).

AUTOPILOT_VERSION (QGC ``InitialConnectStateMachine.cc`` ``_autopilotVersionRequestMessageHandler``; PX4 plugin
``_handleAutopilotVersion``):

- ``capabilities``: only bits that are true of this vehicle (:data:`BASE_CAPABILITIES`; MISSION_FENCE and
  MISSION_RALLY only when the mission protocol stores those lists, see :func:`capabilities`);
- ``flight_sw_version`` (``major<<24 | minor<<16 | patch<<8 | type``): on ``px4`` the PX4 release whose
  MAVLink interface and parameter meanings this vehicle follows (:data:`PX4_COMPAT_VERSION`, 1.15.0); QGC's
  PX4 plugin warns below 1.4.1 and also warns when the field is 0. On ``generic`` the project version;
- our own identity: ``flight_custom_version`` bytes 0-2 are the project version (patch, minor, major: QGC's
  PX4 plugin shows them as the "custom" firmware version), ``os_custom_version`` carries the ASCII tag
  :data:`IDENTITY_TAG`; ``vendor_id``/``product_id`` are 0 (no USB board, as PX4 SITL); ``uid`` is stable
  per system id.

The standard-modes messages (MAVLink ``development.xml``, which PX4 1.15 and QGC implement): AVAILABLE_MODES
(435) answers ``REQUEST_MESSAGE(435, index)`` one mode at a time (QGC ``StandardModes.cc`` asks for index 1,
2, ... until ``mode_index == number_modes``); QGC's PX4 plugin then lists only these modes, under these
names (the names of its own table, so that its pause/RTL/land/takeoff lookups match). CURRENT_MODE (436)
is streamed and sent on every mode change.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2
from pymavlink.dialects.v20 import development as mavlink_dev

from autopilot.flight.modes import FlightMode, px4_custom_mode

m2 = mavlink2

PROJECT_VERSION = (0, 1, 0)
"""major, minor, patch of quadpilot (pyproject.toml)."""
PX4_COMPAT_VERSION = (1, 15, 0)
"""The PX4 release whose MAVLink behaviour and parameter meanings the ``px4`` personality follows."""
QGC_MIN_PX4_VERSION = (1, 4, 1)
"""QGroundControl's PX4 plugin warns ("supports PX4 Pro firmware Version 1.4.1 and above") below this."""
FIRMWARE_VERSION_TYPE_DEV = m2.FIRMWARE_VERSION_TYPE_DEV
IDENTITY_TAG = b"quadpilt"
"""8 ASCII bytes in AUTOPILOT_VERSION.os_custom_version: this is quadpilot, not PX4."""

BASE_CAPABILITIES = (
    m2.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT  # legacy MISSION_ITEM accepted in uploads
    | m2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT  # every parameter is REAL32
    | m2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | m2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | m2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE  # REAL32 only: bytewise and C-cast are the same bytes
    | m2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | m2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | m2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)
"""What every build of this vehicle does. No FTP, no terrain, no flight termination, no compass calibration."""

MISSION_TYPE_CAPABILITY = {
    m2.MAV_MISSION_TYPE_FENCE: m2.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
    m2.MAV_MISSION_TYPE_RALLY: m2.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
}


def capabilities(stored_mission_types: frozenset[int] = frozenset({m2.MAV_MISSION_TYPE_MISSION})) -> int:
    """AUTOPILOT_VERSION.capabilities: :data:`BASE_CAPABILITIES` plus MISSION_FENCE / MISSION_RALLY for each
    list type the mission protocol stores (QGC downloads fence and rally only when these bits are set:
    ``GeoFenceManager::supported``, ``RallyPointManager::supported``)."""
    bits = BASE_CAPABILITIES
    for mission_type, bit in MISSION_TYPE_CAPABILITY.items():
        if mission_type in stored_mission_types:
            bits |= bit
    return bits


def encode_version(version: tuple[int, int, int], version_type: int = FIRMWARE_VERSION_TYPE_DEV) -> int:
    """``major<<24 | minor<<16 | patch<<8 | type`` (MAVLink AUTOPILOT_VERSION.flight_sw_version)."""
    major, minor, patch = version
    for name, v in (("major", major), ("minor", minor), ("patch", patch), ("type", version_type)):
        if not 0 <= v <= 255:
            raise ValueError(f"version {name} {v!r} is not a byte")
    return major << 24 | minor << 16 | patch << 8 | version_type


class Personality(enum.Enum):
    """The MAVLink identity (``--personality``); the value is the option's spelling."""

    PX4 = "px4"
    GENERIC = "generic"

    @classmethod
    def from_name(cls, name: str) -> Personality:
        try:
            return cls(name.strip().lower())
        except ValueError:
            raise ValueError(f"unknown personality {name!r}; choose one of "
                             f"{', '.join(p.value for p in cls)}") from None

    @property
    def mav_autopilot(self) -> int:
        """HEARTBEAT.autopilot."""
        return m2.MAV_AUTOPILOT_PX4 if self is Personality.PX4 else m2.MAV_AUTOPILOT_GENERIC

    @property
    def flight_sw_version(self) -> int:
        """AUTOPILOT_VERSION.flight_sw_version (see the module docstring)."""
        return encode_version(PX4_COMPAT_VERSION if self is Personality.PX4 else PROJECT_VERSION)

    @property
    def takeoff_long_alt_is_amsl(self) -> bool:
        """COMMAND_LONG NAV_TAKEOFF param7: AMSL as PX4 reads it (QGC's PX4 plugin ``guidedModeTakeoff`` sends the
        AMSL altitude), or above home (``generic``: MAVSDK's GENERIC path sends its relative takeoff altitude)."""
        return self is Personality.PX4


def flight_custom_version() -> list[int]:
    """AUTOPILOT_VERSION.flight_custom_version: the project version in bytes 0-2 (patch, minor, major)."""
    major, minor, patch = PROJECT_VERSION
    return [patch, minor, major, 0, 0, 0, 0, 0]


def os_custom_version() -> list[int]:
    return list(IDENTITY_TAG[:8].ljust(8, b"\0"))


# ---- standard modes ------------------------------------------------------------------------------

MODE_PROPERTY_ADVANCED = mavlink_dev.MAV_MODE_PROPERTY_ADVANCED
MODE_PROPERTY_NOT_USER_SELECTABLE = mavlink_dev.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE


@dataclass(frozen=True, slots=True)
class AvailableMode:
    """One AVAILABLE_MODES entry."""

    mode: FlightMode
    name: str
    """QGroundControl's PX4 name for the mode (``PX4FirmwarePlugin`` mode table), at most 34 characters."""
    standard_mode: int
    """MAV_STANDARD_MODE (0 = NON_STANDARD)."""
    properties: int = 0
    """MAV_MODE_PROPERTY bits."""

    @property
    def custom_mode(self) -> int:
        return px4_custom_mode(self.mode)


AVAILABLE_MODES: tuple[AvailableMode, ...] = (
    AvailableMode(FlightMode.HOLD, "Hold", m2.MAV_STANDARD_MODE_NON_STANDARD),
    AvailableMode(FlightMode.MISSION, "Mission", m2.MAV_STANDARD_MODE_MISSION),
    AvailableMode(FlightMode.RTL, "Return", m2.MAV_STANDARD_MODE_SAFE_RECOVERY),
    AvailableMode(FlightMode.LAND, "Land", m2.MAV_STANDARD_MODE_LAND),
    AvailableMode(FlightMode.TAKEOFF, "Takeoff", m2.MAV_STANDARD_MODE_TAKEOFF),
    AvailableMode(FlightMode.OFFBOARD, "Offboard", m2.MAV_STANDARD_MODE_NON_STANDARD, MODE_PROPERTY_ADVANCED),
    AvailableMode(FlightMode.READY, "Ready", m2.MAV_STANDARD_MODE_NON_STANDARD, MODE_PROPERTY_NOT_USER_SELECTABLE),
)
"""Every mode this vehicle flies, in AVAILABLE_MODES order (mode_index 1..7). PX4's manual modes (Manual,
Stabilized, Acro, Altitude, Position) are absent: there is no stick input."""

_STANDARD_OF = {m.mode: m.standard_mode for m in AVAILABLE_MODES}


def standard_mode_of(mode: FlightMode) -> int:
    """CURRENT_MODE.standard_mode of ``mode``."""
    return _STANDARD_OF.get(mode, m2.MAV_STANDARD_MODE_NON_STANDARD)


def available_modes_message(index: int) -> mavlink2.MAVLink_message | None:
    """AVAILABLE_MODES for ``mode_index`` ``index`` (1-based, as REQUEST_MESSAGE param2 gives it); None out of range."""
    if not 1 <= index <= len(AVAILABLE_MODES):
        return None
    m = AVAILABLE_MODES[index - 1]
    return mavlink_dev.MAVLink_available_modes_message(
        len(AVAILABLE_MODES), index, m.standard_mode, m.custom_mode, m.properties, m.name.encode("ascii"))


def current_mode_message(mode: FlightMode) -> mavlink2.MAVLink_message:
    """CURRENT_MODE: the mode flown now; ``intended_custom_mode`` 0 ("not supplied": the vehicle keeps no separate
    user intention, a failsafe's mode is simply the mode)."""
    return mavlink_dev.MAVLink_current_mode_message(standard_mode_of(mode), px4_custom_mode(mode), 0)


MSG_ID_AVAILABLE_MODES = mavlink_dev.MAVLINK_MSG_ID_AVAILABLE_MODES
MSG_ID_CURRENT_MODE = mavlink_dev.MAVLINK_MSG_ID_CURRENT_MODE
