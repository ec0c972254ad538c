"""The error-state EKF's linear algebra (numpy, at the covariance rate and in fusion only).

Error state (16), Sola, "Quaternion kinematics for the error-state Kalman filter" (arXiv:1711.02508), sec. 5,
with local (body-frame) angular error and gravity known (not estimated), plus a barometer height offset:

    dx = [dp (NED, 3), dv (NED, 3), dtheta (FRD, 3), da_b (FRD, 3), dw_b (FRD, 3), db_h (1)]

- :func:`predict_covariance`: ``P <- F P F^T + Q`` over one prediction interval from the accumulated,
  bias-corrected delta angle ``dA`` and delta velocity ``dV`` (PX4 EKF2 predicts at ``EKF2_PREDICT_US`` the
  same way). ``F`` is Sola eq. (269) with ``a_m dt -> dV`` and ``R{w dt}^T ~ I - [dA]x``; ``Q`` is Sola
  eq. (270)-(271): ``(sigma_a dt)^2``, ``(sigma_w dt)^2`` for the white noises, ``sigma^2 dt`` for the random walks.
- :func:`fuse_sequential`: scalar measurement updates, one after the other, on the same error state (the
  innovation of each later scalar is reduced by ``h . dx``), EKF2's sequential fusion; symmetrised afterwards.
- :func:`reset_covariance`: Sola sec. 6.3, ``P <- G P G^T`` with ``G = I - [dtheta / 2]x`` on the angle block,
  after the error is injected into the nominal state.

Pure.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

N_ERR = 16
POS, VEL, ATT, ABIAS, GBIAS, BARO = 0, 3, 6, 9, 12, 15
"""First index of each block of the error state."""

_I3 = np.eye(3)
_EYE = np.eye(N_ERR)


def skew(x: float, y: float, z: float) -> np.ndarray:
    """The cross-product matrix [v]x."""
    return np.array(((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0)))


def _f_indices() -> np.ndarray:
    """Flat indices into F of the entries :func:`predict_covariance` sets: F[v, theta], F[v, a_b], F[theta, theta]."""
    idx = []
    for r0, c0 in ((VEL, ATT), (VEL, ABIAS), (ATT, ATT)):
        idx += [(r0 + i) * N_ERR + c0 + j for i in range(3) for j in range(3)]
    return np.array(idx)


_F_IDX = _f_indices()
_DIAG_IDX = np.arange(N_ERR) * (N_ERR + 1)


def transition(r: tuple[tuple[float, float, float], ...], d_angle: tuple[float, float, float],
               d_vel: tuple[float, float, float], dt_s: float, f: np.ndarray | None = None) -> np.ndarray:
    """F over one prediction interval (Sola eq. 269, see the module docstring); ``f`` (reused when given) must
    hold the constant blocks (identity, ``F[p, v] = I dt``, ``F[theta, w_b] = -I dt``) for this ``dt_s``."""
    if f is None:
        f = _EYE.copy()
        f[POS:POS + 3, VEL:VEL + 3] = _I3 * dt_s
        f[ATT:ATT + 3, GBIAS:GBIAS + 3] = -_I3 * dt_s
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r
    x, y, z = d_vel
    ax, ay, az = d_angle
    # -R [dV]x, row by row: -(R @ [[0, -z, y], [z, 0, -x], [-y, x, 0]])
    f.flat[_F_IDX] = (
        -(r01 * z - r02 * y), -(r02 * x - r00 * z), -(r00 * y - r01 * x),
        -(r11 * z - r12 * y), -(r12 * x - r10 * z), -(r10 * y - r11 * x),
        -(r21 * z - r22 * y), -(r22 * x - r20 * z), -(r20 * y - r21 * x),
        -r00 * dt_s, -r01 * dt_s, -r02 * dt_s, -r10 * dt_s, -r11 * dt_s, -r12 * dt_s,
        -r20 * dt_s, -r21 * dt_s, -r22 * dt_s,
        1.0, az, -ay, -az, 1.0, ax, ay, -ax, 1.0,   # I - [dA]x
    )
    return f


def predict_covariance(p: np.ndarray, f: np.ndarray, q_diag: np.ndarray) -> np.ndarray:
    """``F P F^T + Q``; ``q_diag`` is Q's diagonal for this interval (:func:`process_noise`). Not symmetrised
    here (F P F^T of a symmetric P is symmetric to rounding): :func:`fuse_sequential` symmetrises."""
    out = f @ p @ f.T
    out.flat[_DIAG_IDX] += q_diag
    return out


def process_noise(dt_s: float, gyro: float, accel: float, gyro_bias: float, accel_bias: float,
                  baro_offset: float) -> np.ndarray:
    """Q's diagonal over ``dt_s`` (Sola eq. 271): white noises as ``(sigma dt)^2``, random walks ``sigma^2 dt``."""
    q = np.zeros(N_ERR)
    q[VEL:VEL + 3] = (accel * dt_s) ** 2
    q[ATT:ATT + 3] = (gyro * dt_s) ** 2
    q[ABIAS:ABIAS + 3] = accel_bias**2 * dt_s
    q[GBIAS:GBIAS + 3] = gyro_bias**2 * dt_s
    q[BARO] = baro_offset**2 * dt_s
    return q


def innovation_variance(p: np.ndarray, h: np.ndarray, r: float) -> float:
    """``h P h^T + r`` for one scalar measurement."""
    return float(h @ p @ h) + r


def fuse_sequential(p: np.ndarray, dx: np.ndarray, rows: Sequence[tuple[np.ndarray, float, float]]) -> np.ndarray:
    """Fuse scalar measurements ``(h, innovation, variance)`` one after the other into ``dx`` (in place);
    returns the updated covariance (symmetrised)."""
    for h, innovation, r in rows:
        pht = p @ h
        s = float(h @ pht) + r
        k = pht / s
        dx += k * (innovation - float(h @ dx))
        p = p - np.outer(k, pht)
    return 0.5 * (p + p.T)


def reset_covariance(p: np.ndarray, d_theta: np.ndarray) -> np.ndarray:
    """Sola sec. 6.3: ``G P G^T``, ``G = I - [dtheta / 2]x`` on the angle block, after injection."""
    g = _EYE.copy()
    g[ATT:ATT + 3, ATT:ATT + 3] = _I3 - skew(*(0.5 * d_theta))
    return g @ p @ g.T


def unit_row(index: int, value: float = 1.0) -> np.ndarray:
    """A measurement row with one non-zero entry."""
    h = np.zeros(N_ERR)
    h[index] = value
    return h


def clear_block(p: np.ndarray, start: int, variances: Sequence[float]) -> None:
    """Reset the states ``start..start+len(variances)``: their correlations to 0, variances as given (in place)."""
    n = len(variances)
    p[start:start + n, :] = 0.0
    p[:, start:start + n] = 0.0
    for i, v in enumerate(variances):
        p[start + i, start + i] = v
