"""One experiment flight: a trajectory flown by one controller on the plant, in-process, recorded as arrays.

The vehicle starts in hover at the trajectory's start (position and yaw of ``trajectory.sample(0)``, rotors at
the hover speed, at rest), as the paper's simulations do; there is no take-off. The autopilot is
:class:`autopilot.flight.follower.TrajectoryFollower` (state estimate from the frame, optional wind estimator,
controller, mixer), flown by :class:`sitl.runner.Runner` through the same MAVLink frames as the UDP path, with
the plant's motor lag and limits on; sensor noise is off unless ``noise`` is True.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from autopilot.estimation.base import EstimatorSource, make_estimator
from autopilot.flight.follower import FollowerStep, TrajectoryFollower
from autopilot.flight.param_table import make_param_store
from autopilot.guidance.trajectory import Trajectory
from autopilot.model.vehicle import Airframe
from sitl.experiments.metrics import altitude_errors_m, mean_over_last, position_errors_m, rms
from sitl.physics.plant import PlantConfig, WindConfig
from sitl.runner import FrameRecord, Runner

FRAME_RATE_HZ = 500.0
"""Control (lockstep frame) rate of every experiment; physics runs at the plant's 1 kHz."""


@dataclass(frozen=True)
class FlightSpec:
    """What to fly. ``params`` override the defaults of :func:`autopilot.flight.param_table.make_param_store`."""

    name: str
    trajectory: Trajectory
    controller: str
    duration_s: float
    params: Mapping[str, float] | None = None
    wind: WindConfig = WindConfig()
    wind_estimator: str | None = None
    compensate: bool = False
    extra_estimators: Sequence[str] = ()
    noise: bool = False
    seed: int = 0
    aero_effects: tuple[str, ...] | None = None
    """The plant's rotor aero effects (``PlantConfig.aero_effects``); None: the airframe file's switches."""
    estimator_source: int = 0
    """EST_SOURCE of the flight: 0 the truth, 1 the EKF (flown on from ``start_time_s``: before it the vehicle
    hovers on the truth while the filter converges, and the trajectory starts then)."""
    start_time_s: float = 0.0


@dataclass(frozen=True)
class Flight:
    """A flown experiment: per-frame arrays (N rows), SI units, NED; the true state, not the estimate."""

    spec: FlightSpec
    time_s: np.ndarray
    pos_ned_m: np.ndarray
    vel_ned_m_s: np.ndarray
    setpoint_pos_ned_m: np.ndarray
    setpoint_vel_ned_m_s: np.ndarray
    wind_true_ned_m_s: np.ndarray
    commands: np.ndarray
    alpha_hat: np.ndarray | None
    """(N, 5) [m, I_roll, I_pitch, I_yaw, m r] for the adaptive controller, else None."""
    wind_est_ned_m_s: np.ndarray | None
    """(N, 3) of the primary wind estimator, else None."""
    wind_est_valid: np.ndarray | None
    extra_wind_est_ned_m_s: tuple[np.ndarray, ...]
    """(N, 3) per passive estimator, in ``spec.extra_estimators`` order."""
    extra_wind_est_valid: tuple[np.ndarray, ...]
    saturated: np.ndarray
    """(N,) True on frames where the mixer reported any saturation."""

    @property
    def pos_errors_m(self) -> np.ndarray:
        return position_errors_m(self.pos_ned_m, self.setpoint_pos_ned_m)

    @property
    def rms_pos_m(self) -> float:
        return rms(self.pos_errors_m)

    @property
    def max_pos_m(self) -> float:
        return float(np.max(self.pos_errors_m))

    @property
    def altitude_errors_m(self) -> np.ndarray:
        return altitude_errors_m(self.pos_ned_m, self.setpoint_pos_ned_m)

    @property
    def z_ss_err_signed_m(self) -> float:
        """Mean altitude error (up) over the last 5 s: negative below the setpoint."""
        return mean_over_last(self.time_s, self.altitude_errors_m)


def start_config(airframe: Airframe, trajectory: Trajectory, wind: WindConfig, noise: bool,
                 aero_effects: tuple[str, ...] | None = None) -> PlantConfig:
    """The plant in hover at the trajectory's start: position, yaw, rotors at the hover speed."""
    start = trajectory.sample(0.0)
    return PlantConfig(noise=noise, wind=wind, initial_pos_ned_m=start.pos_ned_m, initial_yaw_rad=start.yaw_rad,
                       initial_motor_speeds_rad_s=(airframe.hover_speed_rad_s,) * 4, aero_effects=aero_effects)


def fly(airframe: Airframe, spec: FlightSpec) -> Flight:
    """Fly ``spec`` from hover at the trajectory's start; deterministic for ``spec.seed``."""
    params = make_param_store()
    if spec.params:
        params.update(dict(spec.params))
    config = start_config(airframe, spec.trajectory, spec.wind, spec.noise, spec.aero_effects)
    estimator = make_estimator(EstimatorSource(spec.estimator_source), params)
    follower = TrajectoryFollower(airframe, params, spec.controller, spec.trajectory, origin=config.home,
                                  wind_estimator=spec.wind_estimator, compensate=spec.compensate,
                                  extra_estimators=spec.extra_estimators, start_time_s=spec.start_time_s,
                                  estimator=estimator, estimate_from_s=spec.start_time_s)
    steps: list[FollowerStep] = []

    def record(_rec: FrameRecord) -> None:
        assert follower.last is not None
        steps.append(follower.last)

    runner = Runner(airframe, config, np.random.default_rng(spec.seed), FRAME_RATE_HZ)
    result = runner.run(follower, spec.duration_s, on_frame=record)
    alpha = (np.array([s.alpha_hat for s in steps], dtype=float)
             if steps and steps[0].alpha_hat is not None else None)
    est = valid = None
    if spec.wind_estimator is not None:
        est = np.array([s.wind.wind_ned_m_s if s.wind is not None else (np.nan,) * 3 for s in steps], dtype=float)
        valid = np.array([s.wind is not None and s.wind.valid for s in steps], dtype=bool)
    extra = tuple(np.array([s.extra_wind[k].wind_ned_m_s for s in steps], dtype=float)
                  for k in range(len(spec.extra_estimators)))
    extra_valid = tuple(np.array([s.extra_wind[k].valid for s in steps], dtype=bool)
                        for k in range(len(spec.extra_estimators)))
    return Flight(
        spec=spec, time_s=result.time_s, pos_ned_m=result.pos_ned_m, vel_ned_m_s=result.vel_ned_m_s,
        setpoint_pos_ned_m=result.setpoint_pos_ned_m, setpoint_vel_ned_m_s=result.setpoint_vel_ned_m_s,
        wind_true_ned_m_s=result.wind_ned_m_s, commands=result.commands, alpha_hat=alpha,
        wind_est_ned_m_s=est, wind_est_valid=valid, extra_wind_est_ned_m_s=extra, extra_wind_est_valid=extra_valid,
        saturated=np.array([s.mixer.saturation.any for s in steps], dtype=bool),
    )
