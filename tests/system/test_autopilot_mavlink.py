"""The autopilot process's MAVLink interface, driven by pymavlink ground stations (MAVLINK_REQUIREMENTS.md 1-3, 7).

Real processes on loopback: ``python -m sitl`` and ``python -m autopilot`` on free ports (tests/system/stack.py).
Most tests share one stack (module scope) and leave the vehicle as they found it (disarmed on the ground).
"""

from __future__ import annotations

import math
import socket
import struct
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import common as m2
from stack import GcsClient, Stack, armed, listener_port, px4_sub_mode, udp_listener

PX4_READY = 4 << 16 | 1 << 24


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    with Stack(tmp_path_factory.mktemp("mavlink"), speed="5") as st:
        yield st


@pytest.fixture
def gcs(stack: Stack) -> Iterator[GcsClient]:
    with stack.client() as c:
        assert c.wait_heartbeat() is not None, "no HEARTBEAT from the autopilot"
        yield c


def wait_armable(c: GcsClient, timeout_s: float = 20.0) -> None:
    """Until SYS_STATUS says PREARM_CHECK is healthy (GPS and home valid)."""
    msg = c.recv("SYS_STATUS", timeout_s,
                 cond=lambda m: m.onboard_control_sensors_health & m2.MAV_SYS_STATUS_PREARM_CHECK)
    assert msg is not None, "vehicle never became armable"


def test_heartbeat_identity_and_mavlink2(gcs: GcsClient) -> None:
    hb = gcs.wait_heartbeat()
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == m2.MAV_TYPE_QUADROTOR
    assert hb.autopilot == m2.MAV_AUTOPILOT_PX4  # the default personality (--personality generic: GENERIC)
    assert hb.base_mode & m2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not armed(hb)
    assert hb.custom_mode == PX4_READY
    assert hb.system_status == m2.MAV_STATE_STANDBY
    assert hb.get_msgbuf()[0] == 0xFD, "not MAVLink 2 on the wire"


def test_autopilot_version_capabilities(gcs: GcsClient) -> None:
    ack = gcs.command(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    assert (ack.target_system, ack.target_component) == (255, 190)
    ver = gcs.recv("AUTOPILOT_VERSION")
    assert ver is not None
    need = (m2.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | m2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
            | m2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT | m2.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
            | m2.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
    assert ver.capabilities & need == need
    lists = m2.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE | m2.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    assert ver.capabilities & lists == lists and not ver.capabilities & m2.MAV_PROTOCOL_CAPABILITY_FTP
    assert ver.uid != 0 and ver.flight_sw_version != 0
    ack = gcs.command(m2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, [1])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    again = gcs.recv("AUTOPILOT_VERSION")
    assert again is not None and again.uid == ver.uid


def test_telemetry_streams(gcs: GcsClient) -> None:
    wanted = {"GLOBAL_POSITION_INT", "ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "EXTENDED_SYS_STATE",
              "SYS_STATUS", "BATTERY_STATUS", "GPS_RAW_INT", "VFR_HUD", "HOME_POSITION", "MISSION_CURRENT"}
    seen: dict[str, object] = {}
    for msg in gcs.messages(6.0, sorted(wanted)):
        seen.setdefault(msg.get_type(), msg)
        if set(seen) == wanted:
            break
    assert set(seen) == wanted, f"missing {sorted(wanted - set(seen))}"
    gp = seen["GLOBAL_POSITION_INT"]
    assert abs(gp.lat * 1e-7 - 47.397742) < 1e-3 and abs(gp.lon * 1e-7 - 8.545594) < 1e-3  # type: ignore[attr-defined]
    st = seen["SYS_STATUS"]
    for bit in (m2.MAV_SYS_STATUS_SENSOR_3D_GYRO, m2.MAV_SYS_STATUS_SENSOR_3D_ACCEL, m2.MAV_SYS_STATUS_SENSOR_3D_MAG):
        assert st.onboard_control_sensors_present & bit  # type: ignore[attr-defined]
    # GPS is present (and healthy) once the EKF fuses it (PX4): after its checks have held 10 s of sim time
    gps = m2.MAV_SYS_STATUS_SENSOR_GPS
    fused = next((m for m in gcs.messages(30.0, ["SYS_STATUS"])
                  if m.onboard_control_sensors_present & gps and m.onboard_control_sensors_health & gps), None)
    assert fused is not None, "GPS never present and healthy in SYS_STATUS"
    est = gcs.recv("ESTIMATOR_STATUS", 5.0)
    assert est is not None and est.flags & m2.ESTIMATOR_POS_HORIZ_ABS and est.pos_horiz_accuracy > 0.0
    assert seen["EXTENDED_SYS_STATE"].landed_state == m2.MAV_LANDED_STATE_ON_GROUND  # type: ignore[attr-defined]
    assert seen["GPS_RAW_INT"].fix_type >= 3  # type: ignore[attr-defined]
    mc = seen["MISSION_CURRENT"]
    assert mc.mission_state in (1, 2)  # type: ignore[attr-defined]


def test_request_message_home_position(gcs: GcsClient) -> None:
    ack = None
    for _ in range(20):  # home is set once GPS is valid
        ack = gcs.command(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_HOME_POSITION])
        assert ack is not None
        if ack.result == m2.MAV_RESULT_ACCEPTED:
            break
        time.sleep(0.5)
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    home = gcs.recv("HOME_POSITION")
    assert home is not None and abs(home.latitude * 1e-7 - 47.397742) < 1e-4


def test_set_message_interval_disable_enable_default(gcs: GcsClient) -> None:
    att = m2.MAVLINK_MSG_ID_ATTITUDE
    ack = gcs.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [att, -1])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    gcs.recv("ATTITUDE", 0.3)  # drain one in flight
    assert gcs.recv("ATTITUDE", 1.5) is None, "ATTITUDE still streamed after -1"
    ack = gcs.command(m2.MAV_CMD_GET_MESSAGE_INTERVAL, [att])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    iv = gcs.recv("MESSAGE_INTERVAL", cond=lambda m: m.message_id == att)
    assert iv is not None and iv.interval_us == -1
    # 2 Hz: far fewer than the default 20 Hz in the same window
    ack = gcs.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [att, 500_000])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    n = sum(1 for _ in gcs.messages(3.0, "ATTITUDE"))
    assert 2 <= n <= 10, n
    ack = gcs.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [att, 0])  # back to the default
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    n = sum(1 for _ in gcs.messages(2.0, "ATTITUDE"))
    assert n >= 20, n
    # a stream that is off by default
    ack = gcs.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [m2.MAVLINK_MSG_ID_SYSTEM_TIME, 200_000])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    assert gcs.recv("SYSTEM_TIME", 3.0) is not None
    ack = gcs.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [m2.MAVLINK_MSG_ID_SYSTEM_TIME, -1])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    ack = gcs.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [12345, 100_000])  # no such stream
    assert ack is not None and ack.result == m2.MAV_RESULT_DENIED


