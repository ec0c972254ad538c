"""MAVSDK (the ``mavsdk`` 4.x package, ``mavsdk.asyncio``) flies the vehicle: the client PX4 SITL users script with.

MAVSDK listens on a UDP port as it does on 14540 against PX4 SITL (``udpin://``); the autopilot sends there
through ``--out``. What it must do (issue 4): discover the vehicle; read position, attitude, armed, in-air,
flight mode, home and health; get and set a parameter; upload a 5-waypoint mission and download it
identical; arm, start it, follow mission_progress to the end, return to launch, land and auto-disarm;
take off and land by action. Both personalities (issue 11): ``px4`` (the default: MAVSDK takes its PX4 paths,
``MIS_TAKEOFF_ALT`` for the takeoff altitude) and ``generic``.
"""

from __future__ import annotations

import asyncio
import math
import socket
from collections.abc import AsyncIterator, Awaitable, Callable
from pathlib import Path
from typing import Any, TypeVar

import pytest

mavsdk = pytest.importorskip("mavsdk.asyncio")

from mavsdk.asyncio import Autopilot, ComponentType, Configuration, Mavsdk, Vehicle  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError  # noqa: E402
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync  # noqa: E402
from stack import Stack  # noqa: E402

T = TypeVar("T")
PERSONALITIES = pytest.mark.parametrize("personality", ["px4", "generic"])
AUTOPILOT_OF = {"px4": Autopilot.PX4, "generic": Autopilot.GENERIC}
MAV_CMD_NAV_WAYPOINT = 16
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def first(gen: AsyncIterator[T], cond: Callable[[T], bool], timeout_s: float) -> T:
    """The first value of a MAVSDK subscription that satisfies ``cond``."""
    async def scan() -> T:
        async for value in gen:
            if cond(value):
                return value
        raise AssertionError("subscription ended")
    return await asyncio.wait_for(scan(), timeout_s)


def run(coro_fn: Callable[[Any], Awaitable[None]], stack: Stack, port: int, timeout_s: float) -> None:
    async def main() -> None:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await sdk.first_autopilot(timeout_s=15.0)
            assert system is not None, f"MAVSDK found no autopilot:\n{stack.log_text()[-2000:]}"
            await coro_fn(system)
    asyncio.run(asyncio.wait_for(main(), timeout_s))


