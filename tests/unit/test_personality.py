"""The MAVLink identity: HEARTBEAT.autopilot, AUTOPILOT_VERSION fields and the standard-modes messages, packed and
parsed back with pymavlink (the development dialect, which has AVAILABLE_MODES and CURRENT_MODE)."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as m2
from pymavlink.dialects.v20 import development as dev

from autopilot.flight.modes import FlightMode, decode_px4_custom_mode, mode_from_px4, px4_custom_mode
from autopilot.shell.personality import (
    AVAILABLE_MODES,
    IDENTITY_TAG,
    PROJECT_VERSION,
    PX4_COMPAT_VERSION,
    QGC_MIN_PX4_VERSION,
    Personality,
    capabilities,
    encode_version,
)
from autopilot.shell.telemetry import MessageFactory, Snapshot


def roundtrip(msg: m2.MAVLink_message) -> m2.MAVLink_message:
    tx = m2.MAVLink(None, srcSystem=1, srcComponent=1)
    rx = dev.MAVLink(None)
    out = rx.parse_buffer(msg.pack(tx))
    assert out is not None and len(out) == 1
    return out[0]


def decode_version(v: int) -> tuple[int, int, int]:
    return (v >> 24) & 0xFF, (v >> 16) & 0xFF, (v >> 8) & 0xFF


EMPTY = Snapshot(status=None, gps=None, sim_alive=False)


@pytest.mark.parametrize(("personality", "autopilot"), [(Personality.PX4, m2.MAV_AUTOPILOT_PX4),
                                                         (Personality.GENERIC, m2.MAV_AUTOPILOT_GENERIC)])
def test_heartbeat_autopilot_field(personality: Personality, autopilot: int) -> None:
    hb = roundtrip(MessageFactory(1, 1, personality).heartbeat(EMPTY))
    assert hb.autopilot == autopilot and hb.type == m2.MAV_TYPE_QUADROTOR
    assert hb.custom_mode == px4_custom_mode(FlightMode.READY)


def test_px4_version_is_one_qgc_accepts_and_identity_is_ours() -> None:
    ver = roundtrip(MessageFactory(3, 1, Personality.PX4).autopilot_version())
    assert decode_version(ver.flight_sw_version) == PX4_COMPAT_VERSION
    assert decode_version(ver.flight_sw_version) >= QGC_MIN_PX4_VERSION
    major, minor, patch = PROJECT_VERSION
    assert list(ver.flight_custom_version[:3]) == [patch, minor, major]  # QGC's PX4 plugin: bytes 2, 1, 0
    assert bytes(ver.os_custom_version) == IDENTITY_TAG
    assert ver.uid != 0 and ver.uid == MessageFactory(3, 1, Personality.GENERIC).uid
    generic = roundtrip(MessageFactory(3, 1, Personality.GENERIC).autopilot_version())
    assert decode_version(generic.flight_sw_version) == PROJECT_VERSION


def test_capabilities_are_only_what_is_true() -> None:
    bits = capabilities()
    for bit in (m2.MAV_PROTOCOL_CAPABILITY_MAVLINK2, m2.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
                m2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT, m2.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT,
                m2.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT):
        assert bits & bit
    for bit in (m2.MAV_PROTOCOL_CAPABILITY_FTP, m2.MAV_PROTOCOL_CAPABILITY_TERRAIN,
                m2.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION, m2.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
                m2.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY):
        assert not bits & bit
    both = capabilities(frozenset({m2.MAV_MISSION_TYPE_MISSION, m2.MAV_MISSION_TYPE_FENCE, m2.MAV_MISSION_TYPE_RALLY}))
    assert both & m2.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE and both & m2.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY


def test_encode_version_rejects_non_bytes() -> None:
    assert encode_version((1, 15, 0), 255) == 0x010F00FF
    with pytest.raises(ValueError, match="minor"):
        encode_version((1, 300, 0))


def test_available_modes_one_by_index_as_qgc_asks() -> None:
    f = MessageFactory(1, 1)
    got = []
    index = 1
    while True:  # QGC StandardModes: request index 1, 2, ... until mode_index == number_modes
        msgs = f.build_requested(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, float(index), EMPTY)
        assert len(msgs) == 1
        m = roundtrip(msgs[0])
        assert m.mode_index == index and m.number_modes == len(AVAILABLE_MODES)
        got.append(m)
        if m.mode_index >= m.number_modes:
            break
        index += 1
    names = [m.mode_name for m in got]
    assert names == ["Hold", "Mission", "Return", "Land", "Takeoff", "Offboard", "Ready"]
    for m in got:  # every custom_mode decodes to a mode this vehicle flies
        assert mode_from_px4(*decode_px4_custom_mode(m.custom_mode)) is not None
    by_name = {m.mode_name: m for m in got}
    assert by_name["Mission"].standard_mode == m2.MAV_STANDARD_MODE_MISSION
    assert by_name["Return"].standard_mode == m2.MAV_STANDARD_MODE_SAFE_RECOVERY
    assert by_name["Ready"].properties & dev.MAV_MODE_PROPERTY_NOT_USER_SELECTABLE
    assert f.build_requested(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, 0.0, EMPTY)  # 0 = all of them
    assert len(f.build_requested(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, 0.0, EMPTY)) == len(AVAILABLE_MODES)
    assert f.build_requested(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, 99.0, EMPTY) == []
    assert f.build_requested(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, math.nan, EMPTY) == []


def test_current_mode_message() -> None:
    m = roundtrip(MessageFactory(1, 1).current_mode(EMPTY))
    assert m.custom_mode == px4_custom_mode(FlightMode.READY) and m.intended_custom_mode == 0
    assert m.standard_mode == m2.MAV_STANDARD_MODE_NON_STANDARD


def test_personality_from_name() -> None:
    assert Personality.from_name(" PX4 ") is Personality.PX4
    with pytest.raises(ValueError, match="px4, generic"):
        Personality.from_name("ardupilot")


def test_set_mode_message_decoding() -> None:
    from autopilot.shell.gcs import decode_set_mode

    custom = dev.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    armed_auto = custom | dev.MAV_MODE_FLAG_SAFETY_ARMED | dev.MAV_MODE_FLAG_AUTO_ENABLED  # QGC copies the HEARTBEAT's
    assert decode_set_mode(custom, px4_custom_mode(FlightMode.MISSION)) is FlightMode.MISSION
    assert decode_set_mode(armed_auto, px4_custom_mode(FlightMode.RTL)) is FlightMode.RTL
    assert decode_set_mode(custom, 6 << 16) is FlightMode.OFFBOARD
    assert decode_set_mode(custom, 3 << 16) is None  # PX4 POSCTL: no manual modes here
    assert decode_set_mode(0, px4_custom_mode(FlightMode.HOLD)) is None  # a base-mode-only change