def test_stream_rates_are_per_link(stack: Stack, gcs: GcsClient) -> None:
    ack = gcs.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [m2.MAVLINK_MSG_ID_VFR_HUD, -1])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    try:
        with stack.client(source_system=254) as other:
            assert other.recv("VFR_HUD", 3.0) is not None, "another link's rates changed"
    finally:
        gcs.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [m2.MAVLINK_MSG_ID_VFR_HUD, 0])


def test_unknown_command_unsupported(gcs: GcsClient) -> None:
    ack = gcs.command(31999, [1, 2, 3])
    assert ack is not None and ack.result == m2.MAV_RESULT_UNSUPPORTED
    ack = gcs.command(m2.MAV_CMD_DO_MOTOR_TEST, [1, 0, 0.1, 1])
    assert ack is not None and ack.result == m2.MAV_RESULT_UNSUPPORTED


def test_one_ack_per_command_and_duplicates(gcs: GcsClient) -> None:
    # five different commands, one ACK each
    cmds = [m2.MAV_CMD_REQUEST_MESSAGE, m2.MAV_CMD_DO_CHANGE_SPEED, 31998, m2.MAV_CMD_GET_MESSAGE_INTERVAL,
            m2.MAV_CMD_NAV_RETURN_TO_LAUNCH]
    gcs.command_long(cmds[0], [m2.MAVLINK_MSG_ID_HEARTBEAT])
    gcs.command_long(cmds[1], [1, -1, -1])
    gcs.command_long(cmds[2])
    gcs.command_long(cmds[3], [m2.MAVLINK_MSG_ID_ATTITUDE])
    gcs.command_long(cmds[4])  # on the ground: DENIED, still one ACK
    acks = [m for m in gcs.messages(2.5, "COMMAND_ACK")]
    assert sorted(a.command for a in acks) == sorted(cmds), [(a.command, a.result) for a in acks]
    # the same command three times (MAVSDK resends with confirmation 0 or counting up): three ACKs, same result,
    # and the vehicle ends up in the same state as after one
    for conf in (0, 0, 1):
        gcs.command_long(m2.MAV_CMD_DO_SET_MODE, [1, 4, 3], confirmation=conf)  # HOLD: denied disarmed
    acks = [m for m in gcs.messages(2.5, "COMMAND_ACK")]
    assert len(acks) == 3 and len({a.result for a in acks}) == 1, [(a.command, a.result) for a in acks]


def test_commands_for_other_systems_and_components_ignored(gcs: GcsClient) -> None:
    gcs.command_long(m2.MAV_CMD_COMPONENT_ARM_DISARM, [1], target_system=99)
    gcs.command_long(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION], target_component=100)
    assert gcs.recv("COMMAND_ACK", 1.5) is None
    hb = gcs.wait_heartbeat()
    assert not armed(hb)


