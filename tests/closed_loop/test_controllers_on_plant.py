"""The controllers flown in-process on the real plant (sitl.physics.plant) through the runner's MAVLink frames.

Every flight starts in hover (rotors at the hover speed) at 3 m altitude, yaw as stated, sensor noise on
(seeded) unless stated, motor lag and limits on, 1 kHz physics, 500 Hz control.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.control import CONTROLLER_NAMES
from autopilot.flight.follower import FollowerStep, TrajectoryFollower
from autopilot.flight.param_table import make_param_store
from autopilot.guidance.trajectory import Hold
from autopilot.model.frames import euler_from_quat
from autopilot.model.vehicle import Airframe
from sitl.experiments.metrics import settling_time_s, wind_relative_errors
from sitl.physics.plant import PlantConfig, WindConfig
from sitl.runner import FrameRecord, Runner, RunResult

START = (0.0, 0.0, -3.0)
SEED = 2024


def fly_to(airframe: Airframe, controller: str, target: tuple[float, float, float], duration_s: float, *,
           yaw_rad: float = 0.0, params: dict[str, float] | None = None, wind: WindConfig | None = None,
           noise: bool = True, estimator: str | None = None, compensate: bool = False,
           ) -> tuple[RunResult, list[FollowerStep]]:
    """Hover at START, then hold ``target`` (a step) for ``duration_s``; the follower's steps recorded."""
    store = make_param_store()
    if params:
        store.update(params)
    config = PlantConfig(noise=noise, wind=wind or WindConfig(), initial_pos_ned_m=START, initial_yaw_rad=yaw_rad,
                         initial_motor_speeds_rad_s=(airframe.hover_speed_rad_s,) * 4)
    follower = TrajectoryFollower(airframe, store, controller, Hold(target, yaw_rad), origin=config.home,
                                  wind_estimator=estimator, compensate=compensate)
    steps: list[FollowerStep] = []

    def record(_rec: FrameRecord) -> None:
        assert follower.last is not None
        steps.append(follower.last)

    result = Runner(airframe, config, np.random.default_rng(SEED)).run(follower, duration_s, on_frame=record)
    return result, steps


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_hover_holds(airframe: Airframe, controller: str) -> None:
    # GIVEN hover at 3 m with noisy sensors  WHEN holding the start point for 3 s
    result, _ = fly_to(airframe, controller, START, 3.0)
    # THEN the vehicle stays within 1 cm, level, at the hover command
    err = result.pos_error_m
    assert np.max(err) < 0.01, f"{controller}: drifted {np.max(err):.4f} m"
    tilt = [max(abs(a) for a in euler_from_quat(tuple(q))[:2]) for q in result.q_ned_frd]
    assert max(tilt) < math.radians(1.0)
    hover = airframe.hover_command
    assert np.allclose(result.commands[-250:].mean(axis=0), hover, atol=0.01)
    assert not np.any(result.landed)


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_north_step_response(airframe: Airframe, controller: str) -> None:
    # GIVEN hover  WHEN the setpoint steps 1 m north
    target = (START[0] + 1.0, START[1], START[2])
    result, _ = fly_to(airframe, controller, target, 5.0)
    north = result.pos_ned_m[:, 0] - START[0]
    t = result.time_s
    # THEN it rises to 90 % within 2 s, overshoots by at most 5 cm, settles within 2 cm by 3.5 s
    assert np.all(north[t >= 2.0] >= 0.9), f"{controller}: too slow: {north[np.searchsorted(t, 2.0)]:.3f} m at 2 s"
    assert north.max() <= 1.05, f"{controller}: overshoot {north.max() - 1.0:.3f} m"
    assert np.all(np.abs(north[t >= 3.5] - 1.0) <= 0.02)
    # and it does not disturb the other axes by more than 5 cm
    assert np.max(np.abs(result.pos_ned_m[:, 1] - START[1])) < 0.05
    assert np.max(np.abs(result.pos_ned_m[:, 2] - START[2])) < 0.05


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
def test_altitude_step_response(airframe: Airframe, controller: str) -> None:
    # GIVEN hover at 3 m  WHEN the setpoint steps 1 m up
    target = (START[0], START[1], START[2] - 1.0)
    result, _ = fly_to(airframe, controller, target, 4.0)
    climb = -(result.pos_ned_m[:, 2] - START[2])
    t = result.time_s
    # THEN 90 % within 1.5 s, at most 5 cm overshoot, within 1 cm after 3 s
    assert np.all(climb[t >= 1.5] >= 0.9), f"{controller}: climb {climb[np.searchsorted(t, 1.5)]:.3f} m at 1.5 s"
    assert climb.max() <= 1.05, f"{controller}: overshoot {climb.max() - 1.0:.3f} m"
    assert np.all(np.abs(climb[t >= 3.0] - 1.0) <= 0.01)
    assert np.max(np.hypot(result.pos_ned_m[:, 0], result.pos_ned_m[:, 1])) < 0.02


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
@pytest.mark.parametrize(("yaw_deg", "offset", "axis", "sign"), [
    (0.0, (1.0, 0.0, 0.0), "pitch", -1.0),     # facing north, target north: nose down
    (0.0, (0.0, 1.0, 0.0), "roll", +1.0),      # facing north, target east: right wing down
    (90.0, (1.0, 0.0, 0.0), "roll", -1.0),     # facing east, target north (to the left): left wing down
    (90.0, (0.0, 1.0, 0.0), "pitch", -1.0),    # facing east, target east: nose down
])
def test_direction(airframe: Airframe, controller: str, yaw_deg: float, offset: tuple[float, float, float],
                   axis: str, sign: float) -> None:
    # GIVEN hover with a yaw  WHEN the target is 1 m away horizontally
    target = (START[0] + offset[0], START[1] + offset[1], START[2])
    result, _ = fly_to(airframe, controller, target, 0.4, yaw_rad=math.radians(yaw_deg), noise=False)
    roll, pitch, _ = euler_from_quat(tuple(result.q_ned_frd[-1]))
    angle = roll if axis == "roll" else pitch
    # THEN it tilts the right way (more than 2 deg) and accelerates toward the target
    assert sign * angle > math.radians(2.0), f"{controller}: {axis} = {math.degrees(angle):.2f} deg"
    direction = np.asarray(offset[:2]) / np.linalg.norm(offset[:2])
    assert float(result.final_state.vel_ned_m_s[0] * direction[0]
                 + result.final_state.vel_ned_m_s[1] * direction[1]) > 0.05


