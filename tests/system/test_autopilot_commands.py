"""Flight commands over MAVLink, end to end: offboard setpoints (and their loss), DO_REPOSITION, RTL, MISSION_START,
REQUEST_PROTOCOL_VERSION; and a fuzzing ground station that must not crash the process or stall its heartbeat."""

from __future__ import annotations

import math
import random
import time
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as m2
from stack import GcsClient, Stack, armed, px4_sub_mode

POS_ONLY = 0b111000 | 0b111000000 | 2048  # ignore velocity, acceleration, yaw rate
HOME_LAT, HOME_LON = 47.397742, 8.545594
HOME_ALT_AMSL_M = 488.0


def wait_armable(c: GcsClient) -> None:
    assert c.recv("SYS_STATUS", 30.0, cond=lambda m: m.onboard_control_sensors_health
                  & m2.MAV_SYS_STATUS_PREARM_CHECK) is not None


def arm_and_take_off(c: GcsClient, alt_m: float) -> None:
    wait_armable(c)
    ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [1])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    ack = c.command(m2.MAV_CMD_NAV_TAKEOFF, [math.nan] * 6 + [HOME_ALT_AMSL_M + alt_m])  # PX4: p7 is AMSL
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    assert c.wait_heartbeat(lambda h: px4_sub_mode(h) == 3, timeout_s=60.0) is not None, "no HOLD after takeoff"


def near(msg: Any, target: tuple[float, float, float], tol_m: float) -> bool:
    return math.dist((msg.x, msg.y, msg.z), target) < tol_m


def test_offboard_setpoints_loss_reposition_and_rtl(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="10") as st, st.client() as c:
        arm_and_take_off(c, 3.0)
        # holding after the takeoff, the vehicle streams the setpoint it follows (as PX4 does)
        sp = c.recv("POSITION_TARGET_LOCAL_NED", 5.0)
        assert sp is not None and sp.coordinate_frame == m2.MAV_FRAME_LOCAL_NED
        # where the EKF put the vehicle on the ground (home): x, y within the GPS error, z within the baro's
        assert abs(sp.z + 3.0) < 0.3 and math.hypot(sp.x, sp.y) < 2.0 and math.hypot(sp.vx, sp.vy) < 0.05
        target = (4.0, 2.0, -4.0)

        def setpoint() -> None:
            c.mav.set_position_target_local_ned_send(0, 1, 1, m2.MAV_FRAME_LOCAL_NED, POS_ONLY, *target,
                                                     0, 0, 0, 0, 0, 0, 0.0, 0.0)

        for _ in range(5):
            setpoint()
            time.sleep(0.05)
        ack = c.command(m2.MAV_CMD_DO_SET_MODE, [129, 6, 0])  # what MAVSDK's offboard.start() sends
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        reached = False
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not reached:
            setpoint()
            msg = c.recv("LOCAL_POSITION_NED", 0.1)
            reached = msg is not None and near(msg, target, 0.5)
        assert reached, "offboard position setpoint not reached"
        hb = c.wait_heartbeat()
        assert hb is not None and hb.custom_mode == 6 << 16  # OFFBOARD
        # the setpoints stop: COM_OF_LOSS_T (1 s wall) later the vehicle holds (COM_OBL_ACT 0)
        assert c.recv("STATUSTEXT", 10.0, cond=lambda m: "Offboard" in m.text) is not None
        assert c.wait_heartbeat(lambda h: px4_sub_mode(h) == 3) is not None
        # DO_REPOSITION as MAVSDK's goto_location sends it: COMMAND_INT, global frame, relative altitude
        lat = HOME_LAT - 3.0 / 111_320.0
        ack = c.command_int(m2.MAV_CMD_DO_REPOSITION, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, [-1, 1, 0, math.nan],
                            round(lat * 1e7), round(HOME_LON * 1e7), 5.0)
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        msg = c.recv("LOCAL_POSITION_NED", 60.0, cond=lambda m: near(m, (-3.0, 0.0, -5.0), 0.5))
        assert msg is not None, "reposition target not reached"
        ack = c.command_int(m2.MAV_CMD_DO_REPOSITION, m2.MAV_FRAME_LOCAL_NED, [-1, 1, 0, 0], 0, 0, 5.0)
        assert ack is not None and ack.result == 9  # MAV_RESULT_COMMAND_UNSUPPORTED_MAV_FRAME
        ack = c.command(m2.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        assert c.wait_heartbeat(lambda h: px4_sub_mode(h) == 5) is not None
        hb = c.wait_heartbeat(lambda h: not armed(h), timeout_s=120.0)
        assert hb is not None, "no landing and auto-disarm after RTL"
        pos = c.recv("LOCAL_POSITION_NED", 5.0)
        assert pos is not None and math.hypot(pos.x, pos.y) < 1.0


def test_mission_start_command_and_set_current(tmp_path: Path) -> None:
    mission = tmp_path / "m.waypoints"
    mission.write_text("QGC WPL 110\n"
                       "0\t1\t3\t22\t0\t0\t0\t0\t0\t0\t3.000000\t1\n"
                       "1\t0\t3\t16\t0\t0\t0\t0\t47.397780\t8.545594\t3.000000\t1\n"
                       "2\t0\t3\t16\t0\t0\t0\t0\t47.397780\t8.545650\t3.000000\t1\n"
                       "3\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1\n")
    with Stack(tmp_path / "stack", speed="10", autopilot_args=["--mission", str(mission)]) as st, st.client() as c:
        cur = c.recv("MISSION_CURRENT", 10.0, cond=lambda m: m.total == 4)
        assert cur is not None and cur.mission_state == 2  # NOT_STARTED
        ack = c.command(m2.MAV_CMD_DO_SET_MISSION_CURRENT, [7])
        assert ack is not None and ack.result == m2.MAV_RESULT_DENIED
        ack = c.command(m2.MAV_CMD_DO_SET_MISSION_CURRENT, [1])
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        assert c.recv("MISSION_CURRENT", 5.0, cond=lambda m: m.seq == 1) is not None
        wait_armable(c)
        ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [1])
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        ack = c.command(m2.MAV_CMD_MISSION_START, [math.nan, math.nan])
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        reached = []
        for msg in c.messages(120.0, ["MISSION_ITEM_REACHED", "HEARTBEAT"]):
            if msg.get_type() == "MISSION_ITEM_REACHED":
                reached.append(msg.seq)
            elif msg.get_srcComponent() == 1 and not armed(msg) and reached:
                break
        assert reached[:3] == [1, 2, 3], reached
        done = c.recv("MISSION_CURRENT", 5.0)
        assert done is not None and done.mission_state == 5  # COMPLETE


