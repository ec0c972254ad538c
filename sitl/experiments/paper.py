"""The paper's experiments (sections VI and VII) on the 6-DOF plant: ``python -m sitl paper --out DIR``.

Every flight starts in hover at its trajectory's start (no take-off), with the plant's motor lag (first order,
30 ms) and motor limits (0..2500 rad/s, no negative thrust) on and sensor noise off, physics at 1 kHz and
control at 500 Hz through the same MAVLink frames as the UDP lockstep link (:mod:`sitl.runner`), seed 0.
The controllers take their nominal model from the parameters (NOM_*), so the experiments give them the
paper's wrong values there while the plant keeps the true ones (``quad_x_paper.toml``: m = 0.18 kg,
I = (0.00025, 0.00025, 0.00037) kg m^2, paper VI.A).

The paper does not give its helix; we fly (:data:`PaperSetup` defaults): radius 1 m, climb 0.1 m/s, angular
rate 0.5 rad/s (0.5 m/s around, 0.51 m/s along the path), 30 s (about 2.4 turns, 3 m of climb), starting at
5 m altitude, 1 m north of the axis, with a 2 s smooth speed ramp from rest (so the hover start is on the
trajectory), yaw fixed north.

Experiments (the pinned ``metrics.json`` block of each in brackets):
  (a) feedback linearization (III) with the true parameters on the helix, Figs. 2-3 [fl_nominal_helix];
  (b) the same with the paper's erroneous parameters of VI.B: m = 0.05, I_pitch = 0.00015, I_roll = 0.000332,
      I_yaw = 0.0002728, Figs. 4-5 [fl_wrong_params_helix];
  (c) the adaptive controller (IV) starting from those erroneous values, Figs. 6-8
      [adaptive_wrong_params_helix], adaptation parameters (ADP_*) at their defaults unless ``adaptive_params``;
  (d) the Gazebo-like runs of VII with feedback linearization: the rest-to-rest cubic between two points
      [cubic_two_points] and the paper's generator through a set of points, stopping at each [waypoints];
  (f) (b) and (c) again on the error-state EKF (EST_SOURCE = 1) with the default noisy sensors, after a hover on
      the truth while the filter converges [helix_on_estimate];
  (e) a steady horizontal wind of 3 m/s (north) on the helix, feedback linearization without and with the
      wind estimator's force compensation; both estimators of :mod:`autopilot.control.wind_estimator` are flown
      (the paper's eqs. 23-30 and the drag-model observer); the pinned block [wind_estimator] holds the one
      with the smaller relative error, the other goes to ``wind_estimator_<name>`` and ``notes`` says which.

``metrics.json``: the pinned blocks (see :func:`paper_metrics`) plus top-level ``setup``, ``targets`` (each
target of the issue, met or not), ``details`` and ``notes``. Metric definitions: :mod:`sitl.experiments.metrics`.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.control.base import NominalModel
from autopilot.flight.param_table import make_param_store
from autopilot.guidance.trajectory import (
    CubicTrajectory,
    Helix,
    PaperWaypointTrajectory,
    Trajectory,
    TrajectorySequence,
)
from autopilot.guidance.trajectory.hold import Hold
from autopilot.model.vehicle import Airframe, AirframeError, load_airframe
from sitl.aero_args import add_aero_arguments
from sitl.experiments import figures
from sitl.experiments.flight import Flight, FlightSpec, fly
from sitl.experiments.metrics import WIND_REL_ERR_THRESHOLD, mean_over_last, settling_time_s, wind_relative_errors
from sitl.physics.plant import WindConfig

log = logging.getLogger("sitl.experiments.paper")

WRONG_PARAMS: dict[str, float] = {"NOM_MASS": 0.05, "NOM_IYY": 0.00015, "NOM_IXX": 0.000332, "NOM_IZZ": 0.0002728}
"""The paper's erroneous controller parameters (VI.B): m, I_pitch (FRD y), I_roll (FRD x), I_yaw (FRD z)."""

