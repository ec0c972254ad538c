"""The flight core flown in-process against the plant (sitl.physics.plant) through the real lockstep frames
(sitl.hil_frames): takeoff and hold, a mission to the end with auto-disarm, RTL, land, arming rules, reset."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from autopilot.flight.core import AutopilotCore, Event, MissionItemReached, ModeChanged, StatusText, VehicleStatus
from autopilot.flight.modes import CommandReason, FlightMode, MavLandedState, MavResult
from autopilot.flight.param_table import make_param_store
from autopilot.hil.lockstep import AutopilotSide, FrameKind
from autopilot.hil.records import HilActuatorControls, SimFrame
from autopilot.mission.items import MavCmd, MavFrame, MissionItem, MissionState, deg_to_e7
from autopilot.model.frames import DEFAULT_HOME, geodetic_from_ned
from autopilot.model.params import ParamStore
from autopilot.model.vehicle import Airframe
from sitl.hil_frames import build_frame
from sitl.physics.plant import Plant, PlantConfig

FRAME_USEC = 2000
"""500 Hz frames, the autopilot's default."""
HOME = DEFAULT_HOME


class Flight:
    """The core and the plant in lockstep, as the runner and the UDP link do it (one reply per frame)."""

    def __init__(self, airframe: Airframe, controller: str = "fl", params: ParamStore | None = None,
                 seed: int = 7, noise: bool = False) -> None:
        self.params = params or make_param_store()
        self.core = AutopilotCore(airframe, self.params, controller)
        self.plant = Plant(airframe, PlantConfig(noise=noise), np.random.default_rng(seed))
        self.events: list[tuple[float, Event]] = []
        self.statuses: list[VehicleStatus] = []
        self.frame_filter: Callable[[SimFrame], SimFrame] | None = None

    @property
    def t(self) -> float:
        return self.plant.time_usec * 1e-6

    def step(self) -> VehicleStatus:
        frame = build_frame(self.plant.state, self.plant.sensors(), HOME, False)
        if self.frame_filter is not None:
            frame = self.frame_filter(frame)
        reply = self.core.step(frame)
        self.plant.step(reply.controls[:4], reply.armed, FRAME_USEC)
        status = self.core.status()
        self.statuses.append(status)
        self.events += [(status.time_usec * 1e-6, e) for e in self.core.pop_events()]
        return status

    def run(self, duration_s: float) -> VehicleStatus:
        end = self.t + duration_s
        status = self.core.status()
        while self.t < end - 1e-9:
            status = self.step()
        return status

    def run_until(self, cond: Callable[[VehicleStatus], bool], timeout_s: float) -> VehicleStatus:
        end = self.t + timeout_s
        while self.t < end:
            status = self.step()
            if cond(status):
                return status
        raise AssertionError(f"condition not met within {timeout_s} s (t={self.t:.2f}, {self.core.status()})")

    def reached(self) -> list[int]:
        return [e.seq for _, e in self.events if isinstance(e, MissionItemReached)]

    def texts(self) -> list[str]:
        return [e.text for _, e in self.events if isinstance(e, StatusText)]

    def modes(self) -> list[FlightMode]:
        return [e.mode for _, e in self.events if isinstance(e, ModeChanged)]

    def event_time(self, pred: Callable[[Event], bool]) -> float:
        return next(t for t, e in self.events if pred(e))

    def arm_when_ready(self) -> None:
        self.run_until(lambda s: s.arming_ok, 15.0)  # the EKF: GPS checks held EKF2_REQ_GPS_H (10 s) first
        assert self.core.arm().accepted


def item(seq: int, north: float, east: float, alt_rel: float, hold_s: float = 0.0) -> MissionItem:
    lat, lon, _ = geodetic_from_ned(HOME, (north, east, 0.0))
    return MissionItem(seq=seq, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=MavCmd.NAV_WAYPOINT, param1=hold_s,
                       param2=0.5, x=deg_to_e7(lat), y=deg_to_e7(lon), z=alt_rel)