@pytest.mark.parametrize("controller", CONTROLLER_NAMES)
@pytest.mark.parametrize("up_m", [1.0, -1.0])
def test_vertical_direction(airframe: Airframe, controller: str, up_m: float) -> None:
    # GIVEN hover  WHEN the target is above (below)  THEN the vehicle climbs (sinks) and stays level
    result, _ = fly_to(airframe, controller, (START[0], START[1], START[2] - up_m), 0.2, noise=False)
    assert -result.final_state.vel_ned_m_s[2] * up_m > 0.1
    assert np.all(np.abs(result.pos_ned_m[:, :2]) < 1e-3)


def test_adaptive_reduces_the_wrong_mass_z_error(airframe: Airframe) -> None:
    # GIVEN the paper's wrong mass (0.05 kg for 0.18) in the nominal model, adaptation gains at their defaults
    params = {"NOM_MASS": 0.05}
    fl, _ = fly_to(airframe, "fl", START, 8.0, params=params)
    adaptive, steps = fly_to(airframe, "adaptive", START, 8.0, params=params)

    def z_err(r: RunResult) -> float:
        return float(np.mean(-(r.pos_ned_m[r.time_s >= 6.0, 2] - START[2])))

    # THEN feedback linearization sags by about g (m/m_hat - 1) / Kp_z = 1.0 m; adaptation removes >= 90 % of it
    assert z_err(fl) < -0.8
    assert abs(z_err(adaptive)) <= 0.1 * abs(z_err(fl))
    # and alpha_hat stays physical and bounded, with the mass near the truth
    alpha = np.array([s.alpha_hat for s in steps])
    assert np.all(np.isfinite(alpha))
    assert np.all(alpha[:, 0] >= 0.02) and np.all(alpha[:, 0] <= 1.0)
    assert np.all(alpha[:, 1:4] > 0.0) and np.all(alpha[:, 1:4] <= 5e-3)
    assert abs(alpha[-1, 0] - airframe.mass_kg) < 0.02
    # settling: the mass estimate moves by less than 1 % over the last second
    last = adaptive.time_s >= 7.0
    assert np.ptp(alpha[last, 0]) < 0.01 * alpha[-1, 0]


def test_wind_estimate_converges(airframe: Airframe) -> None:
    # The wind observer reads the raw specific force; an accelerometer turn-on bias (unobservable in a hover, so not
    # removed by the estimator either) would read as a wind force: this test is about the observer, so none.
    airframe = dataclasses.replace(airframe, sensors=dataclasses.replace(airframe.sensors, accel_turn_on_bias_m_s2=0.0))
    # GIVEN a steady 3 m/s wind from the south-west (toward north-east) on a hovering vehicle, noisy sensors
    wind = (3.0 / math.sqrt(2.0), 3.0 / math.sqrt(2.0), 0.0)
    result, steps = fly_to(airframe, "fl", START, 6.0, wind=WindConfig(mean_ned_m_s=wind), estimator="drag",
                           compensate=True)
    est = np.array([s.wind.wind_ned_m_s for s in steps if s.wind is not None])
    valid = np.array([s.wind.valid for s in steps if s.wind is not None])
    rel = wind_relative_errors(est, wind)
    # THEN the estimate is within 10 % of the true wind by 5 s and stays there
    settle = settling_time_s(result.time_s, (rel < 0.1) & valid)
    assert settle is not None and settle <= 5.0, f"settling time {settle}"
    assert rel[-1] < 0.05
    # and with its force compensated the vehicle holds its position within 5 cm after 2 s
    assert np.max(result.pos_error_m[result.time_s >= 2.0]) < 0.05
