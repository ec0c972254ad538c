"""One sweep run: an in-process flight that is a pure function of its :class:`~.expand.RunConfig` (pure).

What a config flies:

- the airframe: the paper's (``quad_x_paper``) with ``motor_tau_s`` as its motors' time constant and the sensor
  noise sigmas times ``noise_scale`` (noise off at 0); plant and autopilot see the same airframe;
- the controllers' model (NOM_MASS, NOM_IXX, NOM_IYY, NOM_IZZ): the airframe's true mass and inertia, or the
  paper's erroneous set (VI.B, :data:`sitl.experiments.paper.WRONG_PARAMS`), times ``mass_scale`` and
  ``inertia_scale``; then the spec's fixed parameters and EST_SOURCE when the table has it;
- the wind: ``wind_speed_m_s`` from ``wind_from_deg`` (clockwise from north; a wind from 180 deg blows north,
  NED velocity (+v, 0, 0)), Dryden turbulence of ``turbulence_m_s`` when > 0, one 1-cosine gust of
  ``gust_peak_m_s`` along the mean wind's direction (north when there is no mean wind) when non-zero;
- the trajectory: "helix" and "waypoints" kinds are flown by :func:`sitl.experiments.flight.fly` (the paper's
  experiments' flight: from hover at the trajectory's start, flown by
  :class:`~autopilot.flight.follower.TrajectoryFollower`);
  a "mission" is flown by the whole flight core (:class:`autopilot.flight.core.AutopilotCore` with its scripted
  start, through :class:`sitl.runner.Runner`, as :func:`sitl.runner.run_in_process` does) from the ground at
  home: arm at 0.2 s (retried for 2 s), mission start at 1 s; the run ends at ``duration_s``, or once the
  mission is complete and the vehicle disarmed, or once it diverges.

The seed goes to ``numpy.random.default_rng(seed)`` for the plant: the row depends only on the config, never
on the process, the order or the number of workers. Any exception becomes a "failed" row with the error, a
diverging flight (:func:`.metrics.divergence`) a "diverged" row with its metrics; the sweep goes on.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from autopilot.flight.core import AutopilotCore
from autopilot.flight.param_table import make_param_store
from autopilot.flight.script import ScriptedStart, parse_script
from autopilot.guidance.trajectory import Helix, PaperWaypointTrajectory, Trajectory
from autopilot.hil.records import HilActuatorControls, SimFrame
from autopilot.mission.items import MissionState
from autopilot.mission.plan_file import parse_plan
from autopilot.model.types import TrajectoryPoint
from autopilot.model.vehicle import Airframe, load_airframe
from sitl.experiments.flight import FRAME_RATE_HZ, FlightSpec, fly
from sitl.experiments.paper import WRONG_PARAMS
from sitl.experiments.sweep import metrics as m
from sitl.experiments.sweep.expand import RunConfig
from sitl.experiments.sweep.spec import METRICS, TrajectoryDef, Value
from sitl.physics.plant import Gust, PlantConfig, WindConfig
from sitl.runner import FrameRecord, Runner

STATUSES = ("ok", "diverged", "failed")
FRAME_PERIOD_S = 1.0 / FRAME_RATE_HZ
MISSION_START_SCRIPT = """
[[command]]
at_s = 0.2
action = "arm"
retry_s = 2.0

[[command]]
at_s = 1.0
action = "mission_start"
retry_s = 2.0
"""
EST_SAMPLE_EVERY = 10
"""Mission runs sample the core's position estimate every 10th frame (50 Hz)."""
STOP_CHECK_EVERY = 25


@dataclass(frozen=True)
class RunRow:
    """One row of results.csv: the run key, the axis values, the outcome and every metric (NaN: not available)."""

    key: str
    axes: tuple[tuple[str, Value], ...]
    status: str
    error: str
    metrics: tuple[tuple[str, float], ...]


@dataclass(frozen=True)
class Flown:
    """The per-frame arrays a run's metrics are computed from."""

    time_s: np.ndarray
    pos_ned_m: np.ndarray
    setpoint_ned_m: np.ndarray
    commands: np.ndarray
    armed: np.ndarray
    mission_complete: float
    est_pos_err_m: np.ndarray | None


@functools.lru_cache(maxsize=1)
def paper_airframe() -> Airframe:
    return load_airframe()


