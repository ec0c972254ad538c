"""Minimum-snap trajectories through waypoints (beyond the paper; Mellinger & Kumar 2011, Richter et al. 2013).

Each segment is a 7th-order polynomial per axis. Following Richter, Bry and Roy (2013, "unconstrained QP"),
the unknowns are the derivatives at the joints instead of the coefficients: segment i is fixed by position,
velocity, acceleration and jerk at both its ends (8 conditions, 8 coefficients), joints share those values,
so position through jerk are continuous by construction. Positions at every waypoint are given; velocity,
acceleration and jerk at the first waypoint are (``start_vel_ned_m_s``, 0, 0) and at the last (0, 0, 0);
velocity, acceleration and jerk at the interior waypoints are free. The cost, sum_i int (d^4 p / dt^4)^2 dt, is
a quadratic form in the joint derivatives whose Hessian is block-tridiagonal (joint k couples only with k-1 and
k+1), a symmetric positive-definite band matrix of half-bandwidth 5, solved once for all axes by a banded
Cholesky (``scipy.linalg.solveh_banded``): O(N), no general QP solver.

At the optimum the snap, crackle and pop are continuous across interior joints too (the Euler-Lagrange
conditions of the free interior derivatives), so what we guarantee, and test, is position through snap
continuous at every joint (C4), with the trajectory passing through each waypoint at ``breaks_s[i]``.

Time allocation: each segment first gets the rest-to-rest trapezoidal time of its length (``max_speed_m_s``,
``max_acc_m_s2``); then every duration is multiplied by one factor so that the exact maximum speed and
acceleration norm (:func:`.base.poly_max_norms`) meet the limits, the binding one with equality. From rest,
the optimum for scaled times is the time-scaled optimum, so one solve suffices; with a non-zero start velocity
the scaling changes the boundary condition, so it is solved again with the scaled times until it fits. A start
velocity pointing away from the path makes that slow or impossible (the longer the times, the further the
vehicle coasts on before it turns back, and the faster it must return), so the alternative is also built: brake
to rest along the start velocity (within the limits, 1.875 s0 / a_max seconds), then the rest-to-rest min-snap
from there; the shorter of the two is kept. With braking, ``braking_point`` is set and inserted as knot 1, where
velocity, acceleration and jerk are zero on both sides and only the snap may jump (the one exception to C4).

Yaw: fixed, per waypoint (unwrapped along the shortest turns and given the same min-snap treatment with the
same segment times, at rest at both ends), or along the direction of travel (:data:`.base.YawSpec`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.linalg import solveh_banded

from autopilot.frames import Vec3
from autopilot.trajectory.base import (
    DUPLICATE_TOLERANCE_M,
    PolynomialTrajectory,
    TrajectoryError,
    YawSpec,
    check_points,
    check_positive,
    check_vec3,
    distance,
    poly_max_norms,
    resolve_yaws,
    trapezoid_time_s,
)
from autopilot.types import ZERO3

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


def _time_scale(coeffs: np.ndarray, scale: float) -> np.ndarray:
    """Coefficients of p(t / scale) (the same path, ``scale`` times slower)."""
    return coeffs / scale ** _POW8[None, None, :]


class MinSnapTrajectory(PolynomialTrajectory):
    """Piecewise 7th-order min-snap trajectory; build it with :meth:`through` or :meth:`with_durations`."""

    points: tuple[Vec3, ...]
    """The knots, at ``breaks_s``: the waypoints, plus the braking point as knot 1 when there is one."""
    braking_point: Vec3 | None = None
    """Set when a start velocity could not be planned directly (see :func:`_brake_then_go`)."""

    @classmethod
    def with_durations(
        cls,
        waypoints: Sequence[Sequence[float]],
        durations_s: Sequence[float],
        yaws: YawSpec = None,
        start_vel_ned_m_s: Sequence[float] = ZERO3,
    ) -> MinSnapTrajectory:
        """Min-snap through ``waypoints`` (NED, m) with the given segment durations (s), no time scaling."""
        pts = check_points("waypoints", waypoints)
        if len(durations_s) != len(pts) - 1:
            raise TrajectoryError("len(durations_s)", len(durations_s), f"need one per segment ({len(pts) - 1})")
        durs = np.array([check_positive(f"durations_s[{i}]", d) for i, d in enumerate(durations_s)])
        v0 = check_vec3("start_vel_ned_m_s", start_vel_ned_m_s)
        per_point, fixed_yaw = resolve_yaws("yaws", yaws, pts)
        values, start = _channels(pts, per_point, v0)
        return cls._build(pts, durs, solve_min_snap(durs, values, start), per_point, fixed_yaw)

    @classmethod
    def through(
        cls,
        waypoints: Sequence[Sequence[float]],
        max_speed_m_s: float,
        max_acc_m_s2: float,
        yaws: YawSpec = None,
        start_vel_ned_m_s: Sequence[float] = ZERO3,
    ) -> MinSnapTrajectory:
        """Min-snap through ``waypoints`` (NED, m), as fast as uniform time scaling allows within the limits.

        The maximum speed (m/s) and acceleration norm (m/s^2, kinematic, gravity not included) over the whole
        trajectory stay within ``max_speed_m_s`` and ``max_acc_m_s2``; the start velocity must be within the
        speed limit. Consecutive duplicate waypoints raise :class:`.base.TrajectoryError`.
        """
        pts = check_points("waypoints", waypoints)
        v_max = check_positive("max_speed_m_s", max_speed_m_s)
        a_max = check_positive("max_acc_m_s2", max_acc_m_s2)
        v0 = check_vec3("start_vel_ned_m_s", start_vel_ned_m_s)
        speed0 = math.sqrt(v0[0] ** 2 + v0[1] ** 2 + v0[2] ** 2)
        if speed0 > v_max:
            raise TrajectoryError("start_vel_ned_m_s", start_vel_ned_m_s, f"speed {speed0:.6g} exceeds max_speed_m_s")
        per_point, fixed_yaw = resolve_yaws("yaws", yaws, pts)
        values, start = _channels(pts, per_point, v0)
        durs = np.array([trapezoid_time_s(distance(pts[i], pts[i + 1]), v_max, a_max) for i in range(len(pts) - 1)])
        if speed0 == 0.0:
            coeffs = solve_min_snap(durs, values, start)
            scale = _limit_scale(durs, coeffs, v_max, a_max)
            coeffs = _time_scale(coeffs, scale)
            durs = durs * scale
        else:
            fitted = _fit_with_start_velocity(durs, values, start, v_max, a_max)
            braked = _brake_then_go(durs, values, v0, v_max, a_max)
            if fitted is not None and fitted[0].sum() <= braked[0].sum():
                durs, coeffs = fitted
            else:
                durs, coeffs, knots = braked
                brake_point = (float(knots[1, 0]), float(knots[1, 1]), float(knots[1, 2]))
                if per_point is not None:
                    per_point = [per_point[0], *per_point]
                traj = cls._build([pts[0], brake_point, *pts[1:]], durs, coeffs, per_point, fixed_yaw)
                traj.braking_point = brake_point
                return traj
        return cls._build(pts, durs, coeffs, per_point, fixed_yaw)

    @classmethod
    def _build(
        cls,
        pts: list[Vec3],
        durs: np.ndarray,
        coeffs: np.ndarray,
        per_point: list[float] | None,
        fixed_yaw: float,
    ) -> MinSnapTrajectory:
        breaks = np.concatenate(([0.0], np.cumsum(durs)))
        traj = cls.__new__(cls)
        ycoeffs = None if per_point is None else coeffs[:, 3, :]
        final_yaw = fixed_yaw if per_point is None else per_point[-1]
        PolynomialTrajectory.__init__(
            traj, breaks, coeffs[:, :3, :], ycoeffs, yaw_rad=fixed_yaw, final_pos_ned_m=pts[-1], final_yaw_rad=final_yaw
        )
        traj.points = tuple(pts)
        return traj


def _channels(pts: list[Vec3], yaws: list[float] | None, v0: Vec3) -> tuple[np.ndarray, np.ndarray]:
    values = np.asarray(pts, dtype=float)
    if yaws is not None:
        values = np.concatenate((values, np.asarray(yaws)[:, None]), axis=1)
    start = np.zeros((3, values.shape[1]))
    start[0, :3] = v0
    return values, start


BRAKE_ACC_PEAK = 1.875
"""Peak of the quintic smoothstep's slope: braking from speed s0 in T_b peaks at 1.875 s0 / T_b."""