def test_takeoff_to_default_altitude_and_hold(airframe: Airframe) -> None:
    f = Flight(airframe)
    assert f.core.status().mode is FlightMode.READY
    f.arm_when_ready()
    assert f.core.arm().accepted  # arming twice is fine
    assert f.core.status().landed_state is MavLandedState.ON_GROUND
    assert f.core.takeoff(math.nan).accepted  # MAVSDK sends NaN: MIS_TAKEOFF_ALT, 2.5 m
    f.run(0.5)
    again = f.core.takeoff(None)  # a retried command while taking off does not stack
    assert again.accepted and again.text == "already taking off"
    assert f.core.status().landed_state is MavLandedState.TAKEOFF
    status = f.run_until(lambda s: s.mode is FlightMode.HOLD, 10.0)
    assert status.alt_rel_m == pytest.approx(2.5, abs=0.05)
    assert status.landed_state is MavLandedState.IN_AIR
    f.run(3.0)
    hold = f.statuses[-1500:]
    assert max(abs(s.alt_rel_m - 2.5) for s in hold) < 0.03
    assert max(math.hypot(s.pos_ned_m[0], s.pos_ned_m[1]) for s in hold) < 0.03
    assert f.modes() == [FlightMode.TAKEOFF, FlightMode.HOLD]
    assert f.core.status().armed
    # the state estimate (the EKF on exact sensors) is close to the plant's truth
    f.core.takeoff(4.0)
    f.run(0.7)  # climbing: moving and tilting a little
    truth = f.plant.state
    f.step()  # the frame of this truth
    est = f.core.state
    assert est is not None
    assert math.dist(est.pos_ned_m, truth.pos_ned_m) < 0.05
    assert math.dist(est.vel_ned_m_s, truth.vel_ned_m_s) < 0.05
    # EKF2_MAG_DECL (4.09 deg) vs the field's exact 4.0856 deg: 8e-5 rad of yaw
    assert max(abs(a - b) for a, b in zip(est.q_ned_frd, truth.q_ned_frd, strict=True)) < 1e-3


