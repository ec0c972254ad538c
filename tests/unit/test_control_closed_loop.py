"""Every controller closes the loop on the rigid-body model with motor lag: hover, steps, a helix.

The model (test_control_sim.QuadSim) has the airframe's 30 ms motor lag, speed limits and drag; control at
500 Hz through the mixer. The responses must be well damped: overshoot and settling bounds per axis.
"""

from __future__ import annotations

import math

import pytest
from test_control_sim import FlightLog, fly, hover_sim

from autopilot.control import CONTROLLER_NAMES, PARAMS, make_controller
from autopilot.model.frames import euler_from_quat
from autopilot.model.params import ParamStore
from autopilot.model.types import TrajectoryPoint
from autopilot.model.vehicle import Airframe

START = (0.0, 0.0, -10.0)


def flight(name: str, airframe: Airframe, sp: TrajectoryPoint, seconds: float, **sim_kw: object) -> FlightLog:
    c = make_controller(name, ParamStore(PARAMS), airframe)
    return fly(hover_sim(airframe, **sim_kw), c, lambda t: sp, seconds)


def step_figures(t: list[float], x: list[float], start: float, target: float) -> tuple[float, float]:
    """(overshoot as a fraction of the step, 5 % settling time in s)."""
    span = target - start
    overshoot = max(0.0, max((v - target) / span for v in x))
    band = 0.05 * abs(span)
    settle = next(t[i] for i in range(len(x)) if all(abs(v - target) <= band for v in x[i:]))
    return overshoot, settle


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_hover_holds_exactly(name: str, airframe: Airframe) -> None:
    log = flight(name, airframe, TrajectoryPoint(pos_ned_m=START), 2.0)
    assert max(math.dist(p, START) for p in log.pos) < 1e-9
    assert not any(m.saturation.any for m in log.mixer)


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_north_step_is_well_damped(name: str, airframe: Airframe) -> None:
    log = flight(name, airframe, TrajectoryPoint(pos_ned_m=(1.0, 0.0, START[2])), 4.0)
    overshoot, settle = step_figures(log.t, [p[0] for p in log.pos], 0.0, 1.0)
    assert overshoot < 0.05
    assert settle < 2.5
    assert max(abs(p[1]) for p in log.pos) < 1e-6                         # no cross-coupling into east
    assert max(abs(p[2] - START[2]) for p in log.pos) < 0.04               # altitude held
    pitch = [euler_from_quat(q)[1] for q in log.euler_q]
    assert min(pitch) < -0.05                                              # it got there nose down


@pytest.mark.parametrize(("name", "settle_s"), [("fl", 1.5), ("geometric", 2.0), ("adaptive", 1.5)])
def test_climb_step_is_well_damped(name: str, settle_s: float, airframe: Airframe) -> None:
    # (for the adaptive controller the step is also a disturbance of alpha_hat: see control/adaptive.py)
    log = flight(name, airframe, TrajectoryPoint(pos_ned_m=(0.0, 0.0, START[2] - 1.0)), settle_s + 1.0)
    overshoot, settle = step_figures(log.t, [p[2] for p in log.pos], START[2], START[2] - 1.0)
    assert overshoot < 0.05
    assert settle < settle_s


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_yaw_step_is_well_damped(name: str, airframe: Airframe) -> None:
    log = flight(name, airframe, TrajectoryPoint(pos_ned_m=START, yaw_rad=0.5), 3.0)
    yaw = [euler_from_quat(q)[2] for q in log.euler_q]
    overshoot, settle = step_figures(log.t, yaw, 0.0, 0.5)
    assert overshoot < 0.05
    assert settle < 1.5
    assert max(math.dist(p, START) for p in log.pos) < 0.01


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_helix_is_tracked_closely(name: str, airframe: Airframe) -> None:
    r, w, climb = 1.0, 0.8, 0.2

    def helix(t: float) -> TrajectoryPoint:
        c, s = math.cos(w * t), math.sin(w * t)
        return TrajectoryPoint(
            pos_ned_m=(r * c, r * s, START[2] - climb * t), vel_ned_m_s=(-r * w * s, r * w * c, -climb),
            acc_ned_m_s2=(-r * w * w * c, -r * w * w * s, 0.0), jerk_ned_m_s3=(r * w**3 * s, -r * w**3 * c, 0.0),
            snap_ned_m_s4=(r * w**4 * c, r * w**4 * s, 0.0), yaw_rad=w * t, yaw_rate_rad_s=w)

    c = make_controller(name, ParamStore(PARAMS), airframe)
    log = fly(hover_sim(airframe, pos=(r, 0.0, START[2]), vel=(0.0, r * w, -climb), q=(1.0, 0.0, 0.0, 0.0)),
              c, helix, 8.0)
    errors = [math.dist(p, helix(t).pos_ned_m) for p, t in zip(log.pos, log.t, strict=True)]
    tail = errors[1000:]                                                   # after the 2 s start transient
    assert math.sqrt(sum(e * e for e in tail) / len(tail)) < 0.005
    assert max(errors) < 0.1
