"""Flight-mode names <-> custom_mode: the PX4 layout for GENERIC/PX4 vehicles, ArduCopter numbers for ArduPilot."""

from __future__ import annotations

import pytest

from groundstation.modes import (
    MAV_AUTOPILOT_ARDUPILOTMEGA,
    MAV_AUTOPILOT_GENERIC,
    MAV_AUTOPILOT_PX4,
    ModeError,
    decode_mode,
    px4_custom_mode,
    set_mode_params,
)

CUSTOM = 1  # MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
ARDUCOPTER = {0: "STABILIZE", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL", 9: "LAND", 16: "POSHOLD"}


@pytest.mark.parametrize("sub,name", [(1, "READY"), (2, "TAKEOFF"), (3, "HOLD"), (4, "MISSION"), (5, "RTL"),
                                      (6, "LAND")])
def test_px4_auto_sub_modes_decode(sub: int, name: str) -> None:
    custom_mode = 4 << 16 | sub << 24
    assert decode_mode(MAV_AUTOPILOT_GENERIC, CUSTOM, custom_mode) == name
    assert decode_mode(MAV_AUTOPILOT_PX4, CUSTOM | 128, custom_mode) == name


def test_px4_layout_numbers() -> None:
    assert px4_custom_mode(4, 4) == 0x04040000 == 67371008
    assert px4_custom_mode(4, 1) == 17039360  # AUTO READY, as MAVProxy shows it: "Mode(17039360)"
    assert px4_custom_mode(6) == 6 << 16


def test_offboard_and_other_main_modes_decode() -> None:
    assert decode_mode(MAV_AUTOPILOT_GENERIC, CUSTOM, 6 << 16) == "OFFBOARD"
    assert decode_mode(MAV_AUTOPILOT_GENERIC, CUSTOM, 3 << 16) == "POSCTL"
    assert decode_mode(MAV_AUTOPILOT_GENERIC, CUSTOM, 4 << 16 | 77 << 24) == "AUTO(77)"
    assert decode_mode(MAV_AUTOPILOT_GENERIC, CUSTOM, 42 << 16).startswith("UNKNOWN")


def test_no_custom_mode_is_shown_as_base_mode() -> None:
    assert decode_mode(MAV_AUTOPILOT_GENERIC, 0, 0) == "BASE_MODE(0)"


def test_ardupilot_uses_its_table() -> None:
    assert decode_mode(MAV_AUTOPILOT_ARDUPILOTMEGA, CUSTOM, 3, ARDUCOPTER) == "AUTO"
    assert decode_mode(MAV_AUTOPILOT_ARDUPILOTMEGA, CUSTOM, 99, ARDUCOPTER) == "MODE(99)"


@pytest.mark.parametrize("name,main,sub", [("READY", 4, 1), ("TAKEOFF", 4, 2), ("HOLD", 4, 3), ("LOITER", 4, 3),
                                           ("MISSION", 4, 4), ("auto", 4, 4), ("RTL", 4, 5), ("LAND", 4, 6),
                                           ("OFFBOARD", 6, 0)])
def test_set_mode_px4_layout(name: str, main: int, sub: int) -> None:
    p = set_mode_params(name, MAV_AUTOPILOT_GENERIC)
    assert (p.base_mode, p.custom_mode, p.custom_sub_mode) == (1.0, float(main), float(sub))


def test_set_mode_carries_the_armed_flag_like_mavsdk() -> None:
    assert set_mode_params("MISSION", MAV_AUTOPILOT_GENERIC, armed=True).base_mode == 129.0


@pytest.mark.parametrize("name,number", [("MISSION", 3), ("AUTO", 3), ("RTL", 6), ("LAND", 9), ("HOLD", 5),
                                         ("LOITER", 5), ("OFFBOARD", 4), ("STABILIZE", 0), ("POSHOLD", 16)])
def test_set_mode_ardupilot_numbers(name: str, number: int) -> None:
    by_name = {v: k for k, v in ARDUCOPTER.items()}
    p = set_mode_params(name, MAV_AUTOPILOT_ARDUPILOTMEGA, ardupilot_modes_by_name=by_name)
    assert (p.custom_mode, p.custom_sub_mode) == (float(number), 0.0)


def test_unknown_mode_names_the_choices() -> None:
    with pytest.raises(ModeError, match="unknown mode 'FLIP'.*READY, TAKEOFF, HOLD"):
        set_mode_params("FLIP", MAV_AUTOPILOT_GENERIC)
    with pytest.raises(ModeError, match="not an ArduPilot mode"):
        set_mode_params("READY", MAV_AUTOPILOT_ARDUPILOTMEGA, ardupilot_modes_by_name={"AUTO": 3})