PINNED_KEYS: dict[str, tuple[str, ...]] = {
    "fl_nominal_helix": ("rms_pos_m", "max_pos_m", "z_ss_err_m"),
    "fl_wrong_params_helix": ("rms_pos_m", "max_pos_m", "z_ss_err_m"),
    "adaptive_wrong_params_helix": ("rms_pos_m", "max_pos_m", "z_ss_err_m", "alpha_final"),
    "cubic_two_points": ("rms_pos_m", "max_pos_m"),
    "waypoints": ("rms_pos_m", "max_pos_m"),
    "wind_estimator": ("wind_true_m_s", "wind_est_m_s", "rel_err", "t_settle_s", "rms_pos_m_without",
                       "rms_pos_m_with"),
}
"""The blocks and keys of ``metrics.json`` that outside scripts read (pinned by issue 3)."""

ESTIMATORS = ("drag", "paper")


@dataclass(frozen=True)
class PaperSetup:
    """The experiments' numbers (SI, NED). :meth:`quick` shortens every flight (tests, smoke runs)."""

    helix_center_ned_m: tuple[float, float, float] = (0.0, 0.0, -5.0)
    helix_radius_m: float = 1.0
    helix_climb_m_s: float = 0.1
    helix_rate_rad_s: float = 0.5
    helix_ramp_s: float = 2.0
    helix_duration_s: float = 30.0
    adaptive_params: tuple[tuple[str, float], ...] = ()
    """Parameter overrides for (c) on top of the wrong model (ADP_* adaptation gains); () = the defaults."""
    cubic_start_ned_m: tuple[float, float, float] = (0.0, 0.0, -2.0)
    cubic_end_ned_m: tuple[float, float, float] = (4.0, 3.0, -4.0)
    waypoints_ned_m: tuple[tuple[float, float, float], ...] = (
        (0.0, 0.0, -2.0), (3.0, 0.0, -3.0), (3.0, 3.0, -3.0), (0.0, 3.0, -2.0), (0.0, 0.0, -2.0))
    max_speed_m_s: float = 1.0
    """Speed limit of the VII trajectories (the paper: "the max speed was highly limited")."""
    max_acc_m_s2: float = 1.0
    hold_after_s: float = 3.0
    """Hold at the last point after the VII trajectories (part of the measured flight)."""
    wind_ned_m_s: tuple[float, float, float] = (3.0, 0.0, 0.0)
    wind_duration_s: float = 20.0
    seed: int = 0
    aero_effects: tuple[str, ...] | None = None
    """The plant's rotor aero effects (ground effect, inflow, flapping); None: the airframe file's switches."""
    estimate_warmup_s: float = 12.0
    """(f): the hover on the truth before the helix is flown on the EKF (GPS checks held 10 s, then fused)."""
    estimate_seed: int = 1
    """(f): the seed of the noisy sensors."""

    @classmethod
    def quick(cls) -> PaperSetup:
        """Shorter flights (about a third of the simulated time) with the same trajectories' shapes."""
        return cls(helix_duration_s=12.0, wind_duration_s=8.0, hold_after_s=1.0,
                   waypoints_ned_m=((0.0, 0.0, -2.0), (2.0, 0.0, -2.5), (2.0, 2.0, -2.5)),
                   cubic_end_ned_m=(2.0, 1.5, -3.0))

    def helix(self, duration_s: float | None = None) -> Helix:
        return Helix(self.helix_center_ned_m, self.helix_radius_m, self.helix_climb_m_s, self.helix_rate_rad_s,
                     duration_s if duration_s is not None else self.helix_duration_s, ramp_in_s=self.helix_ramp_s)

    @property
    def helix_text(self) -> str:
        h = self.helix()
        return (f"helix radius {self.helix_radius_m:g} m, climb {self.helix_climb_m_s:g} m/s, "
                f"{self.helix_rate_rad_s:g} rad/s ({h.cruise_speed_m_s:.2f} m/s along the path), "
                f"from {-self.helix_center_ned_m[2]:g} m altitude")


@dataclass(frozen=True)
class PaperResults:
    """Every flight of the experiments, by name, and the setup they were flown with."""

    setup: PaperSetup
    airframe: Airframe
    flights: dict[str, Flight]


def _with_hold(traj: Trajectory, hold_s: float) -> tuple[Trajectory, float]:
    """The trajectory followed by a hold at its end; and the total duration."""
    end = traj.sample(traj.duration_s)
    seq = TrajectorySequence([traj, Hold(end.pos_ned_m, end.yaw_rad, hold_s)])
    return seq, traj.duration_s + hold_s


