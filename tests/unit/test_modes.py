"""Flight modes on the wire: the PX4 custom_mode layout, ArduCopter numbers, DO_SET_MODE, and the MAVLink enums."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.flight.modes import (
    CommandReason,
    CommandResult,
    FlightMode,
    MavLandedState,
    MavResult,
    MavSeverity,
    MissionState,
    decode_do_set_mode,
    decode_px4_custom_mode,
    mode_from_arducopter,
    mode_from_px4,
    px4_custom_mode,
)


@pytest.mark.parametrize("mode", list(FlightMode))
def test_px4_custom_mode_round_trips(mode: FlightMode) -> None:
    main, sub = decode_px4_custom_mode(px4_custom_mode(mode))
    assert mode_from_px4(main, sub) is mode


def test_px4_layout_values() -> None:
    # MAVLINK_REQUIREMENTS.md section 0.1: main << 16 | sub << 24, AUTO = 4
    assert px4_custom_mode(FlightMode.MISSION) == 4 << 16 | 4 << 24
    assert px4_custom_mode(FlightMode.READY) == 4 << 16 | 1 << 24
    assert px4_custom_mode(FlightMode.HOLD) == 4 << 16 | 3 << 24
    assert px4_custom_mode(FlightMode.RTL) == 4 << 16 | 5 << 24
    assert px4_custom_mode(FlightMode.OFFBOARD) == 6 << 16
    assert px4_custom_mode(FlightMode.TAKEOFF) == 17039360 + (1 << 24)  # MAVProxy shows 4/1 as Mode(17039360)
    assert len({px4_custom_mode(m) for m in FlightMode}) == len(FlightMode)


def test_unsupported_px4_modes_map_to_none() -> None:
    for main in (1, 2, 3, 5, 7, 8):  # MANUAL, ALTCTL, POSCTL, ACRO, STABILIZED, RATTITUDE
        assert mode_from_px4(main, 0) is None
    assert mode_from_px4(4, 7) is None  # AUTO RTGS
    assert mode_from_px4(4, 0) is None
    with pytest.raises(ValueError):
        decode_px4_custom_mode(-1)


def test_arducopter_numbers() -> None:
    assert mode_from_arducopter(3) is FlightMode.MISSION
    assert mode_from_arducopter(6) is FlightMode.RTL
    assert mode_from_arducopter(9) is FlightMode.LAND
    for hold in (4, 5, 17):
        assert mode_from_arducopter(hold) is FlightMode.HOLD
    for unsupported in (0, 1, 2, 16):  # STABILIZE, ACRO, ALT_HOLD, POSHOLD
        assert mode_from_arducopter(unsupported) is None


def test_do_set_mode_as_mavsdk_and_mavproxy_send_it() -> None:
    nan = math.nan
    assert decode_do_set_mode(129, 4, 4) is FlightMode.MISSION  # MAVSDK start_mission (armed)
    assert decode_do_set_mode(129, 4, 5) is FlightMode.RTL  # MAVSDK return_to_launch
    assert decode_do_set_mode(1, 4, 3) is FlightMode.HOLD  # MAVSDK hold
    assert decode_do_set_mode(1, 4, 2) is FlightMode.TAKEOFF
    assert decode_do_set_mode(1, 3, 0) is FlightMode.MISSION  # MAVProxy "mode AUTO"
    assert decode_do_set_mode(1, 9, nan) is FlightMode.LAND
    assert decode_do_set_mode(1, 6, 0) is FlightMode.RTL  # ArduCopter RTL ...
    assert decode_do_set_mode(1, 6, 0, offboard_stream_live=True) is FlightMode.OFFBOARD  # ... or PX4 OFFBOARD
    assert decode_do_set_mode(0, 4, 4) is None  # no CUSTOM_MODE_ENABLED bit
    assert decode_do_set_mode(nan, 4, 4) is None
    assert decode_do_set_mode(1, 0, 0) is None  # STABILIZE
    assert decode_do_set_mode(1, 3, 1) is None  # PX4 POSCTL
    with pytest.raises(ValueError, match="integer"):
        decode_do_set_mode(1, 4.5, 0)


def test_flight_mode_names() -> None:
    assert FlightMode.from_name("mission") is FlightMode.MISSION
    assert FlightMode.from_name(" Rtl ") is FlightMode.RTL
    with pytest.raises(ValueError, match="READY"):
        FlightMode.from_name("POSCTL")
    assert FlightMode.MISSION.is_auto and not FlightMode.HOLD.is_auto


def test_enums_match_mavlink_common() -> None:
    for name in ("ACCEPTED", "TEMPORARILY_REJECTED", "DENIED", "UNSUPPORTED", "FAILED", "IN_PROGRESS",
                 "COMMAND_LONG_ONLY", "COMMAND_INT_ONLY"):
        assert MavResult[name] == getattr(mavlink, f"MAV_RESULT_{name}")
    # newer than pymavlink 2.4.50's common.xml: MAV_RESULT_CANCELLED = 6, COMMAND_UNSUPPORTED_MAV_FRAME = 9
    assert MavResult.CANCELLED == 6 and MavResult.COMMAND_UNSUPPORTED_MAV_FRAME == 9
    for name in ("UNDEFINED", "ON_GROUND", "IN_AIR", "TAKEOFF", "LANDING"):
        assert MavLandedState[name] == getattr(mavlink, f"MAV_LANDED_STATE_{name}")
    for name in ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING", "NOTICE", "INFO", "DEBUG"):
        assert MavSeverity[name] == getattr(mavlink, f"MAV_SEVERITY_{name}")
    for name in ("NO_MISSION", "NOT_STARTED", "ACTIVE", "PAUSED", "COMPLETE"):
        assert MissionState[name] == getattr(mavlink, f"MISSION_STATE_{name}")


def test_command_result() -> None:
    assert CommandResult.ok().accepted
    r = CommandResult.denied(CommandReason.IN_AIR, "disarm denied: in the air")
    assert not r.accepted and r.result is MavResult.DENIED and r.reason is CommandReason.IN_AIR
    assert r.text == "disarm denied: in the air"
    assert CommandResult.rejected(CommandReason.NO_GPS).result is MavResult.TEMPORARILY_REJECTED
    assert CommandResult.ok(CommandReason.ALREADY_ARMED).text == "already armed"