def run_airframe(config: RunConfig, base: Airframe) -> Airframe:
    """The airframe with the config's motor time constant and sensor noise scale."""
    k = config.noise_scale if config.noise_scale > 0.0 else 1.0
    s = base.sensors
    sensors = replace(s, gyro_noise_density_rad_s_sqrt_hz=k * s.gyro_noise_density_rad_s_sqrt_hz,
                      gyro_bias_random_walk_rad_s2_sqrt_hz=k * s.gyro_bias_random_walk_rad_s2_sqrt_hz,
                      accel_noise_density_m_s2_sqrt_hz=k * s.accel_noise_density_m_s2_sqrt_hz,
                      accel_bias_random_walk_m_s3_sqrt_hz=k * s.accel_bias_random_walk_m_s3_sqrt_hz,
                      mag_noise_gauss=k * s.mag_noise_gauss, baro_noise_hpa=k * s.baro_noise_hpa,
                      gps_horizontal_noise_m=k * s.gps_horizontal_noise_m,
                      gps_vertical_noise_m=k * s.gps_vertical_noise_m,
                      gps_velocity_noise_m_s=k * s.gps_velocity_noise_m_s)
    return replace(base, motor_time_constant_s=config.motor_tau_s, sensors=sensors)


def run_params(config: RunConfig, airframe: Airframe) -> dict[str, float]:
    """The parameter overrides of a run: the controllers' model, then the spec's fixed ones (and EST_SOURCE)."""
    if config.nominal == "paper":
        mass, ixx, iyy, izz = (WRONG_PARAMS[n] for n in ("NOM_MASS", "NOM_IXX", "NOM_IYY", "NOM_IZZ"))
    else:
        mass, (ixx, iyy, izz) = airframe.mass_kg, airframe.inertia_kg_m2
    out = {"NOM_MASS": config.mass_scale * mass, "NOM_IXX": config.inertia_scale * ixx,
           "NOM_IYY": config.inertia_scale * iyy, "NOM_IZZ": config.inertia_scale * izz}
    out.update(dict(config.params))
    make_param_store().update(out)  # range check: a ParamError names the parameter and value
    return out


def run_wind(config: RunConfig) -> WindConfig:
    """The mean wind, turbulence and gust of a config (NED)."""
    a = math.radians(config.wind_from_deg)
    toward = (-math.cos(a), -math.sin(a), 0.0)
    v = config.wind_speed_m_s
    mean = (v * toward[0], v * toward[1], 0.0)
    gusts: tuple[Gust, ...] = ()
    if config.gust_peak_m_s != 0.0:
        d = toward if v > 0.0 else (1.0, 0.0, 0.0)
        g = config.gust_peak_m_s
        gusts = (Gust(config.gust_start_s, config.gust_duration_s, (g * d[0], g * d[1], 0.0)),)
    turbulence = "dryden" if config.turbulence_m_s > 0.0 else "none"
    return WindConfig(mean_ned_m_s=mean, turbulence=turbulence,  # type: ignore[arg-type]
                      turbulence_intensity_m_s=config.turbulence_m_s, gusts=gusts)


def trajectory_of(t: TrajectoryDef, duration_s: float) -> Trajectory:
    """The trajectory of a "helix" or "waypoints" definition (the final point is held after its end)."""
    if t.kind == "helix":
        return Helix(t.center_ned_m, t.radius_m, t.climb_m_s, t.rate_rad_s, duration_s, ramp_in_s=t.ramp_s)
    if t.kind == "waypoints":
        return PaperWaypointTrajectory(t.points_ned_m, t.max_speed_m_s, t.max_acc_m_s2)
    raise ValueError(f"trajectory {t.name!r} of kind {t.kind!r} is not a trajectory")


def fly_trajectory(config: RunConfig, airframe: Airframe, params: dict[str, float], wind: WindConfig) -> Flown:
    spec = FlightSpec(config.key, trajectory_of(config.trajectory_def, config.duration_s), config.controller,
                      config.duration_s, params, wind=wind, noise=config.noise_scale > 0.0, seed=config.seed)
    f = fly(airframe, spec)
    return Flown(f.time_s, f.pos_ned_m, f.setpoint_pos_ned_m, f.commands, np.ones(len(f.time_s), dtype=bool),
                 math.nan, None)


class _MissionAutopilot:
    """The flight core with its scripted start called right before each step (as the autopilot's loop does);
    :meth:`current_setpoint` is what the runner records as the setpoint."""

    def __init__(self, core: AutopilotCore, hook: ScriptedStart) -> None:
        self.core = core
        self.hook = hook

    def step(self, frame: SimFrame) -> HilActuatorControls:
        self.hook(frame)
        return self.core.step(frame)

    def current_setpoint(self) -> TrajectoryPoint | None:
        return self.core.current_setpoint()