def flight_specs(setup: PaperSetup) -> list[FlightSpec]:
    """The flights of experiments (a) to (e), in order."""
    helix = setup.helix()
    wrong_adaptive = {**WRONG_PARAMS, **dict(setup.adaptive_params)}
    cubic, cubic_s = _with_hold(CubicTrajectory.from_limits(setup.cubic_start_ned_m, setup.cubic_end_ned_m,
                                                            setup.max_speed_m_s, setup.max_acc_m_s2),
                                setup.hold_after_s)
    wps, wps_s = _with_hold(PaperWaypointTrajectory(setup.waypoints_ned_m, setup.max_speed_m_s, setup.max_acc_m_s2),
                            setup.hold_after_s)
    wind = WindConfig(mean_ned_m_s=setup.wind_ned_m_s)
    whelix = setup.helix(setup.wind_duration_s)
    seed, aero = setup.seed, setup.aero_effects
    return [
        FlightSpec("fl_nominal_helix", helix, "fl", setup.helix_duration_s, seed=seed, aero_effects=aero),
        FlightSpec("fl_wrong_params_helix", helix, "fl", setup.helix_duration_s, WRONG_PARAMS, seed=seed,
                   aero_effects=aero),
        FlightSpec("adaptive_wrong_params_helix", helix, "adaptive", setup.helix_duration_s, wrong_adaptive,
                   seed=seed, aero_effects=aero),
        FlightSpec("cubic_two_points", cubic, "fl", cubic_s, seed=seed, aero_effects=aero),
        FlightSpec("waypoints", wps, "fl", wps_s, seed=seed, aero_effects=aero),
        FlightSpec("wind_without", whelix, "fl", setup.wind_duration_s, wind=wind, wind_estimator=ESTIMATORS[0],
                   extra_estimators=ESTIMATORS[1:], seed=seed, aero_effects=aero),
        *(FlightSpec(f"wind_with_{name}", whelix, "fl", setup.wind_duration_s, wind=wind, wind_estimator=name,
                     compensate=True, seed=seed, aero_effects=aero) for name in ESTIMATORS),
        *(FlightSpec(f"{name}_on_estimate", helix, ctrl, setup.estimate_warmup_s + setup.helix_duration_s, params,
                     noise=True, seed=setup.estimate_seed, aero_effects=aero, estimator_source=1,
                     start_time_s=setup.estimate_warmup_s)
          for name, ctrl, params in (("fl_wrong_params_helix", "fl", WRONG_PARAMS),
                                     ("adaptive_wrong_params_helix", "adaptive", wrong_adaptive))),
    ]


def run_experiments(airframe: Airframe, setup: PaperSetup, only: Sequence[str] | None = None) -> PaperResults:
    """Fly every experiment (or the named flights of :func:`flight_specs` only)."""
    flights: dict[str, Flight] = {}
    for spec in flight_specs(setup):
        if only is not None and spec.name not in only:
            continue
        log.info("flying %s (%s, %.0f s)", spec.name, spec.controller, spec.duration_s)
        flights[spec.name] = fly(airframe, spec)
    return PaperResults(setup, airframe, flights)


# ---- metrics ----------------------------------------------------------------------------------------

def _round(x: float, digits: int = 6) -> float:
    return float(f"{x:.{digits}g}")


def helix_metrics(flight: Flight) -> dict[str, Any]:
    out: dict[str, Any] = {"rms_pos_m": _round(flight.rms_pos_m), "max_pos_m": _round(flight.max_pos_m),
                           "z_ss_err_m": _round(abs(flight.z_ss_err_signed_m))}
    if flight.alpha_hat is not None:
        out["alpha_final"] = [_round(float(a)) for a in flight.alpha_hat[-1]]
    return out


def tracking_metrics(flight: Flight) -> dict[str, Any]:
    return {"rms_pos_m": _round(flight.rms_pos_m), "max_pos_m": _round(flight.max_pos_m)}