@PERSONALITIES
def test_mavsdk_telemetry_params_mission_rtl(tmp_path: Path, personality: str) -> None:
    port = free_udp_port()

    async def flight(system: Any) -> None:
        tel, action, mission = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
        raw, param = MissionRawAsync(system), ParamAsync(system)
        # identity: the personality's autopilot type, a multicopter
        assert await system.autopilot_type() == AUTOPILOT_OF[personality]
        assert await system.vehicle_type() == Vehicle.MULTICOPTER
        # telemetry
        pos = await first(tel.subscribe_position(), lambda p: math.isfinite(p.latitude_deg), 10.0)
        assert abs(pos.latitude_deg - 47.397742) < 1e-3 and abs(pos.longitude_deg - 8.545594) < 1e-3
        assert abs(pos.relative_altitude_m) < 1.0
        att = await first(tel.subscribe_attitude_euler(), lambda a: math.isfinite(a.roll_deg), 10.0)
        assert abs(att.roll_deg) < 5.0 and abs(att.pitch_deg) < 5.0
        assert await first(tel.subscribe_armed(), lambda a: True, 10.0) is False
        assert await first(tel.subscribe_in_air(), lambda a: True, 10.0) is False
        assert await first(tel.subscribe_flight_mode(), lambda m: True, 10.0) == FlightMode.READY
        home = await first(tel.subscribe_home(), lambda h: math.isfinite(h.latitude_deg), 15.0)
        assert abs(home.latitude_deg - 47.397742) < 1e-4
        health = await first(tel.subscribe_health(), lambda h: h.is_armable, 20.0)
        assert health.is_global_position_ok and health.is_home_position_ok and health.is_local_position_ok
        assert health.is_gyrometer_calibration_ok and health.is_accelerometer_calibration_ok
        assert health.is_magnetometer_calibration_ok
        # a parameter: get, set, get
        takeoff_alt = await param.get_param_float("MIS_TAKEOFF_ALT")
        assert takeoff_alt > 0.0
        await param.set_param_float("MPC_XY_VEL_MAX", 4.5)
        assert await param.get_param_float("MPC_XY_VEL_MAX") == pytest.approx(4.5)
        # a 5-waypoint mission, uploaded and downloaded identical
        plan = []
        for k, (dn, de) in enumerate([(0, 0), (12, 0), (12, 12), (0, 12), (6, 6)]):
            plan.append(MissionItem(
                latitude_deg=home.latitude_deg + dn / 111_320.0,
                longitude_deg=home.longitude_deg + de / (111_320.0 * math.cos(math.radians(home.latitude_deg))),
                relative_altitude_m=4.0 + k, speed_m_s=3.0, is_fly_through=True, acceptance_radius_m=1.0,
                camera_action=MissionItem.CameraAction.NONE, vehicle_action=MissionItem.VehicleAction.NONE))
        await mission.upload_mission(MissionPlan(plan))
        down = (await mission.download_mission()).mission_items
        assert len(down) == len(plan)
        for a, b in zip(plan, down, strict=True):
            assert b.latitude_deg == pytest.approx(a.latitude_deg, abs=2e-7)
            assert b.longitude_deg == pytest.approx(a.longitude_deg, abs=2e-7)
            assert b.relative_altitude_m == pytest.approx(a.relative_altitude_m, abs=1e-4)
            assert b.speed_m_s == pytest.approx(a.speed_m_s)
            assert b.is_fly_through == a.is_fly_through
            assert b.acceptance_radius_m == pytest.approx(a.acceptance_radius_m)
        raw_items = await raw.download_mission()
        waypoints = [i for i in raw_items if i.command == MAV_CMD_NAV_WAYPOINT]
        assert len(waypoints) == 5
        for i, a in zip(waypoints, plan, strict=True):
            assert i.frame in (MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
            assert i.x == round(a.latitude_deg * 1e7) and i.y == round(a.longitude_deg * 1e7)
            assert i.z == pytest.approx(a.relative_altitude_m)
        # fly it
        await action.arm()
        assert await first(tel.subscribe_armed(), lambda a: a, 10.0)
        await mission.start_mission()
        assert await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION, 10.0)
        seen = []
        async def progress() -> None:
            async for p in mission.subscribe_mission_progress():
                seen.append(p.current)
                if p.total == 5 and p.current == p.total:
                    return
        await asyncio.wait_for(progress(), 240.0)
        assert seen == sorted(seen) and seen[-1] == 5 and len(set(seen)) >= 4, seen
        assert await mission.is_mission_finished()
        assert await tel.in_air()
        await action.return_to_launch()
        assert await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH, 10.0)
        assert await first(tel.subscribe_armed(), lambda a: not a, 240.0) is False  # landed, auto-disarmed
        assert await first(tel.subscribe_in_air(), lambda a: True, 10.0) is False
        back = await first(tel.subscribe_position(), lambda p: True, 10.0)
        assert abs(back.relative_altitude_m) < 0.5
        assert math.dist((back.latitude_deg * 111_320.0, back.longitude_deg * 75_000.0),
                         (home.latitude_deg * 111_320.0, home.longitude_deg * 75_000.0)) < 2.0

    with Stack(tmp_path, speed="10", outs=[port], autopilot_args=["--personality", personality]) as stack:
        run(flight, stack, port, 600.0)


