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

All of the above is the plain optimum (``max_deviation_m=None``), which takes sharp corners near full speed and
swings wide of the straight lines between waypoints (2.5 m at the corners of a 5 m square at 2 m/s). With a
deviation bound, :meth:`MinSnapTrajectory.through` uses the corner-aware layout of :mod:`.corners` instead:
corner speeds from the turn angle and the acceleration limit, turns confined to zones around the waypoints by
knots on the lines, per-segment times from speed profiles, stops at turns of ``stop_turn_rad`` or more; the same
polynomials and one banded solve per layout round (:func:`.snap.solve_min_snap_constrained`). Yaw then follows
the per-waypoint values at the waypoints' knots, free at the knots between them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from autopilot.guidance.trajectory.base import (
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
from autopilot.guidance.trajectory.corners import DEFAULT_STOP_TURN_RAD, CornerLayout, corner_layout
from autopilot.guidance.trajectory.snap import solve_min_snap, time_scale
from autopilot.model.frames import Vec3
from autopilot.model.types import ZERO3

__all__ = ["MinSnapTrajectory", "point_to_point", "solve_min_snap"]


class MinSnapTrajectory(PolynomialTrajectory):
    """Piecewise 7th-order min-snap trajectory; build it with :meth:`through` or :meth:`with_durations`."""

    points: tuple[Vec3, ...]
    """The knots, at ``breaks_s``: the waypoints, plus the braking point as knot 1 when there is one, plus (with
    a deviation bound) the knots on the lines between waypoints (:mod:`.corners`)."""
    waypoint_times_s: tuple[float, ...]
    """When each waypoint is passed (s from the start)."""
    braking_point: Vec3 | None = None
    """Set when a start velocity could not be planned directly (see :func:`_brake_then_go`)."""
    stops: tuple[bool, ...] = ()
    """With a deviation bound: per waypoint, True where the vehicle stops (turns of ``stop_turn_rad`` or more, or a
    corner that could not be flown within the bound); empty without one."""
    deviation_m: float | None = None
    """With a deviation bound: the largest distance from the polyline through the waypoints found by sampling
    (:data:`.corners.DEVIATION_SAMPLES` per segment); None without one."""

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
        max_deviation_m: float | None = None,
        stop_turn_rad: float = DEFAULT_STOP_TURN_RAD,
    ) -> MinSnapTrajectory:
        """Min-snap through ``waypoints`` (NED, m) within the speed and acceleration limits.

        The maximum speed (m/s) and acceleration norm (m/s^2, kinematic, gravity not included) over the whole
        trajectory stay within ``max_speed_m_s`` and ``max_acc_m_s2``; the start velocity must be within the
        speed limit. Consecutive duplicate waypoints raise :class:`.base.TrajectoryError`.

        ``max_deviation_m`` None: the plain optimum, as fast as uniform time scaling allows (interior velocities
        free; C4 everywhere; the path may swing metres wide of the straight lines at sharp corners). A bound (m):
        the corner-aware layout of :mod:`.corners`: the path stays within that distance of the polyline through
        the waypoints (checked by sampling), corners are taken at speeds the acceleration limit allows, turns of
        ``stop_turn_rad`` (rad, in (0, pi]) or more stop at the waypoint (C4 everywhere except at stops, where the
        vehicle is at rest with zero velocity, acceleration and jerk, and only the snap steps).
        """
        pts = check_points("waypoints", waypoints)
        v_max = check_positive("max_speed_m_s", max_speed_m_s)
        a_max = check_positive("max_acc_m_s2", max_acc_m_s2)
        v0 = check_vec3("start_vel_ned_m_s", start_vel_ned_m_s)
        speed0 = math.sqrt(v0[0] ** 2 + v0[1] ** 2 + v0[2] ** 2)
        if speed0 > v_max:
            raise TrajectoryError("start_vel_ned_m_s", start_vel_ned_m_s, f"speed {speed0:.6g} exceeds max_speed_m_s")
        per_point, fixed_yaw = resolve_yaws("yaws", yaws, pts)
        if max_deviation_m is not None:
            bound = check_positive("max_deviation_m", max_deviation_m)
            stop_turn = check_positive("stop_turn_rad", stop_turn_rad)
            if stop_turn > math.pi:
                raise TrajectoryError("stop_turn_rad", stop_turn_rad, "must be in (0, pi]")
            return cls._corner_aware(pts, v_max, a_max, per_point, fixed_yaw, v0, bound, stop_turn)
        values, start = _channels(pts, per_point, v0)
        durs = np.array([trapezoid_time_s(distance(pts[i], pts[i + 1]), v_max, a_max) for i in range(len(pts) - 1)])
        if speed0 == 0.0:
            coeffs = solve_min_snap(durs, values, start)
            scale = _limit_scale(durs, coeffs, v_max, a_max)
            coeffs = time_scale(coeffs, scale)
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
        traj.waypoint_times_s = tuple(b for p, b in zip(pts, traj.breaks_s, strict=True) if p != traj.braking_point)
        return traj

    @classmethod
    def _corner_aware(
        cls,
        pts: list[Vec3],
        v_max: float,
        a_max: float,
        per_point: list[float] | None,
        fixed_yaw: float,
        v0: Vec3,
        bound: float,
        stop_turn: float,
    ) -> MinSnapTrajectory:
        """:meth:`through` with a deviation bound: the layout of :mod:`.corners`; with a start velocity, braking
        first (as without a bound) when that is quicker or the start velocity cannot be fitted."""
        plan = _corner_plan(corner_layout(pts, v_max, a_max, bound, stop_turn, v0), None)
        if v0 != ZERO3:
            braked = _corner_brake_then_go(pts, v0, v_max, a_max, bound, stop_turn)
            if plan is None or braked.durations_s.sum() < plan.durations_s.sum():
                plan = braked
        assert plan is not None
        coeffs = plan.coeffs
        if per_point is not None:
            yaw = _knot_yaw(plan.durations_s, len(plan.knots), plan.waypoint_knots, per_point)
            coeffs = np.concatenate((coeffs, yaw[:, None, :]), axis=1)
        traj = cls._build(plan.knots, plan.durations_s, coeffs, per_point, fixed_yaw)
        traj.waypoint_times_s = tuple(traj.breaks_s[w] for w in plan.waypoint_knots)
        traj.braking_point = plan.braking_point
        traj.stops = plan.stops
        traj.deviation_m = plan.deviation_m
        return traj