def test_four_waypoint_mission_reaches_every_item_and_lands_with_auto_disarm(airframe: Airframe) -> None:
    # GIVEN MAVProxy's kind of mission: home as item 0, four waypoints (one with a hold), then RTL
    f = Flight(airframe)
    f.params.update({"MPC_XY_CRUISE": 3.0, "MPC_LAND_ALT2": 1.0, "MPC_Z_VEL_MAX_DN": 1.5})
    home_item = MissionItem(seq=0, frame=MavFrame.GLOBAL, command=MavCmd.NAV_WAYPOINT, param1=0.0,
                            x=deg_to_e7(HOME.lat_deg), y=deg_to_e7(HOME.lon_deg), z=HOME.alt_m)
    items = [home_item, item(1, 4, 0, 3), item(2, 4, 4, 3), item(3, 0, 4, 4, hold_s=1.0), item(4, 0, 0, 3),
             MissionItem(seq=5, frame=MavFrame.MISSION, command=MavCmd.NAV_RETURN_TO_LAUNCH)]
    f.core.set_mission(items)
    assert f.core.status().mission_state is MissionState.NOT_STARTED
    f.arm_when_ready()
    # WHEN the mission is started on the ground
    assert f.core.set_mode(FlightMode.MISSION).accepted
    assert f.core.start_mission().text == "mission already running"
    f.run_until(lambda s: not s.armed, 60.0)
    # THEN every item was reached in order, the vehicle landed at home and disarmed itself ~2 s later
    assert f.reached() == [0, 1, 2, 3, 4, 5]
    final = f.core.status()
    assert final.mission_state is MissionState.COMPLETE and final.mission_seq == 5
    assert final.mode is FlightMode.READY and final.landed_state is MavLandedState.ON_GROUND
    assert math.hypot(final.pos_ned_m[0], final.pos_ned_m[1]) < 0.1
    t_landed = f.event_time(lambda e: isinstance(e, StatusText) and e.text == "Landed")
    t_disarmed = f.event_time(lambda e: isinstance(e, ModeChanged) and e.mode is FlightMode.READY)
    assert t_disarmed - t_landed == pytest.approx(f.params.get("COM_DISARM_LAND"), abs=0.01)
    # it climbed vertically first: no horizontal motion below 90 % of the first waypoint's altitude
    climbing = [s for s in f.statuses if s.armed and s.alt_rel_m < 2.7 and f.reached()
                and s.time_usec * 1e-6 < f.event_time(lambda e: isinstance(e, MissionItemReached) and e.seq == 1)]
    assert climbing and max(math.hypot(s.pos_ned_m[0], s.pos_ned_m[1]) for s in climbing) < 0.05
    # landed states went ON_GROUND -> TAKEOFF -> IN_AIR -> LANDING -> ON_GROUND
    seen = [f.statuses[0].landed_state]
    for s in f.statuses:
        if s.landed_state is not seen[-1]:
            seen.append(s.landed_state)
    assert seen == [MavLandedState.ON_GROUND, MavLandedState.TAKEOFF, MavLandedState.IN_AIR,
                    MavLandedState.LANDING, MavLandedState.ON_GROUND]
    flying = [s for s in f.statuses if s.landed_state is MavLandedState.IN_AIR]
    assert max(s.tracking_error_m for s in flying) < 0.15
    assert max(math.hypot(*s.vel_ned_m_s[:2]) for s in flying) <= 3.0 * 1.05
    assert 0.0 < final.battery_remaining_pct < 100.0


def test_return_to_launch_climbs_to_the_return_altitude_and_lands_at_home(airframe: Airframe) -> None:
    f = Flight(airframe)
    f.params.update({"RTL_RETURN_ALT": 4.0, "MPC_LAND_ALT2": 1.0, "MPC_Z_VEL_MAX_DN": 1.5})
    f.arm_when_ready()
    assert f.core.return_to_launch().result is MavResult.DENIED  # on the ground
    assert f.core.takeoff(2.0).accepted
    f.run_until(lambda s: s.mode is FlightMode.HOLD, 10.0)
    lat, lon, _ = geodetic_from_ned(HOME, (6.0, -3.0, 0.0))
    assert f.core.reposition(lat, lon, None).accepted
    f.run_until(lambda s: math.hypot(s.pos_ned_m[0] - 6.0, s.pos_ned_m[1] + 3.0) < 0.05
                and math.hypot(*s.vel_ned_m_s) < 0.05, 15.0)
    start = len(f.statuses)
    assert f.core.return_to_launch().accepted
    assert f.core.return_to_launch().text == "already returning"
    f.run_until(lambda s: not s.armed, 40.0)
    flown = f.statuses[start:]
    top = max(s.alt_rel_m for s in flown)
    assert top == pytest.approx(f.params.get("RTL_RETURN_ALT"), abs=0.1)
    final = f.core.status()
    assert math.hypot(final.pos_ned_m[0], final.pos_ned_m[1]) < 0.1
    assert final.mode is FlightMode.READY
    assert f.modes() == [FlightMode.TAKEOFF, FlightMode.HOLD, FlightMode.RTL, FlightMode.READY]