def test_request_protocol_version(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="5") as st, st.client() as c:
        ack = c.command(m2.MAV_CMD_REQUEST_PROTOCOL_VERSION, [1])
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        # pymavlink 2.4.50 does not generate PROTOCOL_VERSION: it arrives as UNKNOWN_300 (header not decoded)
        msg = c.conn.recv_match(type="UNKNOWN_300", blocking=True, timeout=5.0)
        assert msg is not None, "no PROTOCOL_VERSION"
        buf = bytes(msg.get_msgbuf())
        crc = m2.x25crc(buf[1:-2])
        crc.accumulate(bytes([217]))  # PROTOCOL_VERSION's crc_extra
        assert crc.crc == buf[-2] | buf[-1] << 8
        payload = buf[10:10 + buf[1]].ljust(22, b"\x00")  # MAVLink 2 trims trailing zero bytes
        version, min_version, max_version = (int.from_bytes(payload[2 * i:2 * i + 2], "little") for i in range(3))
        assert (version, min_version, max_version) == (200, 100, 200)


def test_fuzzing_ground_station_cannot_crash_or_stall(tmp_path: Path) -> None:
    rng = random.Random(1234)
    specials = [math.nan, math.inf, -math.inf, 0.0, -1.0, 1e30, 21196.0]

    def f() -> float:
        return rng.choice(specials) if rng.random() < 0.4 else rng.uniform(-1e4, 1e4)

    def i(bits: int, signed: bool = False) -> int:
        v = rng.getrandbits(bits)
        return v - (1 << (bits - 1)) if signed else v

    with Stack(tmp_path, speed="5") as st, st.client() as c:
        mav = c.mav
        commands = [400, 176, 300, 22, 21, 20, 192, 178, 224, 193, 511, 510, 512, 519, 520, 410, 246, 31000]
        for _ in range(400):
            kind = rng.randrange(9)
            if kind == 0:
                mav.command_long_send(1, rng.choice([0, 1]), rng.choice(commands), i(8), *(f() for _ in range(7)))
            elif kind == 1:
                mav.command_int_send(1, 1, i(8), rng.choice(commands), 0, 0, *(f() for _ in range(4)),
                                     i(32, True), i(32, True), f())
            elif kind == 2:
                mav.set_position_target_local_ned_send(0, 1, 1, rng.choice([1, 7, 8, 9, 12]), i(16),
                                                       *(f() for _ in range(11)))
            elif kind == 3:
                mav.set_position_target_global_int_send(0, 1, 1, rng.choice([0, 3, 5, 6, 11]), i(16),
                                                        i(32, True), i(32, True), *(f() for _ in range(9)))
            elif kind == 4:
                mav.param_set_send(1, 1, rng.choice([b"MPC_XY_VEL_MAX", b"NOPE", b"X" * 16]), f(), rng.randrange(12))
            elif kind == 5:
                mav.mission_count_send(1, 1, i(16), rng.choice([0, 1, 2, 255]))
            elif kind == 6:
                mav.mission_item_int_send(1, 1, i(16), i(8), i(16), i(8), i(8), *(f() for _ in range(4)),
                                          i(32, True), i(32, True), f(), rng.choice([0, 1, 2]))
            elif kind == 7:
                mav.request_data_stream_send(1, 1, i(8), i(16), i(8))
            else:
                mav.timesync_send(i(64, True), i(64, True))
            if rng.random() < 0.05:
                time.sleep(0.01)
        beats = [m for m in c.messages(3.0, "HEARTBEAT") if m.get_srcComponent() == 1]
        assert len(beats) >= 2, "heartbeat stalled"
        ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [0, 21196])
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        ack = c.command(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION])
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        assert st.autopilot is not None and st.autopilot.poll() is None
        log = st.log_text()
        assert "error handling" not in log and "Traceback" not in log, log[-4000:]