def fly_mission(config: RunConfig, airframe: Airframe, params: dict[str, float], wind: WindConfig) -> Flown:
    store = make_param_store()
    store.update(params)
    core = AutopilotCore(airframe, store, controller=config.controller)
    t = config.trajectory_def
    hook = ScriptedStart(core, parse_plan(t.mission_text, t.mission_file),
                         parse_script(MISSION_START_SCRIPT, "sweep mission start"))
    est_err: list[float] = []

    def on_frame(rec: FrameRecord) -> None:
        if rec.index % EST_SAMPLE_EVERY == 0 and rec.reply.armed:
            est = core.status().pos_ned_m
            est_err.append(math.dist(est, rec.state.pos_ned_m))

    def stop(rec: FrameRecord) -> bool:
        sp = core.current_setpoint()
        p = rec.state.pos_ned_m
        if not all(math.isfinite(c) for c in p) or (sp is not None and math.dist(p, sp.pos_ned_m) > config.diverge_m):
            return True
        if rec.index % STOP_CHECK_EVERY:
            return False
        s = core.status()
        return s.mission_state is MissionState.COMPLETE and not s.armed

    plant = PlantConfig(noise=config.noise_scale > 0.0, wind=wind)
    with Runner(airframe, plant, np.random.default_rng(config.seed), FRAME_RATE_HZ) as runner:
        r = runner.run(_MissionAutopilot(core, hook), config.duration_s, on_frame=on_frame, stop=stop)
    complete = float(core.status().mission_state is MissionState.COMPLETE)
    return Flown(r.time_s, r.pos_ned_m, r.setpoint_pos_ned_m, r.commands, r.armed, complete,
                 np.asarray(est_err, dtype=float))


def compute_metrics(flown: Flown, airframe: Airframe, idle: float) -> dict[str, float]:
    out = m.tracking_metrics(flown.time_s, flown.pos_ned_m, flown.setpoint_ned_m)
    out["mission_complete"] = flown.mission_complete
    out["energy_j"] = m.shaft_energy_j(flown.commands, flown.armed, FRAME_PERIOD_S, airframe.motor_speed_max_rad_s,
                                       airframe.torque_coefficient_nm_per_rad2_s2)
    flying = flown.armed & np.all(np.isfinite(flown.setpoint_ned_m), axis=1)
    out["time_saturated_s"] = m.time_saturated_s(flown.commands, flying, FRAME_PERIOD_S, idle)
    e = flown.est_pos_err_m
    out["est_pos_err_rms_m"] = float(np.sqrt(np.mean(e * e))) if e is not None and e.size else math.nan
    return out


MAX_ERROR_CHARS = 400


def make_row(config: RunConfig, status: str, error: str, values: dict[str, float]) -> RunRow:
    """A row for ``config``; the error on one line (at most 400 characters), missing metrics NaN."""
    axes = tuple(config.axis_values().items())
    text = " | ".join(line.strip() for line in error.splitlines() if line.strip())
    if len(text) > MAX_ERROR_CHARS:
        text = text[:MAX_ERROR_CHARS - 3] + "..."
    return RunRow(config.key, axes, status, text, tuple((k, float(values.get(k, math.nan))) for k in METRICS))


def failed_row(config: RunConfig, exc: BaseException) -> RunRow:
    """The row of a run that raised (in the flight, or in the worker that ran it)."""
    return make_row(config, "failed", f"{type(exc).__name__}: {exc}", {})


def run_one(config: RunConfig) -> RunRow:
    """Fly one config and measure it; never raises for a bad flight (the row says what went wrong)."""
    try:
        airframe = run_airframe(config, paper_airframe())
        params = run_params(config, airframe)
        wind = run_wind(config)
        fly_fn = fly_mission if config.trajectory_def.kind == "mission" else fly_trajectory
        flown = fly_fn(config, airframe, params, wind)
        idle = make_param_store().get("MOT_IDLE") if "MOT_IDLE" not in params else params["MOT_IDLE"]
        values = compute_metrics(flown, airframe, idle)
        why = m.divergence(flown.time_s, flown.pos_ned_m, flown.setpoint_ned_m, config.diverge_m)
    except Exception as exc:  # noqa: BLE001 - a failed run is a row with its error; the sweep goes on
        return failed_row(config, exc)
    return make_row(config, "ok" if why is None else "diverged", why or "", values)
