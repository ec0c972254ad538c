"""FENCE_STATUS, the SYS_STATUS geofence bits and BATTERY_STATUS.charge_state from a telemetry snapshot."""

from __future__ import annotations

from pymavlink.dialects.v20 import common as m2

from autopilot.flight.geofence import FenceStatus
from autopilot.mission.fence import Breach
from autopilot.shell.telemetry import MessageFactory, Snapshot

GF = m2.MAV_SYS_STATUS_GEOFENCE


def sys_status_bits(fence: FenceStatus | None) -> tuple[bool, bool, bool]:
    msg = MessageFactory(1, 1).sys_status(Snapshot(None, None, True, fence=fence))
    return (bool(msg.onboard_control_sensors_present & GF), bool(msg.onboard_control_sensors_enabled & GF),
            bool(msg.onboard_control_sensors_health & GF))


def test_no_fence_is_healthy_and_absent() -> None:
    assert sys_status_bits(None) == (False, False, True)
    assert sys_status_bits(FenceStatus(0, 0, Breach.NONE, 0, False, True)) == (False, False, True)
    assert MessageFactory(1, 1).fence_status(Snapshot(None, None, True)) is None


def test_fence_enabled_breached_and_disabled_bits() -> None:
    assert sys_status_bits(FenceStatus(0, 0, Breach.NONE, 0, True, True)) == (True, True, True)
    assert sys_status_bits(FenceStatus(1, 1, Breach.BOUNDARY, 1200, True, True)) == (True, True, False)
    assert sys_status_bits(FenceStatus(0, 1, Breach.BOUNDARY, 1200, True, False)) == (True, False, True)


def test_fence_status_fields() -> None:
    msg = MessageFactory(1, 1).fence_status(Snapshot(None, None, True,
                                                     fence=FenceStatus(1, 3, Breach.MAX_ALT, 98765, True, True)))
    assert msg is not None
    assert (msg.breach_status, msg.breach_count, msg.breach_type, msg.breach_time) == (1, 3, 2, 98765)
    packed = msg.pack(m2.MAVLink(None, 1, 1))
    assert m2.MAVLink(None).parse_char(packed).get_type() == "FENCE_STATUS"
