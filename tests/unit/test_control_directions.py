"""Every controller, by name: hover at exact weight, and each error pushes the right way (NED/FRD)."""

from __future__ import annotations

import math

import pytest

from autopilot.control import CONTROLLER_NAMES, PARAMS, Controller, ControllerError, make_controller
from autopilot.model.frames import GRAVITY_M_S2, quat_from_euler
from autopilot.model.params import ParamStore
from autopilot.model.types import TrajectoryPoint, VehicleState
from autopilot.model.vehicle import Airframe

DT = 0.002
HOVER_POS = (0.0, 0.0, -10.0)


def controller(name: str, airframe: Airframe, **overrides: float) -> Controller:
    params = ParamStore(PARAMS)
    params.update(overrides)
    return make_controller(name, params, airframe)


def state(pos=HOVER_POS, vel=(0.0, 0.0, 0.0), euler=(0.0, 0.0, 0.0), rate=(0.0, 0.0, 0.0)) -> VehicleState:
    return VehicleState(time_s=0.0, pos_ned_m=pos, vel_ned_m_s=vel, q_ned_frd=quat_from_euler(*euler),
                        rate_frd_rad_s=rate, specific_force_frd_m_s2=(0.0, 0.0, -GRAVITY_M_S2))


def test_names_and_protocol(airframe: Airframe) -> None:
    assert CONTROLLER_NAMES == ("fl", "adaptive", "geometric")
    for name in CONTROLLER_NAMES:
        c = controller(name, airframe)
        assert isinstance(c, Controller)
        assert c.name == name
    with pytest.raises(ValueError, match="fl, adaptive, geometric"):
        make_controller("pid", ParamStore(PARAMS), airframe)