def test_land_here_and_auto_disarm(airframe: Airframe) -> None:
    f = Flight(airframe, controller="geometric")
    f.arm_when_ready()
    assert f.core.land().text == "already landed"
    f.core.takeoff(3.0)
    f.run_until(lambda s: s.mode is FlightMode.HOLD, 10.0)
    before = f.core.status().pos_ned_m
    assert f.core.land().accepted
    f.run(1.0)
    assert f.core.status().landed_state is MavLandedState.LANDING
    assert f.core.land().text == "already landing"
    f.run_until(lambda s: s.landed_state is MavLandedState.ON_GROUND, 15.0)
    assert f.core.status().armed
    f.run_until(lambda s: not s.armed, 2.5)
    after = f.core.status().pos_ned_m
    assert math.hypot(after[0] - before[0], after[1] - before[1]) < 0.05
    # The EKF's height on the ground. With ground effect on (the default airframe) the touchdown bounces (the
    # vehicle lifts off again in ground effect, the contact is inelastic): the filter's height error after
    # it is about 0.18 m, decaying with the barometer's fusion (0.1 m at disarm, 0.05 m after 5 s).
    assert after[2] == pytest.approx(0.0, abs=0.15)


def test_arming_rules(airframe: Airframe) -> None:
    f = Flight(airframe)
    assert f.core.arm().result is MavResult.TEMPORARILY_REJECTED  # no frame yet
    # no GPS: arming refused, with the reason
    f.frame_filter = lambda frame: replace(frame, gps=None)
    f.run(1.5)
    status = f.core.status()
    assert not status.gps_ok and status.home is None and not status.arming_ok
    refused = f.core.arm()
    assert refused.result is MavResult.TEMPORARILY_REJECTED and "GPS" in refused.text
    f.frame_filter = None
    f.arm_when_ready()
    assert f.core.status().home is not None
    assert f.core.takeoff(3.0).accepted
    f.run_until(lambda s: s.landed_state is MavLandedState.IN_AIR, 10.0)
    assert f.core.disarm().result is MavResult.DENIED  # in the air
    assert f.core.set_controller("adaptive").result is MavResult.DENIED  # armed
    # a forced disarm (kill) in the air: the vehicle falls; arming is denied until it is on the ground
    f.run_until(lambda s: math.hypot(*s.vel_ned_m_s) < 0.02, 10.0)  # hovering, at rest
    assert f.core.disarm(force=True).accepted
    denied = f.core.arm()  # at once, still at rest in the air
    assert denied.result is MavResult.DENIED and "not landed" in denied.text
    f.run(0.2)
    assert f.core.status().landed_state is MavLandedState.IN_AIR
    assert f.core.arm().result is MavResult.DENIED
    f.run_until(lambda s: s.landed_state is MavLandedState.ON_GROUND, 5.0)
    assert f.core.set_controller("adaptive").accepted
    assert f.core.set_controller("pid").result is MavResult.DENIED
    f.run(1.0)
    assert f.core.arm().accepted


def test_preflight_auto_disarm_and_modes_needing_flight(airframe: Airframe) -> None:
    f = Flight(airframe)
    f.params.set("COM_DISARM_PRFLT", 1.0)
    f.arm_when_ready()
    assert f.core.set_mode(FlightMode.MISSION).result is MavResult.DENIED  # no mission
    assert f.core.set_mode(FlightMode.OFFBOARD).result is MavResult.TEMPORARILY_REJECTED  # no setpoints
    assert f.core.set_mode(FlightMode.LAND).result is MavResult.DENIED
    assert f.core.reposition(HOME.lat_deg, HOME.lon_deg, None).result is MavResult.DENIED
    f.run_until(lambda s: not s.armed, 1.2)
    assert "Disarmed: no takeoff after arming" in f.texts()


