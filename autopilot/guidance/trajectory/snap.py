"""The numerical core of the minimum-snap generators: banded solves for piecewise 7th-order polynomials.

Each segment is a 7th-order polynomial per channel, fixed by position, velocity, acceleration and jerk at both
its ends (Richter, Bry and Roy 2013, "unconstrained QP": the unknowns are those knot values, not the
coefficients). The snap cost sum_i int (d^4 p / dt^4)^2 dt is a quadratic form in the knot values whose Hessian
is banded (segment i couples only the values at knots i and i+1), so every problem here is one banded Cholesky
solve (``scipy.linalg.solveh_banded``), O(N), for all channels at once. Times are normalised by the mean
segment duration to keep the band matrix well conditioned.

- :func:`solve_min_snap`: positions given at every knot, the ends at rest (or a start velocity), the interior
  velocity, acceleration and jerk free (half-bandwidth 5).
- :func:`solve_min_snap_constrained`: any knot value fixed or free (half-bandwidth 7), e.g. velocities fixed at
  corners and accelerations along the straight lines (:mod:`.corners`), or yaw free at knots between waypoints.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solveh_banded

_ORDERS = np.array([0, 1, 2, 3, 0, 1, 2, 3])
_POW8 = np.arange(8)


def _normalised_matrices() -> tuple[np.ndarray, np.ndarray]:
    """M: boundary conditions (p, p', p'', p''' at u = 0 then u = 1) -> coefficients on u in [0, 1];
    H = M^T Q M: the snap cost int_0^1 (q'''')^2 du as a quadratic form in those boundary conditions."""
    fact = [math.factorial(k) for k in range(8)]
    a = np.zeros((8, 8))
    for m in range(4):
        a[m, m] = fact[m]
        for k in range(m, 8):
            a[4 + m, k] = fact[k] / fact[k - m]
    q = np.zeros((8, 8))
    for k in range(4, 8):
        for j in range(4, 8):
            q[k, j] = (fact[k] / fact[k - 4]) * (fact[j] / fact[j - 4]) / (k + j - 7)
    m_inv = np.linalg.inv(a)
    return m_inv, m_inv.T @ q @ m_inv


_M, _HN = _normalised_matrices()
# local slot (0..7: p v a j at the segment start, then at its end) -> offset of its free global index from 3 i
_FREE_SLOTS = (1, 2, 3, 5, 6, 7)
_OFFSET = {1: -3, 2: -2, 3: -1, 5: 0, 6: 1, 7: 2}
_BAND_PAIRS = tuple((r, c) for r in _FREE_SLOTS for c in _FREE_SLOTS if _OFFSET[r] <= _OFFSET[c])


def solve_min_snap(
    durations_s: np.ndarray, values: np.ndarray, start_derivs: np.ndarray | None = None
) -> np.ndarray:
    """Min-snap piecewise 7th-order polynomials through ``values`` at joint times given by ``durations_s``.

    ``durations_s``: (N,) segment durations (s) > 0; ``values``: (N+1, D) waypoint values per channel;
    ``start_derivs``: (3, D) velocity, acceleration, jerk at the start (default zero); the end is at rest.
    Returns (N, D, 8) coefficients, ascending powers of the time since each segment's start.
    """
    n = len(durations_s)
    dim = values.shape[1]
    t_mean = float(np.mean(durations_s))
    tt = durations_s / t_mean  # normalised durations: keeps the band matrix well conditioned
    # per-segment Hessians in the joint derivatives w.r.t. normalised time: H_i[r, c] = HN[r, c] T^(o_r + o_c - 7)
    expo = _ORDERS[:, None] + _ORDERS[None, :] - 7
    h = _HN[None, :, :] * tt[:, None, None] ** expo[None, :, :]
    knots = np.zeros((n + 1, 4, dim))
    knots[:, 0, :] = values
    if start_derivs is not None:
        knots[0, 1:, :] = start_derivs * (t_mean ** np.arange(1, 4))[:, None]
    nf = 3 * (n - 1)
    if nf > 0:
        fixed = np.zeros((n, 8, dim))
        fixed[:, 0] = values[:-1]
        fixed[:, 4] = values[1:]
        fixed[0, 1:4] = knots[0, 1:]
        g = np.einsum("nrc,ncd->nrd", h, fixed)
        rhs = np.zeros((nf, dim))
        ab = np.zeros((6, nf))
        base = 3 * np.arange(n)
        for r in _FREE_SLOTS:
            gi = base + _OFFSET[r]
            ok = (gi >= 0) & (gi < nf)
            rhs[gi[ok]] -= g[ok, r]
        for r, c in _BAND_PAIRS:
            gr = base + _OFFSET[r]
            gc = base + _OFFSET[c]
            ok = (gr >= 0) & (gc < nf)
            ab[5 + _OFFSET[r] - _OFFSET[c], gc[ok]] += h[ok, r, c]
        sol = solveh_banded(ab, rhs, check_finite=False)
        knots[1:-1, 1:, :] = sol.reshape(n - 1, 3, dim)
    seg = np.concatenate((knots[:-1], knots[1:]), axis=1)  # (N, 8, D) boundary derivatives, normalised time
    qbc = seg * (tt[:, None] ** _ORDERS[None, :])[:, :, None]
    cn = np.einsum("ij,njd->nid", _M, qbc)  # coefficients on u in [0, 1]
    coeffs = cn / (durations_s[:, None] ** _POW8[None, :])[:, :, None]  # powers of physical local time
    return np.ascontiguousarray(np.transpose(coeffs, (0, 2, 1)))


_PAIR_R, _PAIR_C = (np.array(v) for v in zip(*((r, c) for r in range(8) for c in range(r, 8)), strict=True))
_HALF_BAND8 = 7
_NEG_POWERS = np.arange(-7, 0)
_EXPO_INDEX = _ORDERS[:, None] + _ORDERS[None, :]  # exponent + 7 of each Hessian entry (T^(o_r + o_c - 7))


def solve_min_snap_constrained(durations_s: np.ndarray, knots: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Min-snap piecewise 7th-order polynomials with any of the knots' derivatives fixed, the rest optimal.

    ``durations_s``: (N,) segment durations (s) > 0; ``knots``: (N+1, 4, D) position, velocity, acceleration and
    jerk at each knot (only the entries marked in ``known`` are read); ``known``: (N+1, 4) bool, the same for every
    channel. The first and the last knot must be fully known (that, and every segment's snap cost, makes the
    problem positive definite). The unknowns are all 4 (N+1) knot values, those fixed held by identity rows,
    so the Hessian keeps its band (half-bandwidth 7, segment i couples knot values 4 i .. 4 i + 7); one banded
    Cholesky solve for all channels, O(N). A free position is allowed (a knot the channel passes at any value).
    Free velocity, acceleration, jerk at a knot make the pop, crackle and snap continuous there (the
    Euler-Lagrange conditions), so a knot with only its position and velocity fixed is still C4.
    Returns (N, D, 8) coefficients, ascending powers of the time since each segment's start.
    """
    n = len(durations_s)
    dim = knots.shape[2]
    t_mean = float(np.mean(durations_s))
    tt = durations_s / t_mean
    kn = knots * (t_mean ** np.arange(4))[None, :, None]  # derivatives w.r.t. normalised time
    h = _HN[None, :, :] * (tt[:, None] ** _NEG_POWERS[None, :])[:, _EXPO_INDEX]
    size = 4 * (n + 1)
    kmask = known.reshape(size)
    seg_known = np.concatenate((known[:-1], known[1:]), axis=1)  # (N, 8)
    seg_vals = np.concatenate((kn[:-1], kn[1:]), axis=1)  # (N, 8, D)
    g = np.matmul(h, np.where(seg_known[:, :, None], seg_vals, 0.0))
    slots = (4 * np.arange(n))[:, None] + np.arange(8)[None, :]  # (N, 8) global index of each local slot
    flat_slots = slots.ravel()
    rhs = -np.stack([np.bincount(flat_slots, g[:, :, d].ravel(), minlength=size) for d in range(dim)], axis=1)
    free = ~seg_known
    hf = h * (free[:, :, None] & free[:, None, :])  # rows and columns of fixed values: identity, added below
    band_index = (_HALF_BAND8 + _PAIR_R - _PAIR_C)[None, :] * size + slots[:, _PAIR_C]
    ab = np.bincount(band_index.ravel(), hf[:, _PAIR_R, _PAIR_C].ravel(), minlength=(_HALF_BAND8 + 1) * size)
    ab = ab.reshape(_HALF_BAND8 + 1, size)
    ab[_HALF_BAND8, kmask] = 1.0
    rhs[kmask] = kn.reshape(size, dim)[kmask]
    sol = solveh_banded(ab, rhs, check_finite=False).reshape(n + 1, 4, dim)
    seg = np.concatenate((sol[:-1], sol[1:]), axis=1)  # (N, 8, D)
    qbc = seg * (tt[:, None] ** _ORDERS[None, :])[:, :, None]
    cn = np.matmul(_M[None, :, :], qbc)
    coeffs = cn / (durations_s[:, None] ** _POW8[None, :])[:, :, None]
    return np.ascontiguousarray(np.transpose(coeffs, (0, 2, 1)))


def time_scale(coeffs: np.ndarray, scale: float) -> np.ndarray:
    """Coefficients of p(t / scale) (the same path, ``scale`` times slower)."""
    return coeffs / scale ** _POW8[None, None, :]
