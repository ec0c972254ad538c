"""QGroundControl's PX4 plugin flies the vehicle: :mod:`qgc_client` does what QGC does, step for step.

On the default ``px4`` personality: the initial connect sequence (AUTOPILOT_VERSION, AVAILABLE_MODES, component
information refused, every parameter and none of the setup ones missing, mission download, fence and rally
downloads exactly when their capability bits say so); then three flights as a person flies them in QGC's fly
view: guided takeoff (NAV_TAKEOFF with an AMSL altitude, then ARM: it climbs), go-to (DO_REPOSITION over
COMMAND_INT), pause (DO_REPOSITION with a NaN position: it holds), change altitude, RTL by mode (SET_MODE,
checked in the HEARTBEAT); a plan uploaded as QGC sends it (no home item) and started as the Start Mission slider does
(mode Mission, then ARM: it climbs first, flies every item, lands on the RTL item and disarms); takeoff then
Land by mode. ``generic`` keeps the old identity.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import development as dev
from qgc_client import (
    AUTO_LOITER,
    AUTO_MISSION,
    AUTO_RTL,
    MSG_COMPONENT_INFORMATION,
    MSG_COMPONENT_METADATA,
    InitialConnect,
    PlanItem,
    PlanManager,
    QgcClient,
)
from stack import Stack

HOME_LAT, HOME_LON, HOME_ALT_AMSL_M = 47.397742, 8.545594, 488.0
M_PER_DEG_LAT = 111_320.0
M_PER_DEG_LON = M_PER_DEG_LAT * math.cos(math.radians(HOME_LAT))
NAN = math.nan


def offset(north_m: float, east_m: float) -> tuple[float, float]:
    return HOME_LAT + north_m / M_PER_DEG_LAT, HOME_LON + east_m / M_PER_DEG_LON


def horizontal_m(q: QgcClient, lat: float, lon: float) -> float:
    return math.hypot((q.lat_deg - lat) * M_PER_DEG_LAT, (q.lon_deg - lon) * M_PER_DEG_LON)


def rel_alt_m(q: QgcClient) -> float:
    msg = q.recv("GLOBAL_POSITION_INT", 5.0)
    assert msg is not None
    return float(msg.relative_alt) * 1e-3


def connect(stack: Stack) -> QgcClient:
    q = QgcClient(f"udpout:127.0.0.1:{stack.gcs_port}", stack.sysid)
    InitialConnect(q).run()
    return q


def wait_landed_disarmed(q: QgcClient, timeout_s: float) -> None:
    assert q.wait_for(lambda: not q.armed and not q.flying, timeout_s), (q.flight_mode, q.landed_state)


def test_qgc_connect_sequence(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st:
        q = connect(st)
        try:
            r = q.report
            assert r.steps == ["autopilot_version", "standard_modes", "component_information", "parameters",
                               "mission", "geofence", "rally_points"]
            assert r.autopilot == dev.MAV_AUTOPILOT_PX4
            for bit in (dev.MAV_PROTOCOL_CAPABILITY_MAVLINK2, dev.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
                        dev.MAV_PROTOCOL_CAPABILITY_COMMAND_INT, dev.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT):
                assert r.capabilities & bit
            assert not r.version_warning and r.flight_sw_version >= (1, 4, 1)
            assert r.custom_version == (0, 1, 0)  # quadpilot's own version, in the custom version bytes
            assert [m.mode_name for m in r.available_modes][:5] == ["Hold", "Mission", "Return", "Land", "Takeoff"]
            assert q.mode_name(AUTO_RTL) == "Safe Recovery"  # QGC names the SAFE_RECOVERY standard mode so
            assert q.mode_name(AUTO_MISSION) == "Mission" and q.mode_name(AUTO_LOITER) == "Hold"
            assert "Position" not in q.modes.values()  # no manual modes offered
            assert r.comp_info_results == {MSG_COMPONENT_METADATA: dev.MAV_RESULT_UNSUPPORTED,
                                           MSG_COMPONENT_INFORMATION: dev.MAV_RESULT_UNSUPPORTED}
            assert r.param_count > 50 and len(r.params) == r.param_count
            assert r.missing_params == [] and r.setup_incomplete == []  # no popup, no setup pages
            for name in ("MIS_TAKEOFF_ALT", "RTL_RETURN_ALT", "NAV_DLL_ACT", "MPC_XY_VEL_MAX"):
                assert name in r.params
            assert r.plans[dev.MAV_MISSION_TYPE_MISSION] == []
            for mission_type, bit in ((dev.MAV_MISSION_TYPE_FENCE, dev.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE),
                                      (dev.MAV_MISSION_TYPE_RALLY, dev.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)):
                assert (mission_type in r.plans) == bool(r.capabilities & bit)  # downloaded only when capable
            assert q.wait_for(lambda: q.ready_to_fly is True, 20.0)  # SYS_STATUS PREARM_CHECK, enabled and healthy
            assert q.flight_mode == "Ready" and not q.flying
            _, unknown = q.request_message(12345)
            result, _ = q.request_message(12345)
            assert unknown is None and result == dev.MAV_RESULT_UNSUPPORTED
        finally:
            q.close()


def test_qgc_takeoff_goto_pause_rtl_then_takeoff_land(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st:
        q = connect(st)
        try:
            assert q.wait_for(lambda: q.ready_to_fly is True, 20.0)
            # GIVEN the vehicle disarmed on the ground; WHEN QGC's takeoff action (NAV_TAKEOFF AMSL, then ARM)
            ack = q.guided_takeoff(6.0)
            assert ack is not None and ack.result == dev.MAV_RESULT_ACCEPTED, ack
            assert q.wait_for(lambda: q.armed, 3.0)
            assert q.wait_for(lambda: q.flying, 10.0)  # EXTENDED_SYS_STATE: TAKEOFF / IN_AIR
            # THEN it climbs to 6 m and holds
            assert q.wait_for(lambda: q.flight_mode == "Hold", 30.0), q.flight_mode
            assert rel_alt_m(q) == pytest.approx(6.0, abs=1.0)
            # go-to 20 m north (COMMAND_INT DO_REPOSITION, frame GLOBAL, AMSL altitude)
            lat, lon = offset(20.0, 0.0)
            ack = q.goto(lat, lon)
            assert ack is not None and ack.result == dev.MAV_RESULT_ACCEPTED, ack
            assert q.wait_for(lambda: horizontal_m(q, lat, lon) < 1.0, 30.0), horizontal_m(q, lat, lon)
            # pause on the way back: it stops and holds where it is
            back = offset(-20.0, 0.0)
            ack = q.goto(*back)
            assert ack is not None and ack.result == dev.MAV_RESULT_ACCEPTED
            assert q.wait_for(lambda: horizontal_m(q, lat, lon) > 8.0, 30.0)
            ack = q.pause()
            assert ack is not None and ack.result == dev.MAV_RESULT_ACCEPTED, ack
            assert q.flight_mode == "Hold" or q.wait_for(lambda: q.flight_mode == "Hold", 2.0)
            stopped_at = (q.lat_deg, q.lon_deg)
            q.wait_for(lambda: False, 0.6)  # ~6 s simulated at --speed 10, telemetry read all along: braked
            assert horizontal_m(q, *stopped_at) < 6.0  # braking distance from cruise speed
            here = (q.lat_deg, q.lon_deg)
            q.wait_for(lambda: False, 1.0)  # ~10 s simulated
            assert horizontal_m(q, *here) < 1.0 and horizontal_m(q, *back) > 10.0  # held there, not gone on
            # change altitude (+3 m): pause, then DO_REPOSITION with a NaN position and the new AMSL altitude
            ack = q.change_altitude(3.0, HOME_ALT_AMSL_M, rel_alt_m(q))
            assert ack is not None and ack.result == dev.MAV_RESULT_ACCEPTED, ack
            assert q.wait_for(lambda: abs(rel_alt_m(q) - 9.0) < 0.5, 20.0), rel_alt_m(q)
            assert horizontal_m(q, *here) < 1.0
            # RTL by mode: flies home, lands, disarms
            assert q.rtl(), q.flight_mode
            wait_landed_disarmed(q, 90.0)
            assert horizontal_m(q, HOME_LAT, HOME_LON) < 2.0
            # takeoff again, then Land by mode
            ack = q.guided_takeoff(4.0)
            assert ack is not None and ack.result == dev.MAV_RESULT_ACCEPTED, ack
            assert q.wait_for(lambda: q.flight_mode == "Hold", 30.0), q.flight_mode
            assert rel_alt_m(q) == pytest.approx(4.0, abs=1.0)
            assert q.land(), q.flight_mode
            wait_landed_disarmed(q, 60.0)
        finally:
            q.close()


def qgc_plan() -> list[PlanItem]:
    """A plan as QGC's Plan view makes it (frame GLOBAL_RELATIVE_ALT, takeoff item at the launch point), without
    the home item the PX4 plugin never sends."""
    rel = dev.MAV_FRAME_GLOBAL_RELATIVE_ALT
    items = [PlanItem(dev.MAV_CMD_NAV_TAKEOFF, rel, (0, 0, 0, NAN, HOME_LAT, HOME_LON, 5.0))]
    for north, east in ((15.0, 0.0), (15.0, 15.0), (0.0, 15.0)):
        lat, lon = offset(north, east)
        items.append(PlanItem(dev.MAV_CMD_NAV_WAYPOINT, rel, (0, 0, 0, NAN, lat, lon, 6.0)))
    items.append(PlanItem(dev.MAV_CMD_NAV_RETURN_TO_LAUNCH, dev.MAV_FRAME_MISSION, (0, 0, 0, 0, 0, 0, 0)))
    return items


def test_qgc_plan_upload_and_start_mission_by_mode_then_arm(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st:
        q = connect(st)
        try:
            plan = qgc_plan()
            assert PlanManager(q, dev.MAV_MISSION_TYPE_MISSION).write(plan) == dev.MAV_MISSION_ACCEPTED
            down = PlanManager(q, dev.MAV_MISSION_TYPE_MISSION).load_from_vehicle()
            assert [(m.command, m.frame) for m in down] == [(p.command, p.frame) for p in plan]
            assert q.wait_for(lambda: q.ready_to_fly is True, 20.0)
            assert q.wait_for(lambda: q.landed_state == dev.MAV_LANDED_STATE_ON_GROUND, 5.0)
            landed_states: list[int] = [q.landed_state]
            # the Start Mission slider: mode Mission (SET_MODE, validated by HEARTBEAT), then ARM
            q.start_mission()
            assert q.armed and q.flight_mode == "Mission"
            reached: list[int] = []
            first_alts: list[float] = []
            deadline = time.monotonic() + 120.0
            while time.monotonic() < deadline and not (reached and not q.armed):
                msg = q.recv(["MISSION_ITEM_REACHED", "EXTENDED_SYS_STATE", "GLOBAL_POSITION_INT"], 2.0)
                if msg is None:
                    continue
                if msg.get_type() == "MISSION_ITEM_REACHED" and msg.seq not in reached:
                    reached.append(msg.seq)
                elif msg.get_type() == "EXTENDED_SYS_STATE" and msg.landed_state != landed_states[-1]:
                    landed_states.append(msg.landed_state)
                elif msg.get_type() == "GLOBAL_POSITION_INT" and not reached and msg.relative_alt > 1000:
                    first_alts.append(horizontal_m(q, HOME_LAT, HOME_LON))
            assert reached[:4] == [0, 1, 2, 3], reached
            assert not q.armed, "did not land and disarm on the RTL item"
            assert first_alts and max(first_alts) < 1.0  # it climbed above the launch point first
            assert landed_states[0] == landed_states[-1] == dev.MAV_LANDED_STATE_ON_GROUND
            assert dev.MAV_LANDED_STATE_IN_AIR in landed_states
            mc = q.recv("MISSION_CURRENT", 5.0)
            assert mc is not None and mc.mission_state == 5  # COMPLETE
        finally:
            q.close()


def test_generic_personality_keeps_the_old_identity(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10", autopilot_args=["--personality", "generic"]) as st:
        q = QgcClient(f"udpout:127.0.0.1:{st.gcs_port}", st.sysid)
        try:
            hb = q.recv("HEARTBEAT", 10.0, cond=lambda m: m.get_srcComponent() == 1)
            assert hb is not None and hb.autopilot == dev.MAV_AUTOPILOT_GENERIC
            result, ver = q.request_message(dev.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            assert result == dev.MAV_RESULT_ACCEPTED and ver is not None
            assert (ver.flight_sw_version >> 8) & 0xFFFFFF == 0x000100  # the project version, 0.1.0
        finally:
            q.close()