def test_simulator_reset_reinitialises_flight_state_and_keeps_mission(airframe: Airframe) -> None:
    f = Flight(airframe)
    f.core.set_mission([item(0, 3, 0, 3), item(1, 0, 0, 3)])
    f.params.set("MPC_XY_CRUISE", 2.5)
    f.arm_when_ready()
    f.core.start_mission()
    f.run(4.0)
    assert f.core.status().armed and f.core.status().landed_state is not MavLandedState.ON_GROUND
    f.plant.reset()
    reset_frame = build_frame(f.plant.state, f.plant.sensors(), HOME, True)
    side = AutopilotSide(1, 1)  # the lockstep protocol (sim link, runner): a repeat never reaches the core
    side.receive(reset_frame.time_usec + 4_000_000, False)  # the flight before the reset
    side.answer(HilActuatorControls(0, (0.0,) * 16, 0, 0))
    assert side.receive(reset_frame.time_usec, True) is FrameKind.RESET
    reply = f.core.step(reset_frame)
    side.answer(reply)
    assert side.receive(reset_frame.time_usec, True) is FrameKind.REPEAT  # a repeated (reset) frame: no second reset
    f.plant.step(reply.controls[:4], reply.armed, FRAME_USEC)
    f.events += [(0.0, e) for e in f.core.pop_events()]
    assert sum("reset" in t for t in f.texts()) == 1
    status = f.core.status()
    assert not status.armed and status.mode is FlightMode.READY
    assert status.mission_total == 2 and status.mission_state is MissionState.NOT_STARTED
    assert status.home is None and status.landed_state is MavLandedState.ON_GROUND
    assert f.params.get("MPC_XY_CRUISE") == 2.5
    f.arm_when_ready()  # and it flies again
    f.core.start_mission()
    f.run_until(lambda s: s.mission_state is MissionState.COMPLETE, 30.0)
    assert f.core.status().armed


def test_offboard_velocity_then_stream_loss_holds(airframe: Airframe) -> None:
    from autopilot.flight.core import OffboardTarget

    f = Flight(airframe)
    f.arm_when_ready()
    f.core.takeoff(2.0)
    f.run_until(lambda s: s.mode is FlightMode.HOLD, 10.0)
    assert f.core.set_offboard_target(OffboardTarget(vel_ned_m_s=(1.0, 0.0, 0.0))).accepted
    assert f.core.set_offboard_target(OffboardTarget(pos_ned_m=(math.nan, 0.0, 0.0))).result is MavResult.DENIED
    assert f.core.status().offboard_stream_live
    assert f.core.set_mode(FlightMode.OFFBOARD).accepted
    f.run(3.0)
    status = f.core.status()
    assert status.vel_ned_m_s[0] == pytest.approx(1.0, abs=0.05)
    assert status.alt_rel_m == pytest.approx(2.0, abs=0.1)
    f.core.offboard_link_lost()
    assert f.core.status().mode is FlightMode.HOLD
    f.run(3.0)
    assert math.hypot(*f.core.status().vel_ned_m_s) < 0.05


def test_mission_mode_set_before_arming_and_a_speed_change_item(airframe: Airframe) -> None:
    # GIVEN MAVProxy's order: "mode AUTO" while disarmed, then "arm throttle"
    f = Flight(airframe)
    f.params.update({"MPC_XY_CRUISE": 3.0, "MPC_LAND_ALT2": 1.0, "MPC_Z_VEL_MAX_DN": 1.5})
    speed = MissionItem(seq=1, frame=MavFrame.MISSION, command=MavCmd.DO_CHANGE_SPEED, param1=1.0, param2=1.0,
                        param3=-1.0)
    land = MissionItem(seq=3, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=MavCmd.NAV_LAND, x=0, y=0, z=0.0)
    f.core.set_mission([item(0, 6, 0, 2.5), speed, item(2, 0, 0, 2.5), land])
    f.run(0.5)
    assert f.core.set_mode(FlightMode.MISSION).text == "mission starts when armed"
    assert f.core.status().mode is FlightMode.MISSION and not f.core.status().armed
    f.arm_when_ready()
    assert f.core.status().mission_state is MissionState.ACTIVE
    f.run_until(lambda s: not s.armed, 60.0)
    assert f.reached() == [0, 1, 2, 3]
    t_speed = f.event_time(lambda e: isinstance(e, MissionItemReached) and e.seq == 1)
    before = [math.hypot(*s.vel_ned_m_s[:2]) for s in f.statuses if s.time_usec * 1e-6 < t_speed]
    after = [math.hypot(*s.vel_ned_m_s[:2]) for s in f.statuses if s.time_usec * 1e-6 > t_speed + 2.0]
    assert 2.0 < max(before) <= 3.0 * 1.05  # the first leg at up to MPC_XY_CRUISE (6 m: acceleration-bound)
    assert max(after) <= 1.0 * 1.05  # after DO_CHANGE_SPEED (and its brake from 3 m/s), at 1 m/s
    assert max(after) > 0.9
    final = f.core.status()
    assert math.hypot(final.pos_ned_m[0], final.pos_ned_m[1]) < 0.6  # landed "here", by waypoint 2 (0.5 m radius)


