"""The estimator's acceptance figures over several seeds: ``python -m sitl.experiments.estimation_figures``.

    python -m sitl.experiments.estimation_figures [--seeds N] [--json FILE] [--parts hover,mission,faults]

Per seed (default noise, GPS about 1 m horizontal at 5 Hz with 120 ms latency, truth from the plant): a hover
(boot alignment, 60 s hover RMS), the 30 m box mission at 5 m/s (RMS, completion, path deviation of the true
track) and a faulted hover (a 50 m GPS glitch held 4 s, a 2 s and a 20 s outage). Prints one JSON object: per
figure the worst seed and the mean; the 1-sigma coverage pooled over all seeds' samples.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from autopilot.model.vehicle import load_airframe
from sitl.experiments.estimation import ARM_AT_S, HOVER_SCRIPT, MISSION_SCRIPT, EstimatorTrace, box_mission, fly_scored
from sitl.physics.faults import GpsOff, GpsOffset
from sitl.physics.plant import PlantConfig

BOX_M = 30.0
HOVER_FROM_S = ARM_AT_S + 8.0
HOVER_S = 60.0
MISSION_S = 95.0
"""The mission's simulated time: armed at 12 s, about 65 s of flight, landing and auto-disarm."""


def _first(trace: EstimatorTrace, mask: np.ndarray) -> float:
    return float(trace.time_s[mask][0]) if mask.any() else math.nan


def box_deviation_m(pos_ned: np.ndarray, side_m: float) -> np.ndarray:
    """Horizontal distance of each position to the square's edges (the planned legs)."""
    n, e = pos_ned[:, 0], pos_ned[:, 1]
    d_edges = np.stack([np.hypot(np.clip(n, 0, side_m) - n, e - 0.0),
                        np.hypot(n - side_m, np.clip(e, 0, side_m) - e),
                        np.hypot(np.clip(n, 0, side_m) - n, e - side_m),
                        np.hypot(n - 0.0, np.clip(e, 0, side_m) - e)])
    return np.asarray(d_edges.min(axis=0))


def hover_figures(seed: int) -> tuple[dict[str, float], np.ndarray]:
    tr = fly_scored(load_airframe(), PlantConfig(noise=True), seed, HOVER_FROM_S + HOVER_S, HOVER_SCRIPT)
    t0, t1 = HOVER_FROM_S, HOVER_FROM_S + HOVER_S
    m = tr.window(t0, t1)
    cover = np.abs(tr.est_pos_ned_m[m, :2] - tr.true_pos_ned_m[m, :2]) <= tr.pos_sd_ned_m[m, :2]
    figs = {
        "tilt_aligned_s": _first(tr, tr.attitude_valid),
        "pos_valid_after_first_fix_s": _first(tr, tr.pos_horiz_valid) - float(tr.gps_time_s[0]),
        "hover_tilt_rms_deg": math.degrees(tr.rms("tilt", t0, t1)),
        "hover_yaw_rms_deg": math.degrees(tr.rms("yaw", t0, t1)),
        "hover_horiz_rms_m": tr.rms("horiz", t0, t1),
        "hover_gps_horiz_rms_m": tr.rms("gps_horiz", t0, t1),
        "hover_vert_rms_m": tr.rms("vert", t0, t1),
        "hover_ratio_pos_over_0_5_share": float(np.mean(tr.test_ratio_pos[m] > 0.5)),
        "hover_ratio_pos_max": float(tr.test_ratio_pos[m].max()),
    }
    return figs, cover.ravel()