def _fit_with_start_velocity(
    durs0: np.ndarray, values: np.ndarray, start: np.ndarray, v_max: float, a_max: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """Shortest (durations, coefficients) within the limits found by uniform scaling, or None.

    Scaling the times changes the start-velocity boundary condition, so each candidate scale is solved again
    (fixed-point iteration on the scale factor until it is within [0.999, 1]). This can fail when the start
    velocity points away from the path: the longer the times, the further the vehicle coasts on before it
    turns back, and the return can be faster than the limit at any scale.
    """
    best: tuple[np.ndarray, np.ndarray] | None = None
    durs = durs0
    for _ in range(20):
        coeffs = solve_min_snap(durs, values, start)
        scale = _limit_scale(durs, coeffs, v_max, a_max)
        if scale <= 1.0 and (best is None or durs.sum() < best[0].sum()):
            best = (durs, coeffs)
        if 1.0 - 1e-3 <= scale <= 1.0:
            break
        durs = durs * (scale if scale < 1.0 else scale * (1.0 + 1e-3))
    return best


def _brake_then_go(
    durs_rest: np.ndarray, values: np.ndarray, v0: Vec3, v_max: float, a_max: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fallback for a start velocity that cannot be planned directly: brake along it, then fly from rest.

    The braking segment (straight, along the start velocity, speed s0 -> 0 by a quintic smoothstep, which is
    the 7th-order segment of these boundary conditions) lasts T_b = 1.875 s0 / a_max and covers s0 T_b / 2;
    then the rest-to-rest min-snap through the waypoints from the braking point, scaled exactly to the limits.
    Returns (durations, coefficients, knot values) with the braking point inserted as knot 1.
    """
    s0 = math.sqrt(v0[0] ** 2 + v0[1] ** 2 + v0[2] ** 2)
    t_brake = BRAKE_ACC_PEAK * s0 / a_max
    brake_point = values[0].copy()
    brake_point[:3] += np.asarray(v0) * (0.5 * t_brake)
    start = np.zeros((3, values.shape[1]))
    start[0, :3] = v0
    brake = solve_min_snap(np.array([t_brake]), np.stack((values[0], brake_point)), start)
    rest_values = np.concatenate((brake_point[None, :], values[1:]), axis=0)
    first_leg = float(np.linalg.norm(rest_values[1, :3] - brake_point[:3]))
    durs = durs_rest.copy()
    durs[0] = trapezoid_time_s(max(first_leg, DUPLICATE_TOLERANCE_M), v_max, a_max)
    rest = solve_min_snap(durs, rest_values)
    scale = _limit_scale(durs, rest, v_max, a_max)
    all_durs = np.concatenate(([t_brake], durs * scale))
    coeffs = np.concatenate((brake, _time_scale(rest, scale)), axis=0)
    return all_durs, coeffs, np.concatenate((values[:1], rest_values), axis=0)


def _limit_scale(durs: np.ndarray, coeffs: np.ndarray, v_max: float, a_max: float) -> float:
    """Time-scale factor that brings the maximum speed and acceleration onto the limits (> 1: slow down)."""
    breaks = np.concatenate(([0.0], np.cumsum(durs)))
    v, a = poly_max_norms(breaks, coeffs[:, :3, :])
    return max(v / v_max, math.sqrt(a / a_max)) * (1.0 + 1e-9)


def point_to_point(
    start_ned_m: Sequence[float],
    end_ned_m: Sequence[float],
    max_speed_m_s: float,
    max_acc_m_s2: float,
    yaw_rad: float = 0.0,
    end_yaw_rad: float | None = None,
) -> MinSnapTrajectory:
    """Straight line from rest to rest: one 7th-order segment with zero velocity, acceleration and jerk at both
    ends (the min-snap optimum between two points), as fast as the limits allow. Yaw stays at ``yaw_rad`` or
    turns to ``end_yaw_rad`` along the shortest way with the same profile."""
    yaws: YawSpec = yaw_rad if end_yaw_rad is None else [yaw_rad, end_yaw_rad]
    return MinSnapTrajectory.through([start_ned_m, end_ned_m], max_speed_m_s, max_acc_m_s2, yaws=yaws)