def wind_metrics(with_flight: Flight, without_flight: Flight, wind_true: Sequence[float]) -> dict[str, Any]:
    """The wind_estimator block for the estimator flown (with compensation) in ``with_flight``."""
    est = with_flight.wind_est_ned_m_s
    valid = with_flight.wind_est_valid
    if est is None or valid is None:
        raise ValueError(f"flight {with_flight.spec.name!r} has no wind estimator")
    rel = wind_relative_errors(est, wind_true)
    mean_est = [mean_over_last(with_flight.time_s, est[:, k]) for k in range(3)]
    rel_mean = float(wind_relative_errors(np.array([mean_est]), wind_true)[0])
    t_settle = settling_time_s(with_flight.time_s, (rel <= WIND_REL_ERR_THRESHOLD) & valid)
    return {
        "wind_true_m_s": [_round(float(w)) for w in wind_true],
        "wind_est_m_s": [_round(w) for w in mean_est],
        "rel_err": _round(rel_mean),
        "t_settle_s": None if t_settle is None else _round(t_settle),
        "rms_pos_m_without": _round(without_flight.rms_pos_m),
        "rms_pos_m_with": _round(with_flight.rms_pos_m),
    }


def passive_wind_rel_err(without_flight: Flight, name: str, wind_true: Sequence[float]) -> float:
    """Relative error of an estimator's last-5-s mean estimate on the uncompensated flight."""
    if name == without_flight.spec.wind_estimator:
        est = without_flight.wind_est_ned_m_s
    else:
        est = without_flight.extra_wind_est_ned_m_s[list(without_flight.spec.extra_estimators).index(name)]
    assert est is not None
    mean_est = [mean_over_last(without_flight.time_s, est[:, k]) for k in range(3)]
    return float(wind_relative_errors(np.array([mean_est]), wind_true)[0])


def _targets(out: dict[str, Any], f: dict[str, Flight]) -> dict[str, bool]:
    """The paper's targets (a)-(e), pass or fail, from the metric blocks."""
    a, b, c = out["fl_nominal_helix"], out["fl_wrong_params_helix"], out["adaptive_wrong_params_helix"]
    w = out["wind_estimator"]
    alpha = f["adaptive_wrong_params_helix"].alpha_hat
    assert alpha is not None
    alpha_bounded = bool(np.all(np.isfinite(alpha)) and np.all(alpha[:, :4] > 0.0))
    alpha_settling = alpha_settles(f["adaptive_wrong_params_helix"])
    return {
        "a_fl_nominal_rms_pos_le_0.01_m": a["rms_pos_m"] <= 0.01,
        "b_fl_wrong_params_visible_z_ss_err": b["z_ss_err_m"] >= 0.05,
        "c_adaptive_z_ss_err_le_10pct_of_b": c["z_ss_err_m"] <= 0.1 * b["z_ss_err_m"],
        "c_alpha_hat_bounded": alpha_bounded,
        "c_alpha_hat_settling": alpha_settling,
        "e_wind_rel_err_le_0.1": w["rel_err"] <= WIND_REL_ERR_THRESHOLD,
        "e_wind_t_settle_le_5_s": w["t_settle_s"] is not None and w["t_settle_s"] <= 5.0,
        "e_compensated_tracks_better": w["rms_pos_m_with"] < w["rms_pos_m_without"],
    }


def _details(f: dict[str, Flight], airframe: Airframe) -> dict[str, Any]:
    """Per helix flight: the signed altitude error, saturation; alpha_hat's start, truth, drift and range."""
    alpha = f["adaptive_wrong_params_helix"].alpha_hat
    assert alpha is not None
    true_alpha = NominalModel.from_airframe(airframe).alpha
    details: dict[str, Any] = {
        name: {"z_ss_err_signed_m": _round(f[name].z_ss_err_signed_m),
               "saturated_fraction": _round(float(np.mean(f[name].saturated)))}
        for name in ("fl_nominal_helix", "fl_wrong_params_helix", "adaptive_wrong_params_helix")
    }
    details["adaptive_wrong_params_helix"]["alpha_initial"] = [_round(float(x)) for x in alpha[0]]
    details["adaptive_wrong_params_helix"]["alpha_true"] = [_round(float(x)) for x in true_alpha]
    details["adaptive_wrong_params_helix"]["alpha_drift_last_5_s"] = [
        _round(float(x)) for x in alpha_drift(f["adaptive_wrong_params_helix"])]
    details["adaptive_wrong_params_helix"]["alpha_range"] = [
        [_round(float(lo)), _round(float(hi))] for lo, hi in zip(alpha.min(axis=0), alpha.max(axis=0), strict=True)]
    return details


