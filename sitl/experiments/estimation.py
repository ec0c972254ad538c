"""Scoring the error-state EKF on the plant: flights in-process, the estimate against the plant's true state.

:func:`fly_scored` flies the flight core (on whatever estimate it is configured to fly on) through the real
lockstep frames with :class:`sitl.runner.Runner`, feeds every frame to an :class:`~autopilot.estimation.eskf.Eskf`
(the one the core flies on, when it flies on one, else its own), and records the estimate, its reported
uncertainty and status next to the truth (:class:`~sitl.physics.plant.PlantState`, exact doubles, never seen
by the filter). :class:`EstimatorTrace` holds the arrays and the error metrics the issue asks for.

The standard flights (:data:`HOVER_SCRIPT`, :func:`box_mission`) start on the ground at home; the vehicle arms
at ``ARM_AT_S`` (after the GPS checks have held for EKF2_REQ_GPS_H) and takes off.

Pure (no I/O but the optional frame log).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from autopilot.estimation.eskf import Eskf
from autopilot.estimation.eskf_params import EskfConfig
from autopilot.estimation.eskf_state import euler_of, wrap_pi
from autopilot.flight.core import AutopilotCore
from autopilot.flight.param_table import make_param_store
from autopilot.flight.script import ScriptedStart, parse_script
from autopilot.hil.sensor_adapter import sensor_frame_from_sim
from autopilot.mission.plan_file import parse_plan
from autopilot.model.frames import (
    DEFAULT_HOME,
    GeoPoint,
    geodetic_from_ned,
    ned_from_geodetic,
    quat_conjugate,
    quat_multiply,
)
from autopilot.model.vehicle import Airframe
from sitl.physics.plant import PlantConfig
from sitl.runner import FrameRecord, Runner

ARM_AT_S = 12.0
HOVER_SCRIPT = f"""
[[command]]
at_s = {ARM_AT_S}
action = "arm"
retry_s = 20.0

[[command]]
at_s = {ARM_AT_S + 0.5}
action = "takeoff"
alt_m = 5.0
retry_s = 5.0
"""

MISSION_SCRIPT = f"""
[[command]]
at_s = {ARM_AT_S}
action = "arm"
retry_s = 20.0

[[command]]
at_s = {ARM_AT_S + 0.5}
action = "param"
name = "MPC_XY_CRUISE"
value = 5.0

[[command]]
at_s = {ARM_AT_S + 0.5}
action = "mission_start"
retry_s = 5.0
"""


def box_mission(side_m: float = 40.0, alt_m: float = 5.0) -> str:
    """A QGC WPL 110 square mission at ``alt_m`` (takeoff, four corners, back, land)."""
    corners = [(0.0, 0.0), (side_m, 0.0), (side_m, side_m), (0.0, side_m), (0.0, 0.0)]
    lines = ["QGC WPL 110", f"0\t1\t0\t16\t0\t0\t0\t0\t{DEFAULT_HOME.lat_deg:.7f}\t{DEFAULT_HOME.lon_deg:.7f}\t"
             f"{DEFAULT_HOME.alt_m}\t1", f"1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t{alt_m}\t1"]
    for i, (n, e) in enumerate(corners, start=2):
        lat, lon, _ = geodetic_from_ned(DEFAULT_HOME, (n, e, 0.0))
        lines.append(f"{i}\t0\t3\t16\t0\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t{alt_m}\t1")
    lines.append(f"{len(corners) + 2}\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class EstimatorTrace:
    """Per-frame arrays (N rows), SI units: estimate and truth; ``pos_sd_ned_m`` the reported 1 sigma."""

    time_s: np.ndarray
    est_pos_ned_m: np.ndarray
    true_pos_ned_m: np.ndarray
    est_vel_ned_m_s: np.ndarray
    true_vel_ned_m_s: np.ndarray
    tilt_err_rad: np.ndarray
    yaw_err_rad: np.ndarray
    pos_sd_ned_m: np.ndarray
    pos_horiz_accuracy_m: np.ndarray
    pos_horiz_valid: np.ndarray
    attitude_valid: np.ndarray
    gps_glitch: np.ndarray
    test_ratio_pos: np.ndarray
    armed: np.ndarray
    gps_time_s: np.ndarray
    gps_err_ned_m: np.ndarray
    """Raw GPS fix minus the truth at the fix's measurement time."""

    def window(self, t0: float, t1: float) -> np.ndarray:
        return (self.time_s >= t0) & (self.time_s < t1)

    def horiz_err_m(self) -> np.ndarray:
        return np.asarray(np.linalg.norm((self.est_pos_ned_m - self.true_pos_ned_m)[:, :2], axis=1))

    def rms(self, what: str, t0: float, t1: float) -> float:
        """RMS over [t0, t1) of ``horiz``, ``vert``, ``vel``, ``tilt`` (rad), ``yaw`` (rad) or ``gps_horiz``."""
        if what == "gps_horiz":
            m = (self.gps_time_s >= t0) & (self.gps_time_s < t1)
            return float(np.sqrt(np.mean(np.sum(self.gps_err_ned_m[m, :2] ** 2, axis=1))))
        m = self.window(t0, t1)
        err = {
            "horiz": self.horiz_err_m(),
            "vert": self.est_pos_ned_m[:, 2] - self.true_pos_ned_m[:, 2],
            "vel": np.linalg.norm(self.est_vel_ned_m_s - self.true_vel_ned_m_s, axis=1),
            "tilt": self.tilt_err_rad,
            "yaw": self.yaw_err_rad,
        }[what]
        return float(np.sqrt(np.mean(err[m] ** 2)))

    def coverage(self, t0: float, t1: float) -> float:
        """Share of samples in [t0, t1) whose per-axis horizontal error is within the reported 1 sigma."""
        m = self.window(t0, t1)
        err = np.abs(self.est_pos_ned_m[m, :2] - self.true_pos_ned_m[m, :2])
        return float(np.mean(err <= self.pos_sd_ned_m[m, :2]))