def test_touchdown_is_detected_in_any_mode(airframe: Airframe) -> None:
    from autopilot.flight.core import OffboardTarget

    # GIVEN a hover in OFFBOARD, WHEN the setpoint is put below the ground, THEN it lands and disarms itself
    f = Flight(airframe)
    f.arm_when_ready()
    f.core.takeoff(1.5)
    f.run_until(lambda s: s.mode is FlightMode.HOLD, 10.0)
    f.core.set_offboard_target(OffboardTarget(pos_ned_m=(0.0, 0.0, 0.0)))
    assert f.core.set_mode(FlightMode.OFFBOARD).accepted
    f.run(2.0)
    f.core.set_offboard_target(OffboardTarget(pos_ned_m=(0.0, 0.0, 1.0)))  # 1 m into the ground
    f.run_until(lambda s: s.landed_state is MavLandedState.ON_GROUND, 10.0)
    assert "Landed" in f.texts()
    f.run_until(lambda s: not s.armed, 2.5)


def test_wind_estimate_fed_to_the_controller_cancels_a_steady_wind(airframe: Airframe) -> None:
    # The wind observer reads the raw specific force; an accelerometer turn-on bias (unobservable in a hover, so not
    # removed by the estimator either) would read as a wind force: this test is about the observer, so none.
    airframe = replace(airframe, sensors=replace(airframe.sensors, accel_turn_on_bias_m_s2=0.0))
    from sitl.physics.wind import WindConfig

    errors = {}
    for we_type in (0, 1):  # none, the drag observer
        f = Flight(airframe, noise=True)
        f.plant = Plant(airframe, PlantConfig(noise=True, wind=WindConfig(mean_ned_m_s=(3.0, 0.0, 0.0))),
                        np.random.default_rng(3))
        f.params.set("WE_TYPE", we_type)
        # on the truth: in a hover the EKF's horizontal accelerometer bias is unobservable and takes up part of a
        # steady wind force, which this test of the observer is not about
        f.params.set("EST_SOURCE", 0)
        f.arm_when_ready()
        f.core.takeoff(2.0)
        f.run_until(lambda s: s.mode is FlightMode.HOLD, 15.0)
        f.run(6.0)
        last = f.statuses[-1000:]
        errors[we_type] = sum(s.tracking_error_m for s in last) / len(last)
    assert errors[0] > 0.05  # the steady wind pushes the vehicle off its hold point
    assert errors[1] < 0.2 * errors[0]