def _setup_block(setup: PaperSetup, airframe: Airframe) -> dict[str, Any]:
    """The experiments' setup: parameters, gains, trajectory, airframe, rates."""
    store = make_param_store()
    store.update({**WRONG_PARAMS, **dict(setup.adaptive_params)})
    return {**asdict(setup),
            "adaptive_param_values": {n: store.get(n) for n in store if n.startswith(("ADP_", "NOM_"))},
            "fl_gains": {n: store.get(n) for n in store if n.startswith("FL_")},
            "helix": setup.helix_text, "wrong_params": WRONG_PARAMS,
            "airframe": airframe.name, "frame_rate_hz": 500.0, "physics_rate_hz": 1000.0,
            "sensor_noise": False, "start": "hover at the trajectory start (no take-off)",
            "aero_effects": list(setup.aero_effects if setup.aero_effects is not None
                                 else airframe.rotor_aero.enabled)}


def _notes(setup: PaperSetup, best: str, aero_effects: list[str]) -> list[str]:
    """How to read the metrics."""
    return [
        f"{setup.helix_text}, {setup.helix_duration_s:g} s, {setup.helix_ramp_s:g} s speed ramp from rest, "
        "yaw fixed north",
        "every flight starts in hover at its trajectory's start; motor lag and limits on; sensor noise off; seed "
        f"{setup.seed}",
        "rotor aero effects (ground effect, inflow and translational lift, blade flapping): "
        + (", ".join(aero_effects) or "none") + "; rotor drag on the hub air velocity always",
        "rms/max: norm of true position minus setpoint over the whole flight; z_ss_err_m = |mean altitude error| "
        "over the last 5 s (signed value, up positive, in details)",
        "(c): adaptation parameters " + (", ".join(f"{k}={v:g}" for k, v in setup.adaptive_params)
                                         or "at their defaults") + " (values in setup.adaptive_param_values)",
        f"wind_estimator uses the '{best}' estimator (smaller relative error); "
        + ", ".join(f"wind_estimator_{n}" for n in ESTIMATORS if n != best) + " holds the other",
        f"wind: {tuple(setup.wind_ned_m_s)} m/s NED from t = 0 on the helix ({setup.wind_duration_s:g} s); "
        "wind_est_m_s is the mean estimate over the last 5 s of the compensated flight; t_settle_s the first "
        "time from which the instantaneous relative error stays <= 0.1",
    ]


def paper_metrics(results: PaperResults) -> dict[str, Any]:
    """The metrics.json document: the pinned blocks, then setup, targets, details and notes."""
    f = results.flights
    setup = results.setup
    out: dict[str, Any] = {}
    for name in ("fl_nominal_helix", "fl_wrong_params_helix", "adaptive_wrong_params_helix"):
        out[name] = helix_metrics(f[name])
    for name in ("cubic_two_points", "waypoints"):
        out[name] = tracking_metrics(f[name])
    blocks = {name: wind_metrics(f[f"wind_with_{name}"], f["wind_without"], setup.wind_ned_m_s)
              for name in ESTIMATORS}
    best = min(ESTIMATORS, key=lambda n: (blocks[n]["rel_err"], blocks[n]["rms_pos_m_with"]))
    out["wind_estimator"] = blocks[best]
    for name in ESTIMATORS:
        if name != best:
            out[f"wind_estimator_{name}"] = {**blocks[name], "rel_err_uncompensated_flight": _round(
                passive_wind_rel_err(f["wind_without"], name, setup.wind_ned_m_s))}

    on_est = {name: helix_metrics(f[f"{name}_on_estimate"])
              for name in ("fl_wrong_params_helix", "adaptive_wrong_params_helix") if f"{name}_on_estimate" in f}
    if len(on_est) == 2:
        out["helix_on_estimate"] = {"fl_wrong_params": on_est["fl_wrong_params_helix"],
                                    "adaptive_wrong_params": on_est["adaptive_wrong_params_helix"]}
    out["targets"] = _targets(out, f)
    out["details"] = _details(f, results.airframe)
    out["setup"] = _setup_block(setup, results.airframe)
    out["notes"] = _notes(setup, best, out["setup"]["aero_effects"])
    if "helix_on_estimate" in out:
        e = out["helix_on_estimate"]
        out["targets"]["f_on_estimate_adaptive_z_ss_err_le_10pct_of_fl"] = (
            e["adaptive_wrong_params"]["z_ss_err_m"] <= 0.1 * e["fl_wrong_params"]["z_ss_err_m"])
        out["notes"].append(
            f"(f) helix_on_estimate: (b) and (c) flown on the EKF (EST_SOURCE = 1) with the default sensor noise, "
            f"seed {setup.estimate_seed}, after a {setup.estimate_warmup_s:g} s hover on the truth while the filter "
            "converges; metrics against the truth, z_ss_err over the last 5 s")
    return out