@dataclass(frozen=True)
class _CornerPlan:
    """A corner-aware layout, possibly after a brake: knots, durations, (N, 3, 8) coefficients, the knot of each
    waypoint, stops per waypoint, the sampled deviation, and the braking point (knot 1) if any."""

    knots: list[Vec3]
    durations_s: np.ndarray
    coeffs: np.ndarray
    waypoint_knots: list[int]
    stops: tuple[bool, ...]
    deviation_m: float
    braking_point: Vec3 | None


def _corner_plan(layout: CornerLayout | None, braking_point: Vec3 | None) -> _CornerPlan | None:
    if layout is None:
        return None
    knots = [(float(k[0]), float(k[1]), float(k[2])) for k in layout.knots_ned_m]
    return _CornerPlan(knots, layout.durations_s, layout.coeffs, list(layout.waypoint_knots), layout.stops,
                       layout.deviation_m, braking_point)


def _brake_point(start: Vec3, v0: Vec3, a_max: float) -> tuple[Vec3, float]:
    """Where a straight quintic-smoothstep stop along ``v0`` at peak deceleration ``a_max`` ends, and its time."""
    s0 = math.sqrt(v0[0] ** 2 + v0[1] ** 2 + v0[2] ** 2)
    t_brake = BRAKE_ACC_PEAK * s0 / a_max
    h = 0.5 * t_brake
    return (start[0] + v0[0] * h, start[1] + v0[1] * h, start[2] + v0[2] * h), t_brake


def _corner_brake_then_go(pts: list[Vec3], v0: Vec3, v_max: float, a_max: float, bound: float,
                          stop_turn: float) -> _CornerPlan:
    """Brake to rest along the start velocity (as :func:`_brake_then_go`), then the corner-aware layout from the
    braking point through the other waypoints (the deviation is measured from that polyline)."""
    brake_point, t_brake = _brake_point(pts[0], v0, a_max)
    start = np.zeros((3, 3))
    start[0] = v0
    brake = solve_min_snap(np.array([t_brake]), np.array([pts[0], brake_point]), start)
    dropped = distance(brake_point, pts[1]) < DUPLICATE_TOLERANCE_M  # the brake ends on waypoint 1
    rest_pts = [brake_point, *pts[2:]] if dropped else [brake_point, *pts[1:]]
    if len(rest_pts) < 2:
        return _CornerPlan([pts[0], brake_point], np.array([t_brake]), brake, [0, 1], (False, False), 0.0,
                           brake_point)
    rest = corner_layout(rest_pts, v_max, a_max, bound, stop_turn)
    assert rest is not None  # from rest it always fits
    knots = [pts[0], *[(float(k[0]), float(k[1]), float(k[2])) for k in rest.knots_ned_m]]
    if dropped:  # waypoint 1 is the braking point (rest waypoint 0)
        wknots = [0, 1, *[w + 1 for w in rest.waypoint_knots[1:]]]
        stops = (False, False, *rest.stops[1:])
    else:
        wknots = [0, *[w + 1 for w in rest.waypoint_knots[1:]]]
        stops = (False, *rest.stops[1:])
    return _CornerPlan(knots, np.concatenate(([t_brake], rest.durations_s)),
                       np.concatenate((brake, rest.coeffs), axis=0), wknots, stops, rest.deviation_m, brake_point)


def _knot_yaw(durations_s: np.ndarray, knot_count: int, waypoint_knots: Sequence[int],
              yaws: Sequence[float]) -> np.ndarray:
    """(N, 8) yaw coefficients for the knots' segments: the plain min-snap yaw through the per-waypoint (unwrapped)
    yaws with the waypoints' times (at rest at both ends, C4), each waypoint-to-waypoint polynomial re-expanded
    about the start of every segment it spans. (Leaving the yaw free at the knots between waypoints instead makes
    long chains of free values that are numerically singular.)"""
    breaks = np.concatenate(([0.0], np.cumsum(durations_s)))
    wk = np.asarray(waypoint_knots)
    legs = solve_min_snap(np.diff(breaks[wk]), np.asarray(yaws, dtype=float)[:, None])[:, 0, :]  # (W-1, 8)
    leg_of = np.searchsorted(wk, np.arange(knot_count - 1), side="right") - 1  # the leg each segment lies in
    offset = breaks[:-1] - breaks[wk[leg_of]]  # segment start, in the leg's local time
    # Taylor shift: q(tau) = p(offset + tau); q_k = sum_{m >= k} C(m, k) offset^(m - k) p_m
    expo = np.clip(_POW8[None, :] - _POW8[:, None], 0, None)  # (k, m) -> m - k
    shift = _BINOM[None, :, :] * offset[:, None, None] ** expo[None, :, :]  # (N, k, m)
    return np.einsum("nkm,nm->nk", shift, legs[leg_of])


_POW8 = np.arange(8)
_BINOM = np.array([[math.comb(m, k) if m >= k else 0 for m in range(8)] for k in range(8)], dtype=float)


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
    coeffs = np.concatenate((brake, time_scale(rest, scale)), axis=0)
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
