"""Failsafes and the geofence with real processes (issue 10, SAFETY.md acceptance checks 1-9).

GCS loss gives Hold, then RTL after COM_FAIL_ACT_T; battery LOW warns, CRITICAL returns, EMERGENCY lands; a
polygon fence 50 m around home and a reposition 80 m beyond it: FENCE_STATUS reports the breach within 0.5 s
(simulated) of the crossing, the vehicle holds, the overshoot is at most 10 m; a maximum-altitude breach;
DO_FENCE_ENABLE 0 and nothing happens; arming refused outside the fence; rally points round-trip identical
and RTL lands within 3 m of the nearest; an invalid fence is refused and the old one kept; a mission leaving
the fence is refused with the item named; no failsafe flapping over 600 s simulated at --speed 10.

Positions are LOCAL_POSITION_NED (the truth estimator, EST_SOURCE 0, so they are the simulator's truth);
times are the vehicle's time_boot_ms (simulated time).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import pytest
from failsafe_helpers import (
    SUB_HOLD,
    SUB_LAND,
    SUB_RTL,
    Item,
    arm_and_take_off,
    circle,
    download,
    e7,
    latlon,
    polygon,
    rally_point,
    reposition,
    same,
    set_param,
    square,
    upload,
    wait_armable,
)
from pymavlink.dialects.v20 import common as m2
from stack import GcsClient, Stack, armed, px4_sub_mode

FENCE, RALLY, MISSION = m2.MAV_MISSION_TYPE_FENCE, m2.MAV_MISSION_TYPE_RALLY, m2.MAV_MISSION_TYPE_MISSION


def texts_until(c: GcsClient, needle: str, timeout_s: float) -> Any:
    return c.recv("STATUSTEXT", timeout_s, cond=lambda m: needle.lower() in m.text.lower())


def fast_position(c: GcsClient, hz: float = 100.0) -> None:
    """LOCAL_POSITION_NED at ``hz`` (wall clock): 10 samples per simulated second at --speed 10."""
    c.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [m2.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 1e6 / hz])


# ---- GCS link loss -------------------------------------------------------------------------------
def test_gcs_loss_holds_then_returns_and_regained_keeps_the_mode(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        set_param(c, "COM_DL_LOSS_T", 2.0)     # wall clock
        set_param(c, "NAV_DLL_ACT", 2.0)       # RTL
        set_param(c, "COM_FAIL_ACT_T", 5.0)    # simulated
        arm_and_take_off(c, 5.0)
        assert reposition(c, 60.0, 0.0, 5.0).result == m2.MAV_RESULT_ACCEPTED
        fast_position(c)
        # GIVEN only a companion's heartbeats (type ONBOARD_CONTROLLER): they must not count as a GCS
        c.heartbeat = lambda: c.mav.heartbeat_send(m2.MAV_TYPE_ONBOARD_CONTROLLER,  # type: ignore[method-assign]
                                                   m2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        t_ms: dict[str, int] = {}
        last_ms = 0
        lost_texts = 0
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and "rtl" not in t_ms:
            msg = c.recv(["LOCAL_POSITION_NED", "STATUSTEXT", "HEARTBEAT"], 1.0)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "LOCAL_POSITION_NED":
                last_ms = msg.time_boot_ms
            elif kind == "STATUSTEXT":
                if "ground station lost" in msg.text:
                    lost_texts += 1
                if "Hold 5 s, then RTL" in msg.text:
                    t_ms["hold"] = last_ms
            elif msg.get_srcComponent() == 1 and px4_sub_mode(msg) == SUB_RTL:
                t_ms["rtl"] = last_ms
        assert lost_texts == 1 and "hold" in t_ms and "rtl" in t_ms, (lost_texts, t_ms)
        assert abs((t_ms["rtl"] - t_ms["hold"]) / 1000.0 - 5.0) <= 0.5, t_ms
        # WHEN the GCS heartbeats come back: "regained" once, and the vehicle keeps returning
        c.heartbeat = lambda: GcsClient.heartbeat(c)  # type: ignore[method-assign]
        c.heartbeat()
        assert texts_until(c, "regained", 3.0) is not None
        modes = {px4_sub_mode(h) for h in c.messages(2.0, "HEARTBEAT") if h.get_srcComponent() == 1}
        assert modes <= {SUB_RTL, SUB_LAND}, modes
        assert c.wait_heartbeat(lambda h: not armed(h), timeout_s=120.0) is not None, "no landing after RTL"
        assert "ground station lost" not in "".join(m.text for m in c.messages(1.0, "STATUSTEXT"))


def test_gcs_loss_on_a_disarmed_vehicle_changes_nothing(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        set_param(c, "COM_DL_LOSS_T", 1.0)
        set_param(c, "NAV_DLL_ACT", 2.0)
        wait_armable(c)
        c.heartbeat = lambda: c.mav.param_request_read_send(1, 1, b"NAV_DLL_ACT", -1)  # type: ignore[method-assign]
        assert texts_until(c, "ground station lost", 10.0) is not None
        modes = {(px4_sub_mode(h), armed(h)) for h in c.messages(3.0, "HEARTBEAT") if h.get_srcComponent() == 1}
        assert modes == {(1, False)}, modes   # READY, disarmed


@pytest.mark.timeout(1200)   # 60 s wall at 10x on an idle machine; several times that on a loaded one
def test_no_failsafe_flapping_over_600_s_at_speed_10(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        set_param(c, "COM_DL_LOSS_T", 5.0)
        set_param(c, "NAV_DLL_ACT", 2.0)
        set_param(c, "SIM_BAT_DRAIN", 0.0)
        arm_and_take_off(c, 3.0)
        first = c.recv("LOCAL_POSITION_NED", 5.0)
        assert first is not None
        texts: list[str] = []
        modes: set[int] = set()
        last_ms = first.time_boot_ms
        while last_ms - first.time_boot_ms < 600_000:   # the GcsClient heartbeats at 1 Hz wall clock
            msg = c.recv(["STATUSTEXT", "HEARTBEAT", "LOCAL_POSITION_NED"], 5.0)
            assert msg is not None, "telemetry stopped"
            if msg.get_type() == "STATUSTEXT":
                texts.append(msg.text)
            elif msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1:
                modes.add(px4_sub_mode(msg))
            elif msg.get_type() == "LOCAL_POSITION_NED":
                last_ms = msg.time_boot_ms
        assert not [t for t in texts if "lost" in t or "Failsafe" in t], texts
        assert modes == {SUB_HOLD}, modes


# ---- battery --------------------------------------------------------------------------------------
def test_battery_low_warns_critical_returns_emergency_lands(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        set_param(c, "COM_LOW_BAT_ACT", 3.0)   # RTL at critical, land at emergency
        set_param(c, "COM_FAIL_ACT_T", 2.0)
        arm_and_take_off(c, 5.0)
        assert reposition(c, 60.0, 0.0, 5.0).result == m2.MAV_RESULT_ACCEPTED
        c.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [m2.MAVLINK_MSG_ID_BATTERY_STATUS, 50_000])  # 20 Hz wall
        # GIVEN 20 % left, drawn 3x faster than the model (about 0.7 %/s in a hover)
        set_param(c, "SIM_BAT_START", 20.0)
        set_param(c, "SIM_BAT_DRAIN", 3.0)
        states: list[tuple[int, int]] = []     # (charge_state, remaining %) at each change
        modes: list[int] = []
        texts: list[str] = []
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and SUB_LAND not in modes:
            msg = c.recv(["BATTERY_STATUS", "HEARTBEAT", "STATUSTEXT"], 2.0)
            if msg is None:
                continue
            if msg.get_type() == "BATTERY_STATUS":
                if not states or states[-1][0] != msg.charge_state:
                    states.append((msg.charge_state, msg.battery_remaining))
            elif msg.get_type() == "STATUSTEXT":
                texts.append(msg.text)
            elif msg.get_srcComponent() == 1 and (not modes or modes[-1] != px4_sub_mode(msg)):
                modes.append(px4_sub_mode(msg))
        for msg in c.messages(1.0, "BATTERY_STATUS"):   # the EMERGENCY sample may follow the LAND heartbeat
            if states[-1][0] != msg.charge_state:
                states.append((msg.charge_state, msg.battery_remaining))
        kinds = [s for s, _ in states]
        assert kinds == sorted(kinds) and {2, 3, 4} <= set(kinds), states
        for level, threshold in ((2, 15), (3, 7), (4, 5)):
            at = next(pct for s, pct in states if s == level)
            assert threshold - 1 <= at <= threshold, (level, at, states)
        assert any("Low battery" in t for t in texts) and any("Critical battery" in t for t in texts), texts
        assert modes[-2:] == [SUB_RTL, SUB_LAND], modes
        # raising the charge while armed changes neither the level nor the mode
        set_param(c, "SIM_BAT_START", 100.0)
        st_msg = c.recv("BATTERY_STATUS", 3.0)
        assert st_msg is not None and st_msg.charge_state == 4 and st_msg.battery_remaining > 50
        hb = c.wait_heartbeat()
        assert hb is not None and (px4_sub_mode(hb) == SUB_LAND or not armed(hb))


# ---- geofence -------------------------------------------------------------------------------------
def fly_out(c: GcsClient, north_m: float, alt_m: float, seconds_sim: float) -> list[Any]:
    """Reposition to ``north_m``; the LOCAL_POSITION_NED, FENCE_STATUS, HEARTBEAT and STATUSTEXT that follow."""
    fast_position(c)
    assert reposition(c, north_m, 0.0, alt_m).result == m2.MAV_RESULT_ACCEPTED
    out: list[Any] = []
    start = None
    deadline = time.monotonic() + 240.0   # wall clock: generous, the machine may be loaded
    while time.monotonic() < deadline:
        msg = c.recv(["LOCAL_POSITION_NED", "FENCE_STATUS", "HEARTBEAT", "STATUSTEXT"], 2.0)
        if msg is None:
            continue
        out.append(msg)
        if msg.get_type() == "LOCAL_POSITION_NED":
            start = msg.time_boot_ms if start is None else start
            if msg.time_boot_ms - start > seconds_sim * 1000:
                break
    return out


def crossing_ms(samples: list[Any], limit: float, axis: str = "x") -> float:
    """When the position first passed ``limit`` (interpolated between samples)."""
    prev = None
    for m in samples:
        v = getattr(m, axis) if axis == "x" else -m.z
        if v > limit and prev is not None:
            pv = getattr(prev, axis) if axis == "x" else -prev.z
            f = (limit - pv) / (v - pv)
            return float(prev.time_boot_ms + f * (m.time_boot_ms - prev.time_boot_ms))
        prev = m
    raise AssertionError("the position never passed the limit")


def test_polygon_fence_breach_holds_within_half_a_second_and_10_m(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        assert upload(c, square(50.0), FENCE) == m2.MAV_MISSION_ACCEPTED
        set_param(c, "GF_ACTION", 2.0)     # Hold
        set_param(c, "GF_PREDICT", 0.0)    # act on the actual crossing (the figure asked for)
        set_param(c, "MPC_XY_CRUISE", 4.0)
        arm_and_take_off(c, 5.0)
        before = c.recv("FENCE_STATUS", 5.0)
        assert before is not None and before.breach_status == 0
        got = fly_out(c, 130.0, 5.0, 30.0)
        pos = [m for m in got if m.get_type() == "LOCAL_POSITION_NED"]
        fs = [m for m in got if m.get_type() == "FENCE_STATUS" and m.breach_status == 1]
        crossed = crossing_ms(pos, 50.0)
        assert fs, "no FENCE_STATUS breach"
        assert fs[0].breach_type == m2.FENCE_BREACH_BOUNDARY and fs[0].breach_count == before.breach_count + 1
        # breach_time is whole ms and the crossing is interpolated between telemetry samples; the fence is checked
        # around home, LOCAL_POSITION_NED is around the EKF origin (home is set from the estimate, a few dm away):
        # at 4 m/s that is up to about 0.2 s of slack before the crossing
        assert -250.0 <= fs[0].breach_time - crossed <= 500.0, (fs[0].breach_time, crossed)
        texts = [m for m in got if m.get_type() == "STATUSTEXT" and "Geofence" in m.text]
        assert texts and texts[0].severity <= m2.MAV_SEVERITY_CRITICAL, [m.text for m in texts]
        overshoot = max(m.x for m in pos) - 50.0
        assert 0.0 < overshoot <= 10.0, overshoot
        assert abs(pos[-1].vx) < 0.3 and pos[-1].x < 60.0   # holding, not flying on to 130 m
        modes = [px4_sub_mode(m) for m in got if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
        assert modes[-1] == SUB_HOLD


def test_predicted_breach_stops_before_the_fence(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        assert upload(c, square(50.0), FENCE) == m2.MAV_MISSION_ACCEPTED
        set_param(c, "GF_PREDICT", 1.0)
        arm_and_take_off(c, 5.0)
        got = fly_out(c, 130.0, 5.0, 60.0)
        pos = [m for m in got if m.get_type() == "LOCAL_POSITION_NED"]
        assert max(m.x for m in pos) <= 51.0, max(m.x for m in pos)
        assert any(m.get_type() == "STATUSTEXT" and "predicted" in m.text for m in got)


def test_max_altitude_breach(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        set_param(c, "GF_MAX_VER_DIST", 10.0)
        set_param(c, "GF_PREDICT", 0.0)
        arm_and_take_off(c, 5.0)
        got = fly_out(c, 0.0, 25.0, 40.0)
        pos = [m for m in got if m.get_type() == "LOCAL_POSITION_NED"]
        fs = [m for m in got if m.get_type() == "FENCE_STATUS" and m.breach_status == 1]
        assert fs and fs[0].breach_type == m2.FENCE_BREACH_MAXALT
        # (home vs the EKF origin, as above: home's height is a few cm off the origin's)
        assert -250.0 <= fs[0].breach_time - crossing_ms(pos, 10.0, axis="z") <= 500.0
        assert max(-m.z for m in pos) <= 12.0


def test_fence_disabled_does_nothing_and_arming_outside_is_refused(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        # a fence 100 m north that home is outside of: arming refused while it is enabled
        assert upload(c, square(30.0, north_m=100.0), FENCE) == m2.MAV_MISSION_ACCEPTED
        assert c.recv("HOME_POSITION", 30.0) is not None
        sys_status = c.recv("SYS_STATUS", 5.0)
        assert sys_status is not None and not sys_status.onboard_control_sensors_health & m2.MAV_SYS_STATUS_PREARM_CHECK
        ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [1])
        assert ack is not None and ack.result in (m2.MAV_RESULT_DENIED, m2.MAV_RESULT_TEMPORARILY_REJECTED), ack
        ack = c.command(m2.MAV_CMD_DO_FENCE_ENABLE, [0])
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        sys_status = c.recv("SYS_STATUS", 5.0)
        assert sys_status is not None and not sys_status.onboard_control_sensors_enabled & m2.MAV_SYS_STATUS_GEOFENCE
        # with the fence disabled, the home fence is flown through: nothing happens
        assert upload(c, square(50.0), FENCE) == m2.MAV_MISSION_ACCEPTED
        arm_and_take_off(c, 5.0)
        got = fly_out(c, 80.0, 5.0, 60.0)
        pos = [m for m in got if m.get_type() == "LOCAL_POSITION_NED"]
        assert pos[-1].x > 78.0, pos[-1].x
        assert not [m for m in got if m.get_type() == "FENCE_STATUS" and m.breach_status]
        assert not [m for m in got if m.get_type() == "STATUSTEXT" and "Geofence" in m.text]


def test_invalid_fence_is_refused_and_the_old_one_kept(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        good = [*square(50.0), circle(10.0, 10.0, 5.0, inclusion=False)]
        assert upload(c, good, FENCE) == m2.MAV_MISSION_ACCEPTED
        assert upload(c, [rally_point(20.0, 0.0, 10.0)], RALLY) == m2.MAV_MISSION_ACCEPTED
        mismatch = list(good)
        mismatch[2] = Item(mismatch[2].command, param1=5.0, x=mismatch[2].x, y=mismatch[2].y)
        two = polygon([(0.0, 0.0), (10.0, 0.0)])
        waypoint = [Item(m2.MAV_CMD_NAV_WAYPOINT, x=e7(latlon(5, 5)[0]), y=e7(latlon(5, 5)[1]), z=10.0)]
        for bad in (mismatch, two, [*good[:4], *waypoint]):
            result = upload(c, bad, FENCE)
            assert result != m2.MAV_MISSION_ACCEPTED
            text = c.recv("STATUSTEXT", 3.0, cond=lambda m: "item" in m.text)
            assert text is not None
        assert same(download(c, FENCE), good)
        assert len(download(c, RALLY)) == 1 and download(c, MISSION) == []
        # MISSION_CLEAR_ALL per type
        c.mav.mission_clear_all_send(c.target_system, 1, RALLY)
        assert c.recv("MISSION_ACK", 3.0, cond=lambda m: m.mission_type == RALLY) is not None
        assert download(c, RALLY) == [] and same(download(c, FENCE), good)


def test_mission_leaving_the_fence_is_refused_naming_the_item(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        assert upload(c, square(50.0), FENCE) == m2.MAV_MISSION_ACCEPTED
        inside, outside = latlon(30.0, 0.0), latlon(90.0, 0.0)
        mission = [Item(m2.MAV_CMD_NAV_TAKEOFF, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, z=5.0, autocontinue=1),
                   Item(m2.MAV_CMD_NAV_WAYPOINT, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x=e7(inside[0]),
                        y=e7(inside[1]), z=5.0, autocontinue=1),
                   Item(m2.MAV_CMD_NAV_WAYPOINT, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x=e7(outside[0]),
                        y=e7(outside[1]), z=5.0, autocontinue=1)]
        assert upload(c, mission, MISSION) != m2.MAV_MISSION_ACCEPTED
        text = c.recv("STATUSTEXT", 3.0, cond=lambda m: "item 2" in m.text)
        assert text is not None
        assert upload(c, mission[:2], MISSION) == m2.MAV_MISSION_ACCEPTED


# ---- rally points ---------------------------------------------------------------------------------
def test_rally_points_round_trip_and_rtl_lands_at_the_nearest(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        rally = [rally_point(40.0, 0.0, 8.0), rally_point(0.0, -150.0, 12.0)]
        assert upload(c, rally, RALLY) == m2.MAV_MISSION_ACCEPTED
        assert same(download(c, RALLY), rally)
        assert download(c, FENCE) == [] and download(c, MISSION) == []
        arm_and_take_off(c, 5.0)
        assert reposition(c, 30.0, 0.0, 5.0).result == m2.MAV_RESULT_ACCEPTED
        assert c.recv("LOCAL_POSITION_NED", 60.0, cond=lambda m: math.hypot(m.x - 30.0, m.y) < 1.0) is not None
        ack = c.command(m2.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        assert c.wait_heartbeat(lambda h: not armed(h), timeout_s=120.0) is not None, "no landing"
        pos = c.recv("LOCAL_POSITION_NED", 5.0)
        assert pos is not None and math.hypot(pos.x - 40.0, pos.y) <= 3.0, (pos.x, pos.y)

