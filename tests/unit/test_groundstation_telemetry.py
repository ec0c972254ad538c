"""The telemetry tracker turns MAVLink messages into an SI snapshot, for one system id only."""

from __future__ import annotations

from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from groundstation.telemetry import TelemetryTracker, snapshot_dict


def wire(msg_builder: str, *args: Any, sysid: int = 1, compid: int = 1) -> Any:
    """A message as it arrives: packed by a sender with (sysid, compid), decoded by a receiver."""
    sender = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    msg = getattr(sender, msg_builder + "_encode")(*args)
    return mavlink2.MAVLink(None).decode(bytearray(msg.pack(sender)))


def heartbeat(custom_mode: int, armed: bool, sysid: int = 1, compid: int = 1) -> Any:
    base = 1 | (128 if armed else 0)
    return wire("heartbeat", 2, 0, base, custom_mode, 4 if armed else 3, sysid=sysid, compid=compid)


def test_heartbeat_gives_mode_and_armed() -> None:
    t = TelemetryTracker(sysid=1)
    t.update(heartbeat(4 << 16 | 4 << 24, armed=True), now_s=10.0)
    s = t.snapshot(now_s=12.5)
    assert (s.mode, s.armed, s.autopilot, s.vehicle_type) == ("MISSION", True, 0, 2)
    assert s.heartbeat_age_s == pytest.approx(2.5)


def test_other_systems_and_components_are_ignored() -> None:
    t = TelemetryTracker(sysid=1)
    t.update(heartbeat(4 << 16 | 5 << 24, armed=True, sysid=2), now_s=1.0)
    t.update(heartbeat(4 << 16 | 5 << 24, armed=True, compid=190), now_s=1.0)
    assert t.snapshot().mode is None


def test_position_is_converted_to_si() -> None:
    t = TelemetryTracker(sysid=1)
    t.update(wire("global_position_int", 12345, 473977420, 85455940, 493500, 5500, 150, -200, -50, 9000), 1.0)
    p = t.snapshot().position
    assert p is not None
    assert (p.lat_deg, p.lon_deg, p.alt_amsl_m, p.alt_rel_m) == pytest.approx((47.397742, 8.545594, 493.5, 5.5))
    assert p.vel_ned_m_s == pytest.approx((1.5, -2.0, -0.5)) and p.heading_deg == 90.0


def test_landed_gps_battery_mission_home() -> None:
    t = TelemetryTracker(sysid=1)
    t.update(wire("extended_sys_state", 0, 2), 1.0)
    t.update(wire("gps_raw_int", 0, 3, 473977420, 85455940, 488000, 80, 120, 0, 0, 10), 1.0)
    volts = [3900, 3900, 3900] + [65535] * 7
    t.update(wire("battery_status", 0, 0, 3, 2500, volts, 150, -1, -1, 87), 1.0)
    t.update(wire("mission_current", 2, 6, 3, 0), 1.0)
    t.update(wire("mission_item_reached", 1), 1.0)
    t.update(wire("home_position", 473977420, 85455940, 488000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0), 1.0)
    s = t.snapshot()
    assert s.landed_name == "IN_AIR" and not s.on_ground
    assert s.gps is not None and (s.gps.fix_name, s.gps.satellites, s.gps.eph_m) == ("3D", 10, 0.8)
    assert s.battery is not None and s.battery.voltage_v == pytest.approx(11.7) and s.battery.remaining_pct == 87
    assert (s.mission.seq, s.mission.total, s.mission.state_name, s.mission.reached) == (2, 6, "ACTIVE",
                                                                                          frozenset({1}))
    assert not s.mission.complete
    assert s.home is not None and s.home.alt_amsl_m == 488.0


def test_mission_complete_by_state_or_by_last_item_reached() -> None:
    t = TelemetryTracker(sysid=1)
    t.update(wire("mission_current", 5, 6, 5, 0), 1.0)
    assert t.snapshot().mission.complete
    t = TelemetryTracker(sysid=1)
    t.update(wire("mission_current", 5, 6, 0, 0), 1.0)
    t.update(wire("mission_item_reached", 5), 1.0)
    assert t.snapshot().mission.complete


def test_sys_status_battery_is_used_without_battery_status() -> None:
    t = TelemetryTracker(sysid=1)
    present = health = 0x10000000
    t.update(wire("sys_status", present, present, health, 0, 11100, 120, 64, 0, 0, 0, 0, 0, 0), 1.0)
    s = t.snapshot()
    assert s.battery is not None and s.battery.voltage_v == pytest.approx(11.1) and s.battery.source == "SYS_STATUS"
    assert s.prearm_ok is True


def test_snapshot_dict_is_json_ready() -> None:
    import json

    t = TelemetryTracker(sysid=1)
    t.update(heartbeat(4 << 16 | 1 << 24, armed=False), 1.0)
    t.update(wire("statustext", 4, b"Arming denied: no GPS"), 1.0)
    d = snapshot_dict(t.snapshot(2.0))
    assert d["mode"] == "READY" and d["armed"] is False and d["status_texts"][0]["severity"] == "WARNING"
    json.dumps(d)


def test_fence_battery_level_and_failsafe_text() -> None:
    from groundstation.display import status_rows

    gf = mavlink2.MAV_SYS_STATUS_GEOFENCE
    t = TelemetryTracker(sysid=1)
    t.update(wire("sys_status", gf, gf, 0, 0, 7400, 100, 40, 0, 0, 0, 0, 0, 0), now_s=1.0)
    t.update(wire("fence_status", 1, 2, mavlink2.FENCE_BREACH_BOUNDARY, 12345, 0), now_s=1.0)
    t.update(wire("battery_status", 0, 0, 1, 32767, [7400] + [65535] * 9, 100, -1, -1, 6, 0,
                  mavlink2.MAV_BATTERY_CHARGE_STATE_CRITICAL), now_s=1.0)
    t.update(wire("statustext", 2, b"Failsafe: Battery critical: switching to RTL"), now_s=1.0)
    s = t.snapshot()
    assert s.fence is not None and (s.fence.present, s.fence.enabled, s.fence.healthy) == (True, True, False)
    assert (s.fence.breach_status, s.fence.breach_count, s.fence.breach_name) == (1, 2, "boundary")
    assert s.battery is not None and s.battery.charge_state_name == "CRITICAL"
    assert s.failsafe_text == "Failsafe: Battery critical: switching to RTL"
    rows = dict(status_rows(s))
    assert rows["fence"] == "enabled, BREACHED (boundary), 2 breaches"
    assert rows["battery"].endswith("CRITICAL")
    assert "Battery critical" in rows["failsafe"]
    d = snapshot_dict(s)
    assert d["fence"]["breach"] == "boundary" and d["battery"]["charge_state"] == "CRITICAL"