def test_parameter_names_fit_mavlink() -> None:
    names = [p.name for p in PARAMS]
    assert len(names) == len(set(names))
    assert all(len(n) <= 16 for n in names)


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_hover_at_exact_weight_with_zero_error(name: str, airframe: Airframe) -> None:
    c = controller(name, airframe)
    w = c.update(state(), TrajectoryPoint(pos_ned_m=HOVER_POS), DT)
    assert w.thrust_n == pytest.approx(0.18 * GRAVITY_M_S2, rel=1e-12)
    assert max(abs(t) for t in w.torque_frd_nm) < 1e-15


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
@pytest.mark.parametrize(("yaw", "offset", "axis", "sign"), [
    (0.0, (1.0, 0.0, 0.0), 1, -1.0),             # target north, facing north: pitch nose down
    (0.0, (0.0, 1.0, 0.0), 0, +1.0),             # target east, facing north: roll right
    (0.0, (-1.0, 0.0, 0.0), 1, +1.0),            # target south: nose up
    (math.pi / 2, (1.0, 0.0, 0.0), 0, -1.0),     # facing east, target north (to the left): roll left
    (math.pi / 2, (0.0, 1.0, 0.0), 1, -1.0),     # facing east, target east (ahead): nose down
])
def test_horizontal_error_tilts_toward_the_target(name: str, airframe: Airframe, yaw: float, offset, axis: int,
                                                  sign: float) -> None:
    c = controller(name, airframe)
    sp = TrajectoryPoint(pos_ned_m=(offset[0], offset[1], HOVER_POS[2]), yaw_rad=yaw)
    w = c.update(state(euler=(0.0, 0.0, yaw)), sp, DT)
    torque = w.torque_frd_nm
    assert sign * torque[axis] > 1e-6
    assert abs(torque[1 - axis]) < 1e-9 * abs(torque[axis]) + 1e-15


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_altitude_error_changes_thrust_the_right_way(name: str, airframe: Airframe) -> None:
    c = controller(name, airframe)
    weight = 0.18 * GRAVITY_M_S2
    up = c.update(state(), TrajectoryPoint(pos_ned_m=(0.0, 0.0, -11.0)), DT)      # target 1 m higher
    down = c.update(state(), TrajectoryPoint(pos_ned_m=(0.0, 0.0, -9.0)), DT)
    assert up.thrust_n > weight * 1.05
    assert down.thrust_n < weight * 0.95
    sinking = c.update(state(vel=(0.0, 0.0, 1.0)), TrajectoryPoint(pos_ned_m=HOVER_POS), DT)
    assert sinking.thrust_n > weight


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_yaw_error_gives_yaw_torque_of_the_right_sign(name: str, airframe: Airframe) -> None:
    c = controller(name, airframe)
    right = c.update(state(), TrajectoryPoint(pos_ned_m=HOVER_POS, yaw_rad=0.3), DT)
    left = c.update(state(), TrajectoryPoint(pos_ned_m=HOVER_POS, yaw_rad=-0.3), DT)
    assert right.torque_frd_nm[2] > 0.0 > left.torque_frd_nm[2]
    # across the +-pi seam the short way round: at yaw 3.0 a target of -3.0 is 0.28 rad clockwise
    seam = c.update(state(euler=(0.0, 0.0, 3.0)), TrajectoryPoint(pos_ned_m=HOVER_POS, yaw_rad=-3.0), DT)
    assert seam.torque_frd_nm[2] > 0.0


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_rate_damping_opposes_motion(name: str, airframe: Airframe) -> None:
    c = controller(name, airframe)
    w = c.update(state(rate=(1.0, -1.0, 0.5)), TrajectoryPoint(pos_ned_m=HOVER_POS), DT)
    assert w.torque_frd_nm[0] < 0.0 < w.torque_frd_nm[1]
    assert w.torque_frd_nm[2] < 0.0


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_disturbance_force_is_cancelled(name: str, airframe: Airframe) -> None:
    # a force pushing north must be met by tilting south (nose up) with no position error
    c = controller(name, airframe, NOM_DRAG_XY=0.0)
    c.set_disturbance_force_ned((0.2, 0.0, 0.0))
    w = c.update(state(), TrajectoryPoint(pos_ned_m=HOVER_POS), DT)
    assert w.torque_frd_nm[1] > 0.0
    c.set_disturbance_force_ned((0.0, 0.0, 0.3))                  # pushed down: more thrust
    w = c.update(state(), TrajectoryPoint(pos_ned_m=HOVER_POS), DT)
    assert w.thrust_n == pytest.approx(0.18 * GRAVITY_M_S2 + 0.3, rel=1e-12)
    c.reset()
    w = c.update(state(), TrajectoryPoint(pos_ned_m=HOVER_POS), DT)
    assert w.thrust_n == pytest.approx(0.18 * GRAVITY_M_S2, rel=1e-12)
    with pytest.raises(ControllerError, match="force_ned_n"):
        c.set_disturbance_force_ned((0.0, math.nan, 0.0))


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_tilt_limit_holds_for_a_huge_error(name: str, airframe: Airframe) -> None:
    # GIVEN a target 1 km north, WHEN the vehicle is already at the tilt limit, THEN it asks for no more pitch
    prefix = "GEO" if name == "geometric" else "FL"
    c = controller(name, airframe, **{f"{prefix}_TILT_MAX": 0.5})
    far = TrajectoryPoint(pos_ned_m=(1000.0, 0.0, HOVER_POS[2]))
    at_limit = c.update(state(euler=(0.0, -0.5, 0.0)), far, DT)
    assert abs(at_limit.torque_frd_nm[1]) < 1e-3 * 0.00025 * 100
    beyond = c.update(state(euler=(0.0, -0.6, 0.0)), far, DT)
    assert beyond.torque_frd_nm[1] > 0.0                            # pulls back toward the limit


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_invalid_dt_is_rejected(name: str, airframe: Airframe) -> None:
    c = controller(name, airframe)
    for bad in (0.0, -0.002, math.nan):
        with pytest.raises(ControllerError, match="dt_s"):
            c.update(state(), TrajectoryPoint(pos_ned_m=HOVER_POS), bad)


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_gains_follow_parameter_changes(name: str, airframe: Airframe) -> None:
    params = ParamStore(PARAMS)
    c = make_controller(name, params, airframe)
    sp = TrajectoryPoint(pos_ned_m=(0.0, 0.0, -11.0))
    before = c.update(state(), sp, DT).thrust_n
    params.set("NOM_MASS", 0.36)
    after = c.update(state(), sp, DT).thrust_n
    assert after == pytest.approx(2.0 * before, rel=1e-9)