def test_a_plan_the_generators_refuse_is_reported_and_the_vehicle_holds(airframe: Airframe,
                                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    from autopilot.guidance.trajectory import TrajectoryError

    f = Flight(airframe)
    f.arm_when_ready()
    f.core.takeoff(2.0)
    f.run_until(lambda s: s.mode is FlightMode.HOLD, 10.0)

    def refuse(*args: object, **kwargs: object) -> None:
        raise TrajectoryError("points", "x", "test refusal")

    monkeypatch.setattr(f.core._guidance, "plan_land", refuse)
    result = f.core.land()
    assert result.result is MavResult.FAILED and "test refusal" in result.text
    assert f.core.status().mode is FlightMode.HOLD
    f.events += [(f.t, e) for e in f.core.pop_events()]
    assert any("land: cannot plan" in t for t in f.texts())
    f.run(1.0)
    assert f.core.status().alt_rel_m == pytest.approx(2.0, abs=0.05)


@pytest.mark.parametrize("nominal_mass_kg", [0.18, 0.05])
def test_adaptive_controller_takes_off_and_learns_the_mass(airframe: Airframe,
                                                          nominal_mass_kg: float) -> None:
    # GIVEN the adaptive controller with a right or badly wrong nominal mass (the paper's 0.05 kg)
    params = make_param_store()
    params.set("NOM_MASS", nominal_mass_kg)
    f = Flight(airframe, controller="adaptive", params=params)
    f.arm_when_ready()
    # WHEN it takes off (spinning up on the ground first) and holds
    assert f.core.takeoff(3.0).accepted
    f.run_until(lambda s: s.mode is FlightMode.HOLD, 15.0)
    f.run(10.0)
    # THEN the mass estimate is the plant's and the vehicle holds its altitude
    controller = f.core._chain.controller
    mass_hat = controller.alpha_hat[0]  # type: ignore[attr-defined]
    assert mass_hat == pytest.approx(airframe.mass_kg, rel=0.05)
    hold = f.statuses[-1000:]
    assert max(abs(s.alt_rel_m - 3.0) for s in hold) < 0.05


def test_takeoff_while_disarmed_is_flown_when_armed_and_hold_on_the_ground(airframe: Airframe) -> None:
    """PX4's (and QGroundControl's) order: NAV_TAKEOFF while disarmed keeps TAKEOFF mode and the altitude; ARM
    then climbs there. Hold may be selected on the ground, armed or not."""
    f = Flight(airframe)
    f.run_until(lambda s: s.arming_ok, 15.0)  # the EKF: GPS checks held EKF2_REQ_GPS_H (10 s) first
    assert f.core.hold().accepted and f.core.status().mode is FlightMode.HOLD  # disarmed, on the ground
    assert f.core.takeoff(600.0).result is MavResult.DENIED  # still validated
    pending = f.core.takeoff(4.0)
    assert pending.accepted and pending.text == "takeoff to 4.0 m when armed"
    status = f.run(1.0)
    assert status.mode is FlightMode.TAKEOFF and not status.armed and status.landed_state is MavLandedState.ON_GROUND
    assert f.core.arm().accepted
    status = f.run_until(lambda s: s.mode is FlightMode.HOLD, 15.0)
    assert status.alt_rel_m == pytest.approx(4.0, abs=0.1) and status.armed
    assert f.modes() == [FlightMode.HOLD, FlightMode.TAKEOFF, FlightMode.HOLD]
    # a go-to flies in HOLD mode; Hold (QGC's pause) during it stops the vehicle where it is
    lat, lon, _ = geodetic_from_ned(HOME, (40.0, 0.0, 0.0))
    assert f.core.reposition(lat, lon, None).accepted
    f.run(3.0)
    paused = f.core.hold()
    assert paused.accepted and paused.reason is not CommandReason.ALREADY_HOLDING
    f.run(6.0)
    north = f.core.status().pos_ned_m[0]
    f.run(4.0)
    assert 2.0 < north < 25.0 and abs(f.core.status().pos_ned_m[0] - north) < 0.1
    assert f.core.hold().reason is CommandReason.ALREADY_HOLDING
    # a takeoff kept while disarmed is dropped by another mode: arming then stays on the ground
    f.core.land()
    f.run_until(lambda s: not s.armed, 30.0)
    assert f.core.takeoff(3.0).accepted and f.core.set_mode(FlightMode.READY).accepted
    assert f.core.arm().accepted
    f.run(2.0)
    assert f.core.status().landed_state is MavLandedState.ON_GROUND and f.core.status().mode is FlightMode.READY
