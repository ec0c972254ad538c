"""A sweep run's figures of merit from its per-frame arrays (pure numpy; SI units, NED; see :data:`spec.METRICS`).

- position error: true position minus the setpoint the controller flew to on the same frame, over the frames
  that have a setpoint (a mission run has none on the ground); ``rms_pos_m`` / ``max_pos_m`` of its norm;
- ``z_ss_err_m``: the paper's steady altitude error, |mean of (up - up_des)| over the last 5 s with a setpoint
  (:func:`sitl.experiments.metrics.mean_over_last`);
- ``energy_j``: rotor shaft energy, sum over frames and motors of ``k_m w^3 dt`` (torque coefficient k_m of the
  airframe; shaft power Q w = k_m w^3), with w the commanded rotor speed (command times the maximum speed:
  the steady state of each command, the motor lag ignored), while armed;
- ``time_saturated_s``: frames with any motor command at a limit (<= MOT_IDLE or >= 1, within 1e-6 for the
  float32 wire) while armed with a setpoint (flying), times the frame period;
- ``est_pos_err_rms_m``: RMS of |estimated - true position| over the frames it was sampled on.
"""

from __future__ import annotations

import math

import numpy as np

from sitl.experiments.metrics import altitude_errors_m, mean_over_last, position_errors_m

LIMIT_TOL = 1e-6


def tracking_metrics(time_s: np.ndarray, pos_ned_m: np.ndarray, setpoint_ned_m: np.ndarray) -> dict[str, float]:
    """rms_pos_m, max_pos_m, z_ss_err_m over the rows whose setpoint is finite (NaN when there are none)."""
    has = np.all(np.isfinite(setpoint_ned_m), axis=1)
    if not np.any(has):
        return {"rms_pos_m": math.nan, "max_pos_m": math.nan, "z_ss_err_m": math.nan}
    err = position_errors_m(pos_ned_m[has], setpoint_ned_m[has])
    z = altitude_errors_m(pos_ned_m[has], setpoint_ned_m[has])
    return {"rms_pos_m": float(np.sqrt(np.mean(err * err))), "max_pos_m": float(np.max(err)),
            "z_ss_err_m": abs(mean_over_last(time_s[has], z))}


def shaft_energy_j(commands: np.ndarray, armed: np.ndarray, frame_period_s: float, speed_max_rad_s: float,
                   torque_coefficient_nm_per_rad2_s2: float) -> float:
    """Sum of k_m w^3 dt over armed frames and motors, w = clip(command, 0, 1) * speed_max."""
    w = np.clip(np.asarray(commands, dtype=float), 0.0, 1.0) * speed_max_rad_s
    power_w = torque_coefficient_nm_per_rad2_s2 * np.sum(w ** 3, axis=1)
    return float(np.sum(power_w[np.asarray(armed, dtype=bool)]) * frame_period_s)


def time_saturated_s(commands: np.ndarray, armed: np.ndarray, frame_period_s: float, idle: float) -> float:
    """Frames with any command at a limit (<= idle or >= 1) while armed, times the frame period."""
    c = np.asarray(commands, dtype=float)
    at_limit = np.any((c <= idle + LIMIT_TOL) | (c >= 1.0 - LIMIT_TOL), axis=1)
    return float(np.count_nonzero(at_limit & np.asarray(armed, dtype=bool)) * frame_period_s)


def divergence(time_s: np.ndarray, pos_ned_m: np.ndarray, setpoint_ned_m: np.ndarray, limit_m: float) -> str | None:
    """Why the flight diverged (non-finite state, or position error > ``limit_m``), or None."""
    finite = np.all(np.isfinite(pos_ned_m), axis=1)
    if not np.all(finite):
        k = int(np.argmin(finite))
        return f"non-finite position at t = {time_s[k]:.3f} s"
    has = np.all(np.isfinite(setpoint_ned_m), axis=1)
    err = np.where(has, np.linalg.norm(pos_ned_m - np.where(has[:, None], setpoint_ned_m, 0.0), axis=1), 0.0)
    over = np.nonzero(err > limit_m)[0]
    if over.size:
        k = int(over[0])
        return f"position error {err[k]:.1f} m > diverge_m {limit_m:g} m at t = {time_s[k]:.3f} s"
    return None
