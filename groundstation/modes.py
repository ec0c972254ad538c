"""Flight-mode names <-> HEARTBEAT.custom_mode and DO_SET_MODE parameters; pure.

Two layouts, chosen by the vehicle's ``HEARTBEAT.autopilot`` (as MAVSDK and QGroundControl do;
MAVLINK_REQUIREMENTS.md §0):
  - GENERIC (0) and PX4 (12) vehicles: PX4's ``custom_mode = main_mode << 16 | sub_mode << 24``, main modes
    MANUAL 1, ALTCTL 2, POSCTL 3, AUTO 4, ACRO 5, OFFBOARD 6, STABILIZED 7, RATTITUDE 8; AUTO sub-modes
    READY 1, TAKEOFF 2, LOITER (shown as HOLD) 3, MISSION 4, RTL 5, LAND 6, RTGS 7, FOLLOW_TARGET 8,
    PRECLAND 9. DO_SET_MODE: param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 = main, param3 = sub.
  - ArduPilot (3) vehicles: ``custom_mode`` is the mode number of the vehicle type's table (ArduCopter for a
    multirotor: STABILIZE 0, GUIDED 4, LOITER 5, AUTO 3, RTL 6, LAND 9, ...). The table is pymavlink's
    (``mavutil.mode_mapping_bynumber``), passed in by the caller so this module stays free of mavutil.
    DO_SET_MODE: param1 = CUSTOM_MODE_ENABLED, param2 = mode number, param3 = 0.

The CLI's mode names (``mode NAME``): READY, TAKEOFF, HOLD (alias LOITER), MISSION (alias AUTO), RTL,
LAND, OFFBOARD; for an ArduPilot vehicle also every name of its own table (e.g. STABILIZE, ALT_HOLD).

Imports: the standard library only.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

MAV_AUTOPILOT_GENERIC = 0
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_SAFETY_ARMED = 128

PX4_MAIN_MODES: dict[int, str] = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD",
                                  7: "STABILIZED", 8: "RATTITUDE"}
PX4_AUTO_SUB_MODES: dict[int, str] = {1: "READY", 2: "TAKEOFF", 3: "HOLD", 4: "MISSION", 5: "RTL", 6: "LAND",
                                      7: "RTGS", 8: "FOLLOW_TARGET", 9: "PRECLAND"}
PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6

CLI_MODE_NAMES = ("READY", "TAKEOFF", "HOLD", "MISSION", "RTL", "LAND", "OFFBOARD")
MODE_ALIASES = {"LOITER": "HOLD", "AUTO": "MISSION", "POSHOLD": "HOLD", "RETURN": "RTL", "GUIDED": "OFFBOARD"}

# CLI names -> ArduCopter mode names (pymavlink's table names) for an ArduPilot vehicle.
_ARDUPILOT_NAME = {"HOLD": "LOITER", "MISSION": "AUTO", "RTL": "RTL", "LAND": "LAND", "OFFBOARD": "GUIDED",
                   "TAKEOFF": "GUIDED"}


class ModeError(ValueError):
    """A mode name the vehicle's layout cannot express."""


@dataclass(frozen=True)
class SetModeParams:
    """DO_SET_MODE (176) params 1-3."""

    base_mode: float
    custom_mode: float
    custom_sub_mode: float


def px4_custom_mode(main: int, sub: int = 0) -> int:
    return (main & 0xFF) << 16 | (sub & 0xFF) << 24


def decode_px4(custom_mode: int) -> str:
    """Mode name of a PX4-layout custom_mode; ``UNKNOWN(<value>)`` for what the layout does not name."""
    main = (custom_mode >> 16) & 0xFF
    sub = (custom_mode >> 24) & 0xFF
    if main == PX4_MAIN_AUTO:
        name = PX4_AUTO_SUB_MODES.get(sub)
        return name if name is not None else f"AUTO({sub})"
    name = PX4_MAIN_MODES.get(main)
    return name if name is not None else f"UNKNOWN({custom_mode})"


def decode_mode(autopilot: int, base_mode: int, custom_mode: int,
                ardupilot_modes: Mapping[int, str] | None = None) -> str:
    """The mode name a HEARTBEAT reports (``ardupilot_modes``: number -> name for an ArduPilot vehicle's type)."""
    if not base_mode & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and custom_mode == 0:
        return f"BASE_MODE({base_mode})"
    if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA:
        if ardupilot_modes and custom_mode in ardupilot_modes:
            return ardupilot_modes[custom_mode]
        return f"MODE({custom_mode})"
    return decode_px4(custom_mode)


def canonical_name(name: str) -> str:
    upper = name.strip().upper()
    return MODE_ALIASES.get(upper, upper)


def set_mode_params(name: str, autopilot: int, armed: bool = False,
                    ardupilot_modes_by_name: Mapping[str, int] | None = None) -> SetModeParams:
    """DO_SET_MODE params for mode ``name`` on a vehicle with this HEARTBEAT.autopilot; ModeError if unknown.

    param1 carries CUSTOM_MODE_ENABLED, plus SAFETY_ARMED when the vehicle is armed (as MAVSDK sends it).
    """
    base = float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (MAV_MODE_FLAG_SAFETY_ARMED if armed else 0))
    upper = name.strip().upper()
    if autopilot == MAV_AUTOPILOT_ARDUPILOTMEGA:
        table = ardupilot_modes_by_name or {}
        ap_name = upper if upper in table else _ARDUPILOT_NAME.get(canonical_name(upper), upper)
        if ap_name not in table:
            names = ", ".join(sorted(table)) or "(no mode table for this vehicle type)"
            raise ModeError(f"mode {name!r} is not an ArduPilot mode of this vehicle; modes: {names}")
        return SetModeParams(base, float(table[ap_name]), 0.0)
    canonical = canonical_name(upper)
    if canonical == "OFFBOARD":
        return SetModeParams(base, float(PX4_MAIN_OFFBOARD), 0.0)
    subs = {v: k for k, v in PX4_AUTO_SUB_MODES.items()}
    if canonical in subs:
        return SetModeParams(base, float(PX4_MAIN_AUTO), float(subs[canonical]))
    mains = {v: k for k, v in PX4_MAIN_MODES.items() if v != "AUTO"}
    if canonical in mains:
        return SetModeParams(base, float(mains[canonical]), 0.0)
    raise ModeError(f"unknown mode {name!r}: use one of {', '.join(CLI_MODE_NAMES)} "
                    f"(aliases: {', '.join(f'{k}={v}' for k, v in MODE_ALIASES.items())})")
