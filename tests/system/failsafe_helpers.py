"""Helpers of the failsafe and geofence system tests: parameters, list transfers (mission_type 0/1/2), fences
around home, flying out, and reading the vehicle's clock from its telemetry."""

from __future__ import annotations

import math
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import common as m2
from stack import GcsClient, px4_sub_mode

HOME_LAT, HOME_LON, HOME_ALT = 47.397742, 8.545594, 488.0
EARTH_RADIUS_M = 6378137.0
SUB_HOLD, SUB_MISSION, SUB_RTL, SUB_LAND = 3, 4, 5, 6


def latlon(north_m: float, east_m: float) -> tuple[float, float]:
    """The tangent-plane point north/east of home (the vehicle's own convention, model/frames.py)."""
    lat = HOME_LAT + math.degrees(north_m / EARTH_RADIUS_M)
    lon = HOME_LON + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(HOME_LAT))))
    return lat, lon


def e7(deg: float) -> int:
    return int(round(deg * 1e7))


def set_param(c: GcsClient, name: str, value: float) -> None:
    for _ in range(5):
        c.mav.param_set_send(c.target_system, 1, name.encode(), float(value), m2.MAV_PARAM_TYPE_REAL32)
        echo = c.recv("PARAM_VALUE", 2.0, cond=lambda m: m.param_id == name)
        if echo is not None:
            assert abs(echo.param_value - value) < 1e-4, f"{name} = {echo.param_value}, wanted {value}"
            return
    raise AssertionError(f"no PARAM_VALUE echo for {name}")


@dataclass(frozen=True)
class Item:
    """A MISSION_ITEM_INT's fields (x, y degE7 in global frames)."""

    command: int
    frame: int = m2.MAV_FRAME_GLOBAL_INT
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    autocontinue: int = 0


def polygon(vertices_ne_m: Sequence[tuple[float, float]], inclusion: bool = True) -> list[Item]:
    cmd = m2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else m2.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    out = []
    for n, e in vertices_ne_m:
        lat, lon = latlon(n, e)
        out.append(Item(cmd, param1=float(len(vertices_ne_m)), x=e7(lat), y=e7(lon)))
    return out


def square(half_m: float, north_m: float = 0.0, east_m: float = 0.0) -> list[Item]:
    h = half_m
    return polygon([(north_m + h, east_m - h), (north_m + h, east_m + h), (north_m - h, east_m + h),
                    (north_m - h, east_m - h)])


def circle(north_m: float, east_m: float, radius_m: float, inclusion: bool = True) -> Item:
    lat, lon = latlon(north_m, east_m)
    cmd = m2.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if inclusion else m2.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION
    return Item(cmd, param1=radius_m, x=e7(lat), y=e7(lon))


def rally_point(north_m: float, east_m: float, alt_rel_m: float) -> Item:
    lat, lon = latlon(north_m, east_m)
    return Item(m2.MAV_CMD_NAV_RALLY_POINT, frame=m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, x=e7(lat), y=e7(lon),
                z=alt_rel_m)


def _is_list_msg(mission_type: int, kinds: Sequence[str]) -> Any:
    return lambda m: m.get_type() in kinds and getattr(m, "mission_type", 0) == mission_type


def upload(c: GcsClient, items: Sequence[Item], mission_type: int, timeout_s: float = 10.0) -> int:
    """Upload a list with the mission protocol; the final MISSION_ACK type (0 = ACCEPTED)."""
    c.mav.mission_count_send(c.target_system, 1, len(items), mission_type)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        msg = c.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"], 2.0,
                     cond=lambda m: getattr(m, "mission_type", 0) == mission_type)
        if msg is None:
            continue
        if msg.get_type() == "MISSION_ACK":
            return int(msg.type)
        it = items[msg.seq]
        c.mav.mission_item_int_send(c.target_system, 1, msg.seq, it.frame, it.command, 0, it.autocontinue,
                                    it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, mission_type)
    raise AssertionError("upload: no MISSION_ACK")


def download(c: GcsClient, mission_type: int) -> list[Item]:
    c.mav.mission_request_list_send(c.target_system, 1, mission_type)
    count = c.recv("MISSION_COUNT", 5.0, cond=lambda m: m.mission_type == mission_type)
    assert count is not None, "no MISSION_COUNT"
    out = []
    for seq in range(count.count):
        c.mav.mission_request_int_send(c.target_system, 1, seq, mission_type)
        it = c.recv("MISSION_ITEM_INT", 5.0, cond=lambda m, s=seq: m.seq == s and m.mission_type == mission_type)
        assert it is not None, f"no item {seq}"
        out.append(Item(it.command, it.frame, it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z,
                        it.autocontinue))
    c.mav.mission_ack_send(c.target_system, 1, 0, mission_type)
    return out


def same(a: Sequence[Item], b: Sequence[Item]) -> bool:
    """Equal as MAVLink carries them (params and z as float32)."""
    def f32(v: float) -> float:
        return float(struct.unpack("<f", struct.pack("<f", v))[0]) if math.isfinite(v) else v

    def key(i: Item) -> tuple[Any, ...]:
        return (i.command, i.frame, f32(i.param1), f32(i.param2), f32(i.param3), f32(i.param4), i.x, i.y, f32(i.z))
    return [key(i) for i in a] == [key(i) for i in b]


def wait_armable(c: GcsClient) -> None:
    assert c.recv("SYS_STATUS", 30.0, cond=lambda m: m.onboard_control_sensors_health
                  & m2.MAV_SYS_STATUS_PREARM_CHECK) is not None


def arm_and_take_off(c: GcsClient, alt_m: float) -> None:
    wait_armable(c)
    ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [1])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED, ack
    # the PX4 personality (the default) reads NAV_TAKEOFF's altitude as AMSL, as PX4 does
    pos = c.recv("GLOBAL_POSITION_INT", 10.0)
    assert pos is not None, "no GLOBAL_POSITION_INT"
    home_amsl_m = (pos.alt - pos.relative_alt) / 1000.0
    ack = c.command(m2.MAV_CMD_NAV_TAKEOFF, [math.nan] * 6 + [home_amsl_m + alt_m])
    assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED, ack
    assert c.recv("LOCAL_POSITION_NED", 60.0, cond=lambda m: m.z < -(alt_m - 0.3)) is not None, "no climb"
    assert c.wait_heartbeat(lambda h: px4_sub_mode(h) == SUB_HOLD, timeout_s=60.0) is not None


def reposition(c: GcsClient, north_m: float, east_m: float, alt_rel_m: float) -> Any:
    lat, lon = latlon(north_m, east_m)
    return c.command_int(m2.MAV_CMD_DO_REPOSITION, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, [-1, 1, 0, math.nan],
                         e7(lat), e7(lon), alt_rel_m)
