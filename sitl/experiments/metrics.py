"""Figures of merit of an experiment flight (pure numpy on the recorded arrays; SI units, NED).

Conventions shared by ``metrics.json``:

- the position error is the true position (the plant's, not the autopilot's quantised estimate) minus the
  setpoint the controller flew to on the same frame; ``rms_pos_m`` and ``max_pos_m`` are the RMS and the
  maximum of its norm over the whole flight;
- the altitude error is the paper's z (up): ``(-down) - (-down_des)``, negative when the vehicle sits below its
  setpoint; ``z_ss_err_m`` is the magnitude of its mean over the last ``window_s`` (5 s) of the flight;
- the wind estimate's relative error is ``|w_est - w_true| / |w_true|``; its settling time is the first time
  from which it stays <= the threshold (0.1) to the end of the flight, counting invalid estimates as unsettled.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

Z_SS_WINDOW_S = 5.0
"""The steady-state altitude error is averaged over the last 5 s (metrics.json's z_ss_err_m)."""
WIND_REL_ERR_THRESHOLD = 0.1


def position_errors_m(pos_ned_m: np.ndarray, setpoint_ned_m: np.ndarray) -> np.ndarray:
    """|p - p_des| per row (N,)."""
    return np.asarray(np.linalg.norm(np.asarray(pos_ned_m) - np.asarray(setpoint_ned_m), axis=1))


def rms(values: np.ndarray) -> float:
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        raise ValueError("rms of an empty series")
    return float(math.sqrt(float(np.mean(v * v))))


def altitude_errors_m(pos_ned_m: np.ndarray, setpoint_ned_m: np.ndarray) -> np.ndarray:
    """Altitude (up) minus the desired altitude per row (N,): the paper's z error."""
    return np.asarray(-(np.asarray(pos_ned_m)[:, 2] - np.asarray(setpoint_ned_m)[:, 2]))


def mean_over_last(time_s: np.ndarray, values: np.ndarray, window_s: float = Z_SS_WINDOW_S) -> float:
    """Mean of ``values`` over the samples with ``time_s >= time_s[-1] - window_s``."""
    t = np.asarray(time_s, dtype=float)
    if t.size == 0:
        raise ValueError("mean over the last window of an empty series")
    mask = t >= t[-1] - window_s
    return float(np.mean(np.asarray(values, dtype=float)[mask]))


def settling_time_s(time_s: np.ndarray, ok: np.ndarray) -> float | None:
    """The first time from which ``ok`` holds to the end (``time_s[0]`` if always); None if it fails at the end."""
    good = np.asarray(ok, dtype=bool)
    if good.size == 0 or not good[-1]:
        return None
    bad = np.nonzero(~good)[0]
    return float(time_s[0] if bad.size == 0 else time_s[bad[-1] + 1])


def wind_relative_errors(wind_est_ned_m_s: np.ndarray, wind_true_ned_m_s: Sequence[float]) -> np.ndarray:
    """|w_est - w_true| / |w_true| per row (N,)."""
    true = np.asarray(wind_true_ned_m_s, dtype=float)
    size = float(np.linalg.norm(true))
    if size <= 0.0:
        raise ValueError(f"the true wind must be non-zero for a relative error, got {tuple(true)}")
    return np.asarray(np.linalg.norm(np.asarray(wind_est_ned_m_s, dtype=float) - true, axis=1) / size)