ALPHA_SCALE_FLOOR = (1e-3, 1e-6, 1e-6, 1e-6, 1e-4)
"""Least magnitudes (kg, kg m^2 x3, kg m) the drift of alpha_hat is measured against (m r is 0 for our vehicle)."""
ALPHA_SETTLED_DRIFT = 0.02


def alpha_drift(flight: Flight) -> np.ndarray:
    """Per component: (max - min) of alpha_hat over the last 5 s / max(|final|, floor)."""
    alpha = flight.alpha_hat
    if alpha is None:
        raise ValueError(f"flight {flight.spec.name!r} has no alpha_hat")
    last = flight.time_s >= flight.time_s[-1] - 5.0
    span = alpha[last].max(axis=0) - alpha[last].min(axis=0)
    return np.asarray(span / np.maximum(np.abs(alpha[-1]), np.array(ALPHA_SCALE_FLOOR)))


def alpha_settles(flight: Flight) -> bool:
    """alpha_hat settles: over the last 5 s every component moves by less than 2 % of its final magnitude."""
    return flight.alpha_hat is not None and bool(np.all(alpha_drift(flight) <= ALPHA_SETTLED_DRIFT))


# ---- figures ----------------------------------------------------------------------------------------

def write_figures(results: PaperResults, out_dir: Path) -> list[Path]:
    """Every PNG of the experiments into ``out_dir``; returns their paths."""
    f = results.flights
    setup = results.setup
    helix = setup.helix_text
    paths: list[Path] = []
    titles = {
        "fl_nominal_helix": f"(a) feedback linearization, true parameters\n{helix}",
        "fl_wrong_params_helix": f"(b) feedback linearization, wrong parameters (VI.B)\n{helix}",
        "adaptive_wrong_params_helix": f"(c) adaptive, from the wrong parameters (VI.B)\n{helix}",
        "cubic_two_points": f"(d) cubic between two points, v<={setup.max_speed_m_s:g} m/s, "
                            f"a<={setup.max_acc_m_s2:g} m/s^2",
        "waypoints": f"(d) the paper's generator through {len(setup.waypoints_ned_m)} points (stop at each)",
    }
    for name, title in titles.items():
        fl = f[name]
        paths.append(figures.plot_vs_time(fl, title, out_dir / f"{name}_position.png", "position"))
        paths.append(figures.plot_vs_time(fl, title, out_dir / f"{name}_velocity.png", "velocity"))
        paths.append(figures.plot_path_3d([("actual", fl)], title, out_dir / f"{name}_path3d.png"))
    paths.append(figures.plot_alpha(f["adaptive_wrong_params_helix"],
                                    NominalModel.from_airframe(results.airframe).alpha,
                                    titles["adaptive_wrong_params_helix"], out_dir / "adaptive_alpha.png"))
    paths.append(figures.plot_errors([("(a) FL, true parameters", f["fl_nominal_helix"]),
                                      ("(b) FL, wrong parameters", f["fl_wrong_params_helix"]),
                                      ("(c) adaptive, wrong parameters", f["adaptive_wrong_params_helix"])],
                                     f"position error\n{helix}", out_dir / "helix_errors.png", log_scale=True))
    without = f["wind_without"]
    wind_title = f"(e) wind {tuple(setup.wind_ned_m_s)} m/s NED\n{helix}"
    groups = []
    for n in ESTIMATORS:
        passive = (without.wind_est_ned_m_s if n == without.spec.wind_estimator
                   else without.extra_wind_est_ned_m_s[list(without.spec.extra_estimators).index(n)])
        compensating = f[f"wind_with_{n}"].wind_est_ned_m_s
        assert passive is not None and compensating is not None
        groups.append((f"'{n}' estimator", [("in the loop (compensating)", compensating),
                                            ("passive (uncompensated flight)", passive)]))
    paths.append(figures.plot_wind_estimates(without.time_s, without.wind_true_ned_m_s, groups,
                                             f"{wind_title}: wind estimates", out_dir / "wind_estimates.png"))
    runs = [("without compensation", without)] + [(f"with the {n} estimator", f[f"wind_with_{n}"])
                                                   for n in ESTIMATORS]
    paths.append(figures.plot_errors(runs, f"{wind_title}: position error", out_dir / "wind_errors.png",
                                     log_scale=True))
    paths.append(figures.plot_path_3d(runs, wind_title, out_dir / "wind_path3d.png"))
    for label, fl in runs:
        paths.append(figures.plot_vs_time(fl, f"{wind_title}; {label}", out_dir / f"{fl.spec.name}_position.png",
                                          "position"))
    return paths