@PERSONALITIES
def test_mavsdk_takeoff_and_land_by_action(tmp_path: Path, personality: str) -> None:
    port = free_udp_port()

    async def flight(system: Any) -> None:
        tel, action = TelemetryAsync(system), ActionAsync(system)
        await first(tel.subscribe_health(), lambda h: h.is_armable, 20.0)
        takeoff_alt = await action.get_takeoff_altitude()  # px4: MIS_TAKEOFF_ALT; generic: MAVSDK's 2.0 m
        assert takeoff_alt == pytest.approx(2.5 if personality == "px4" else 2.0)
        await action.set_takeoff_altitude(3.0)  # px4: PARAM_SET MIS_TAKEOFF_ALT; generic: kept in MAVSDK
        takeoff_alt = await action.get_takeoff_altitude()
        assert takeoff_alt == pytest.approx(3.0)
        if personality == "px4":  # PX4 path: RTL_RETURN_ALT read and written as a parameter
            await action.set_return_to_launch_altitude(12.0)
            assert await action.get_return_to_launch_altitude() == pytest.approx(12.0)
        await action.arm()
        await action.takeoff()
        assert await first(tel.subscribe_in_air(), lambda a: a, 30.0)
        await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, 60.0)
        pos = await first(tel.subscribe_position(), lambda p: True, 5.0)
        assert pos.relative_altitude_m == pytest.approx(takeoff_alt, abs=0.5)
        await action.land()
        assert await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.LAND, 10.0)
        assert await first(tel.subscribe_armed(), lambda a: not a, 120.0) is False
        assert await first(tel.subscribe_landed_state(), lambda s: True, 10.0) is not None

    with Stack(tmp_path, speed="10", outs=[port], autopilot_args=["--personality", personality]) as stack:
        run(flight, stack, port, 300.0)


def test_mavsdk_failure_plugin_gps_off_mid_mission_lands(tmp_path: Path) -> None:
    """MAVSDK's Failure plugin (MAV_CMD_INJECT_FAILURE, enabled by SYS_FAILURE_EN as on PX4): GPS off in the middle
    of a mission; after EKF2_NOAID_TOUT the position is invalid, MAVSDK's health says so and the vehicle lands."""
    from mavsdk.asyncio.plugins.failure import FailureAsync, FailureError, FailureType, FailureUnit

    port = free_udp_port()

    async def flight(system: Any) -> None:
        tel, action, mission = TelemetryAsync(system), ActionAsync(system), MissionAsync(system)
        failure, param = FailureAsync(system), ParamAsync(system)
        with pytest.raises(FailureError):  # disabled by default
            await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        await param.set_param_float("SYS_FAILURE_EN", 1.0)
        health = await first(tel.subscribe_health(), lambda h: h.is_armable and h.is_global_position_ok, 60.0)
        assert health.is_local_position_ok
        home = await first(tel.subscribe_home(), lambda h: math.isfinite(h.latitude_deg), 10.0)
        plan = [MissionItem(latitude_deg=home.latitude_deg + dn / 111_320.0, longitude_deg=home.longitude_deg,
                            relative_altitude_m=5.0, speed_m_s=3.0, is_fly_through=True, acceptance_radius_m=1.0,
                            camera_action=MissionItem.CameraAction.NONE,
                            vehicle_action=MissionItem.VehicleAction.NONE) for dn in (0.0, 40.0, 80.0)]
        await mission.upload_mission(MissionPlan(plan))
        for attempt in range(5):  # health comes from the last SYS_STATUS: it may lag the vehicle's own checks
            try:
                await action.arm()
                break
            except ActionError:
                if attempt == 4:
                    raise
                await asyncio.sleep(1.0)
        await mission.start_mission()
        await first(mission.subscribe_mission_progress(), lambda p: p.current >= 1, 120.0)
        await failure.inject(FailureUnit.SENSOR_GPS, FailureType.OFF, 0)
        assert await first(tel.subscribe_flight_mode(), lambda m: m == FlightMode.LAND, 60.0) == FlightMode.LAND
        lost = await first(tel.subscribe_health(), lambda h: not h.is_global_position_ok, 10.0)
        assert not lost.is_global_position_ok
        assert await first(tel.subscribe_armed(), lambda a: not a, 240.0) is False  # landed, auto-disarmed

    with Stack(tmp_path, speed="10", outs=[port]) as stack:
        run(flight, stack, port, 400.0)