def test_ping_and_timesync(gcs: GcsClient) -> None:
    gcs.mav.ping_send(123456789, 42, 0, 0)
    pong = gcs.recv("PING", cond=lambda m: m.seq == 42)
    assert pong is not None and pong.time_usec == 123456789
    assert (pong.target_system, pong.target_component) == (255, 190)
    gcs.mav.timesync_send(0, 987654321)
    ts = gcs.recv("TIMESYNC", cond=lambda m: m.ts1 == 987654321)
    assert ts is not None and ts.tc1 > 0
    att = gcs.recv("ATTITUDE")
    assert att is not None
    # our TIMESYNC clock is simulated time, like every other time field (within a couple of seconds)
    assert abs(ts.tc1 * 1e-9 - att.time_boot_ms * 1e-3) < 5.0


def test_garbage_and_bad_crc_ignored(stack: Stack, gcs: GcsClient) -> None:
    wait_armable(gcs)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        target = ("127.0.0.1", stack.gcs_port)
        sock.sendto(b"\x00\xff garbage \xfd\x09\x00\x00" + bytes(range(256)), target)
        sock.sendto(b"\xfd" * 300, target)
        arm = m2.MAVLink_command_long_message(1, 1, m2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        packer = m2.MAVLink(None, 255, 190)
        good = bytearray(arm.pack(packer))
        bad = bytes(good[:-2]) + struct.pack("<H", (struct.unpack("<H", good[-2:])[0] ^ 0x5A5A))
        for _ in range(3):
            sock.sendto(bad, target)
        sock.sendto(bytes(good[:12]), target)  # truncated
    finally:
        sock.close()
    assert gcs.recv("COMMAND_ACK", 1.5) is None, "a bad-CRC command was acknowledged"
    for _ in range(2):
        hb = gcs.wait_heartbeat()
        assert hb is not None and not armed(hb), "a bad-CRC ARM armed the vehicle"
    ack = gcs.command(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_HEARTBEAT])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    # a datagram that ends in the middle of a frame must not swallow the next datagram's frames
    gcs.conn.write(bytes(good[:9]))
    ack = gcs.command(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_HEARTBEAT])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    assert "Traceback" not in stack.log_text()


def test_two_ground_stations_each_answered_on_its_own_link(stack: Stack, gcs: GcsClient) -> None:
    with stack.client(source_system=254, source_component=0) as other:
        assert other.wait_heartbeat() is not None
        gcs.command_long(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION])
        other.command_long(m2.MAV_CMD_GET_MESSAGE_INTERVAL, [m2.MAVLINK_MSG_ID_ATTITUDE])
        a = gcs.recv("COMMAND_ACK")
        b = other.recv("COMMAND_ACK")
        assert a is not None and a.command == m2.MAV_CMD_REQUEST_MESSAGE and a.target_system == 255
        assert b is not None and b.command == m2.MAV_CMD_GET_MESSAGE_INTERVAL and b.target_system == 254
        assert other.recv("MESSAGE_INTERVAL") is not None
        late = list(gcs.messages(1.0, ["COMMAND_ACK", "MESSAGE_INTERVAL"]))
        assert late == [], f"the other station's replies reached this one: {late}"
        assert other.recv("COMMAND_ACK", 1.0) is None


def test_mode_change_by_px4_and_arducopter_numbers(gcs: GcsClient) -> None:
    wait_armable(gcs)
    ack = gcs.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [1])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
    try:
        ack = gcs.command(m2.MAV_CMD_NAV_TAKEOFF, [math.nan] * 6 + [488.0 + 3.0])  # PX4: p7 is AMSL (home 488 m)
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        hb = gcs.wait_heartbeat(lambda h: px4_sub_mode(h) == 3, timeout_s=30.0)  # HOLD after the climb
        assert hb is not None and armed(hb)
        ack = gcs.command(m2.MAV_CMD_DO_SET_MODE, [1, 9, 0])  # ArduCopter LAND
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        assert gcs.wait_heartbeat(lambda h: px4_sub_mode(h) == 6) is not None
        hb = gcs.wait_heartbeat(lambda h: not armed(h), timeout_s=60.0)  # lands and auto-disarms
        assert hb is not None and hb.custom_mode == PX4_READY
    finally:
        gcs.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [0, 21196])


def test_udp_out_endpoint_is_a_ground_station_link(tmp_path: Path) -> None:
    listener = udp_listener()
    try:
        with Stack(tmp_path, speed="5", outs=[listener_port(listener)]) as st:
            c = GcsClient("", st.sysid, conn=listener)
            hb = c.wait_heartbeat()
            assert hb is not None, "nothing arrived on the --out port"
            ack = c.command(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION])
            assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
            assert c.recv("AUTOPILOT_VERSION") is not None
    finally:
        listener.close()