def attitude_errors(q_est: tuple[float, float, float, float],
                    q_true: tuple[float, float, float, float]) -> tuple[float, float]:
    """(tilt error, yaw error) in rad: tilt = angle between the body z axes; yaw = difference of Euler yaws."""
    dq = quat_multiply(quat_conjugate(q_true), q_est)
    w, x, y, z = dq
    # tilt: the rotation's component about horizontal axes: angle between the true and estimated body z in NED
    tilt = 2.0 * math.asin(min(1.0, math.sqrt(x * x + y * y)))
    yaw = wrap_pi(euler_of(q_est)[2] - euler_of(q_true)[2])
    return tilt, abs(yaw)


class _Recorder:
    """The on_frame hook: feeds the filter and records the rows."""

    def __init__(self, eskf: Eskf, home: GeoPoint) -> None:
        self.eskf, self.home = eskf, home
        self.rows: list[tuple[float, ...]] = []
        self.truth_by_usec: dict[int, tuple[float, float, float]] = {}
        self.gps_rows: list[tuple[float, float, float, float]] = []

    def __call__(self, rec: FrameRecord) -> None:
        eskf = self.eskf
        est = eskf.update(sensor_frame_from_sim(rec.frame, rec.frame.is_reset), self.home)
        st = rec.state
        self.truth_by_usec[rec.time_usec] = st.pos_ned_m
        g = rec.readings.gps
        if g is not None and g.time_usec in self.truth_by_usec:
            gp = ned_from_geodetic(self.home, g.lat_deg, g.lon_deg, g.alt_m)
            tp = self.truth_by_usec[g.time_usec]
            self.gps_rows.append((g.time_usec * 1e-6, gp[0] - tp[0], gp[1] - tp[1], gp[2] - tp[2]))
        status = eskf.status
        var = eskf.variances()
        tilt, yaw = attitude_errors(est.q_ned_frd, st.q_ned_frd) if eskf.aligned else (math.nan, math.nan)
        self.rows.append((rec.time_usec * 1e-6, *est.pos_ned_m, *st.pos_ned_m, *est.vel_ned_m_s, *st.vel_ned_m_s,
                          tilt, yaw, *(math.sqrt(v) for v in var.pos_ned_m2), status.pos_horiz_accuracy_m,
                          status.pos_horiz_valid, status.attitude_valid, bool(status.flags & 1024),
                          status.test_ratio_pos, rec.reply.armed))

    def trace(self) -> EstimatorTrace:
        a = np.asarray(self.rows, dtype=float)
        g = np.asarray(self.gps_rows, dtype=float).reshape(-1, 4)
        return EstimatorTrace(a[:, 0], a[:, 1:4], a[:, 4:7], a[:, 7:10], a[:, 10:13], a[:, 13], a[:, 14],
                              a[:, 15:18], a[:, 18], a[:, 19] != 0, a[:, 20] != 0, a[:, 21] != 0, a[:, 22],
                              a[:, 23] != 0, g[:, 0], g[:, 1:4])


def fly_scored(airframe: Airframe, plant_config: PlantConfig, seed: int, duration_s: float, script_text: str,
               mission_text: str | None = None, controller: str = "fl", eskf_config: EskfConfig | None = None,
               log_path: str | Path | None = None,
               stop: Callable[[FrameRecord], bool] | None = None) -> EstimatorTrace:
    """Fly the core with a script (and mission) and score the EKF against the truth (see the module docstring)."""
    core = AutopilotCore(airframe, make_param_store(), controller=controller)
    mission = parse_plan(mission_text) if mission_text is not None else None
    hook = ScriptedStart(core, mission, parse_script(script_text))
    eskf = Eskf(eskf_config)
    recorder = _Recorder(eskf, plant_config.home)

    class _Scripted:
        def step(self, frame):  # type: ignore[no-untyped-def]
            hook(frame)
            return core.step(frame)

        def current_setpoint(self):  # type: ignore[no-untyped-def]
            return core.current_setpoint()

    with Runner(airframe, plant_config, np.random.default_rng(seed), log_path=log_path) as runner:
        runner.run(_Scripted(), duration_s, on_frame=recorder, stop=stop)
    return recorder.trace()