# ---- entry ------------------------------------------------------------------------------------------

def run_paper(out_dir: Path, airframe: Airframe, setup: PaperSetup, figures_on: bool = True) -> dict[str, Any]:
    """Fly everything, write ``out_dir/metrics.json`` (and the figures); returns the metrics document."""
    out_dir.mkdir(parents=True, exist_ok=True)
    results = run_experiments(airframe, setup)
    metrics = paper_metrics(results)
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    if figures_on:
        for p in write_figures(results, out_dir):
            log.info("wrote %s", p)
    return metrics


def format_summary(metrics: dict[str, Any]) -> str:
    """The pinned metrics and the targets, for people."""
    lines = ["quadpilot: the paper's experiments on the 6-DOF plant", f"({metrics['setup']['helix']}; "
             f"{metrics['setup']['start']})", ""]
    for block, keys in PINNED_KEYS.items():
        values = ", ".join(f"{k}={_fmt(metrics[block][k])}" for k in keys)
        lines.append(f"{block:<28} {values}")
    for key in metrics:
        if key.startswith("wind_estimator_"):
            m = metrics[key]
            lines.append(f"{key:<28} " + ", ".join(f"{k}={_fmt(m[k])}" for k in PINNED_KEYS["wind_estimator"]))
    lines += ["", "targets:"]
    lines += [f"  {'met ' if ok else 'MISSED'} {name}" for name, ok in metrics["targets"].items()]
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``python -m sitl paper``."""
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="directory for metrics.json and the PNG figures (created if missing)")
    parser.add_argument("--airframe", type=Path, default=None, metavar="FILE",
                        help="airframe TOML file (default: the paper's quad_x_paper)")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed (default 0; noise is off anyway)")
    parser.add_argument("--quick", action="store_true", help="shorter flights (a smoke run; targets may differ)")
    parser.add_argument("--no-figures", action="store_true", help="metrics.json only")
    parser.add_argument("--json", action="store_true", help="print metrics.json to stdout instead of a summary")
    add_aero_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run the experiments for parsed ``args``; 0 on success, 2 for bad input."""
    try:
        airframe = load_airframe(args.airframe)
    except AirframeError as exc:
        print(f"sitl paper: error: argument --airframe: {exc}", file=sys.stderr)
        return 2
    if args.seed < 0:
        print(f"sitl paper: error: argument --seed: must be >= 0, got {args.seed}", file=sys.stderr)
        return 2
    setup = replace(PaperSetup.quick() if args.quick else PaperSetup(), seed=args.seed, aero_effects=args.aero_effects)
    try:
        airframe.rotor_aero.with_effects(args.aero_effects or ())
    except ValueError as exc:
        print(f"sitl paper: error: argument --aero: {exc}", file=sys.stderr)
        return 2
    try:
        metrics = run_paper(args.out, airframe, setup, figures_on=not args.no_figures)
    except OSError as exc:
        print(f"sitl paper: error: argument --out: cannot write {str(args.out)!r}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    print(json.dumps(metrics, indent=2) if args.json else format_summary(metrics))
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m sitl.experiments.paper`` (the same as ``python -m sitl paper``)."""
    parser = argparse.ArgumentParser(prog="python -m sitl paper", description=__doc__.splitlines()[0])
    add_arguments(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s %(name)s: %(message)s")
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