def mission_figures(seed: int) -> tuple[dict[str, float], np.ndarray]:
    tr = fly_scored(load_airframe(), PlantConfig(noise=True), seed, MISSION_S, MISSION_SCRIPT, box_mission(BOX_M))
    t0, t1 = ARM_AT_S + 2.0, MISSION_S
    m = tr.window(t0, t1)
    cruise = m & (tr.true_pos_ned_m[:, 2] < -4.5)
    cover = np.abs(tr.est_pos_ned_m[m, :2] - tr.true_pos_ned_m[m, :2]) <= tr.pos_sd_ned_m[m, :2]
    dev = box_deviation_m(tr.true_pos_ned_m[cruise], BOX_M)
    return {
        "mission_horiz_rms_m": tr.rms("horiz", t0, t1),
        "mission_vert_rms_m": tr.rms("vert", t0, t1),
        "mission_vel_rms_m_s": tr.rms("vel", t0, t1),
        "mission_tilt_rms_deg": math.degrees(tr.rms("tilt", t0, t1)),
        "mission_yaw_rms_deg": math.degrees(tr.rms("yaw", t0, t1)),
        "mission_max_speed_m_s": float(np.max(np.linalg.norm(tr.true_vel_ned_m_s[:, :2], axis=1))),
        "mission_path_deviation_rms_m": float(np.sqrt(np.mean(dev**2))),
        "mission_completed": float(not tr.armed[-1] and abs(tr.true_pos_ned_m[-1, 2]) < 0.05),
    }, cover.ravel()


def fault_figures(seed: int) -> dict[str, float]:
    faults = (GpsOffset(20.0, 4.0, (50.0, 0.0)), GpsOff(32.0, 2.0), GpsOff(42.0, 20.0))
    tr = fly_scored(load_airframe(), PlantConfig(noise=True, faults=faults), seed, 75.0, HOVER_SCRIPT)
    t = tr.time_s
    err = tr.est_pos_ned_m[:, :2] - tr.true_pos_ned_m[:, :2]
    k = np.searchsorted(t, 20.0) - 1
    invalid = _first(tr, ~tr.pos_horiz_valid & tr.window(42.0, 62.0))
    ki = np.searchsorted(t, invalid)
    return {
        "glitch_estimate_moved_m": float(np.max(np.linalg.norm(err[tr.window(20.0, 25.0)] - err[k], axis=1))),
        "glitch_flagged_after_s": _first(tr, tr.gps_glitch & tr.window(20.0, 30.0)) - 20.0,
        "glitch_refused_after_s": _first(tr, ~tr.gps_glitch & tr.window(24.0, 32.0)) - 24.0,
        "short_outage_kept_valid": float(tr.pos_horiz_valid[tr.window(32.0, 36.0)].all()),
        "loss_invalid_after_s": invalid - 42.0,
        "loss_drift_at_invalid_m": float(np.linalg.norm(err[ki])),
        "loss_valid_again_after_s": _first(tr, tr.pos_horiz_valid & tr.window(62.0, 75.0)) - 62.0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=6)
    ap.add_argument("--json", type=Path, default=None, help="also write the figures here")
    ap.add_argument("--parts", default="hover,mission,faults", help="comma-separated: hover, mission, faults")
    args = ap.parse_args()
    parts = set(args.parts.split(","))
    per_seed: list[dict[str, float]] = []
    hover_cover: list[np.ndarray] = []
    mission_cover: list[np.ndarray] = []
    for seed in range(1, args.seeds + 1):
        row: dict[str, float] = {}
        if "hover" in parts:
            h, hc = hover_figures(seed)
            row.update(h)
            hover_cover.append(hc)
        if "mission" in parts:
            mi, mc = mission_figures(seed)
            row.update(mi)
            mission_cover.append(mc)
        if "faults" in parts:
            row.update(fault_figures(seed))
        per_seed.append(row)
    keys = per_seed[0].keys()
    out = {
        "seeds": args.seeds,
        "worst": {k: max(s[k] for s in per_seed) if not k.endswith(("completed", "kept_valid"))
                  else min(s[k] for s in per_seed) for k in keys},
        "mean": {k: float(np.mean([s[k] for s in per_seed])) for k in keys},
        "hover_1sigma_coverage_pooled": float(np.mean(np.concatenate(hover_cover))) if hover_cover else None,
        "mission_1sigma_coverage_pooled": float(np.mean(np.concatenate(mission_cover))) if mission_cover else None,
        "per_seed": per_seed,
    }
    text = json.dumps(out, indent=2, sort_keys=True)
    print(text)
    if args.json is not None:
        args.json.write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
