"""Corner-aware minimum snap: through fly-through waypoints, within a bound of the straight lines between them.

Why: the plain min-snap of :class:`.minsnap.MinSnapTrajectory` (interior velocities free, durations scaled
uniformly to the limits) takes a corner near full speed, and a long segment bends at almost no snap cost, so
the path swings far off the lines a PX4 or ArduPilot user expects it to follow: 2.5 m at the corners of a 5 m
square at 2 m/s, 9.8 m on a 20 m square. Here the same polynomials (7th order, one banded solve) get a layout
that bounds the deviation from the polyline: where the vehicle may turn, at what speed, and how long each piece
lasts (per-segment time allocation with fixed derivatives at knots; the idea of corner speeds is PX4's and
ArduPilot's, the knots on the lines are Richter, Bry and Roy's (2013) extra waypoints where a path leaves its
corridor, placed in advance).

The layout (every choice is then checked on the built trajectory and corrected):

1. Turns. At waypoint k the path turns by theta_k, the angle between the incoming and the outgoing line.
   A turn of at least ``stop_turn_rad`` is a stop: position, velocity, acceleration and jerk fixed (at rest).
   Every other interior waypoint is passed at a corner speed s_k along the bisector of the two lines (velocity
   fixed; acceleration and jerk free, so the snap is continuous there), and the turn is confined to a zone of
   half-length d_k: the trajectory passes through knots on both lines at d_k from the waypoint with velocity
   and acceleration along the line. A turn's deviation from the lines grows like beta(theta) d sin(theta/2),
   its peak acceleration like gamma(theta) theta s^2 / d (:data:`TURN_SHAPE`, measured on isolated turns), so
   d_k follows from the deviation bound and s_k from the acceleration limit (a corner speed like PX4's
   sqrt(a r tan(alpha/2)) for a turn of radius r, here for the shape min-snap flies). Zones are clamped to half
   of each adjacent line (the zones of neighbouring corners may meet; then the turns are tighter and slower) and
   to what a turn at the speed limit needs (:data:`ZONE_SPEED_MARGIN`); each zone piece lasts its path length
   (``path`` in :data:`TURN_SHAPE`) over the corner speed.
2. Lines. Along each line a trapezoidal speed profile from s_k to s_{k+1} (the speed limit and a per-line ramp
   acceleration) gives knot speeds and along-line accelerations at the zone ends, at the profile's breakpoints
   and every :data:`CRUISE_PIECE_S` of flight; the segment durations are the profile's times between knots.
   Velocity and acceleration fixed along the line at these knots (jerk free: snap continuous) keep the straight
   parts straight.
3. Solve (:func:`.snap.solve_min_snap_constrained`), then measure: the deviation per corner (sampled), the peak
   acceleration per turn and per line; move zone lengths, corner speeds and ramp accelerations toward the bound
   and the limits; a few rounds (:data:`MAX_ROUNDS`). A corner still beyond the bound after them gets a shorter
   zone (and a lower speed) until it is within, and after :data:`MAX_SHRINKS` tries becomes a stop (its lines
   are then straight: deviation zero there).
4. Scale time uniformly so that the maximum speed and acceleration meet the limits (the binding one with
   equality). Time scaling leaves the path as it is, so the deviation is unaffected. A start velocity is
   physical: then the scaled times are solved again until they fit (or, when they cannot, None: the caller
   brakes first).

Continuity: position through snap continuous at every knot except stops, where the vehicle is at rest with zero
velocity, acceleration and jerk and only the snap steps (as at the start and the end of any rest-to-rest
trajectory). The deviation bound is checked on :data:`DEVIATION_SAMPLES` samples per segment, aiming at
:data:`DEVIATION_AIM` of the bound, so the true maximum stays within it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from autopilot.guidance.trajectory.base import _DERIV, MAX_DEGREE, segment_max_norms
from autopilot.guidance.trajectory.snap import solve_min_snap_constrained, time_scale
from autopilot.model.frames import Vec3

DEFAULT_STOP_TURN_RAD = math.radians(150.0)
"""Turns at least this sharp stop at the waypoint (a reversal has no direction to pass it in)."""
CRUISE_PIECE_S = 1.0
"""Longest planned duration (s) of a segment along a line: longer stretches get intermediate knots."""
DEVIATION_AIM = 0.85
"""Zone lengths aim at this fraction of the deviation bound."""
DEVIATION_SAMPLES = 16
"""Samples per segment for the deviation check."""
MAX_ROUNDS = 2
"""Measure-and-correct rounds of the layout before the final check (zones may grow in the first only)."""
MAX_SHRINKS = 4
"""After the rounds, corners still beyond the bound get shorter zones this many times, then stop."""
SETTLED = 0.05
"""The rounds end when no zone or corner speed moves by more than this fraction (ramp accelerations: twice it)."""
MIN_CORNER_SPEED_FRACTION = 0.05
"""A corner whose speed would fall below this fraction of the speed limit stops instead."""
RAMP_ACC_START = 0.55
"""Initial ramp acceleration as a fraction of the limit (a 7th-order ramp peaks at about 1.8 times its mean)."""
_EPS_M = 1e-6

TURN_SHAPE: tuple[tuple[float, float, float, float], ...] = (
    (0.0, 0.1215, 2.20, 1.0),
    (20.0, 0.124, 2.16, 1.005),
    (45.0, 0.132, 2.02, 1.022),
    (60.0, 0.140, 1.88, 1.039),
    (90.0, 0.162, 1.59, 1.089),
    (120.0, 0.193, 1.41, 1.165),
    (150.0, 0.232, 1.24, 1.275),
    (180.0, 0.274, 1.07, 1.47),
)
"""(turn deg, beta, gamma, path) of an isolated turn with zone half-length d and corner speed s: deviation =
beta d sin(theta/2), peak acceleration = gamma theta s^2 / d; the path through the zone is ``path`` times longer
than the lines, so each zone piece lasts path d / s (the start values of the per-corner corrections)."""
_SHAPE = np.array(TURN_SHAPE)


@dataclass(frozen=True)
class CornerLayout:
    """The result: knots and the polynomials through them (N segments), before yaw is added.

    ``knots_ned_m``: (N+1, 3) knot positions; ``durations_s``: (N,); ``coeffs``: (N, 3, 8) ascending powers of
    the local time; ``waypoint_knots``: the knot index of each waypoint; ``stops``: per waypoint, True where the
    vehicle stops (interior waypoints only; the ends are at rest anyway); ``corner_speeds_m_s``: per waypoint,
    the planned speed there; ``deviation_m``: the sampled maximum distance from the polyline.
    """

    knots_ned_m: np.ndarray
    durations_s: np.ndarray
    coeffs: np.ndarray
    waypoint_knots: tuple[int, ...]
    stops: tuple[bool, ...]
    corner_speeds_m_s: tuple[float, ...]
    deviation_m: float


@dataclass
class _Build:
    """One layout as built: knot values, which are fixed, durations, and what each knot and segment is."""

    values: np.ndarray  # (M+1, 4, 3)
    known: np.ndarray  # (M+1, 4)
    durations: np.ndarray  # (M,)
    knot_wp: np.ndarray  # (M+1,) waypoint index of a knot, -1 for a knot on a line
    seg_line: np.ndarray  # (M,) the line each segment lies on
    seg_other: np.ndarray  # (M,) for a segment at a corner the corner's other line, else seg_line
    waypoint_knots: list[int]


class _Geometry:
    """The polyline: points, unit directions, lengths, turn angles and corner tangents (per waypoint)."""

    def __init__(self, pts: Sequence[Vec3]) -> None:
        self.p = np.asarray(pts, dtype=float)
        d = np.diff(self.p, axis=0)
        self.length = np.linalg.norm(d, axis=1)
        self.u = d / self.length[:, None]
        n = len(self.length)
        self.n = n
        self.theta = np.zeros(n + 1)
        self.tangent = np.zeros((n + 1, 3))
        if n > 1:
            cos_t = np.clip(np.sum(self.u[:-1] * self.u[1:], axis=1), -1.0, 1.0)
            self.theta[1:-1] = np.arccos(cos_t)
            t = self.u[:-1] + self.u[1:]
            norm = np.linalg.norm(t, axis=1)
            self.tangent[1:-1] = t / np.where(norm > 1e-12, norm, 1.0)[:, None]
        self.path_factor = np.interp(np.degrees(self.theta), _SHAPE[:, 0], _SHAPE[:, 3])
        self.zone_limit = np.zeros(n + 1)
        if n > 1:
            self.zone_limit[1:-1] = 0.5 * np.minimum(self.length[:-1], self.length[1:])


def _profile(length: float, s0: float, s1: float, v: float, a: float) -> tuple[float, float, float]:
    """Trapezoidal speed profile over ``length`` from ``s0`` to ``s1``: (peak speed, end of the acceleration,
    start of the deceleration) in m/s and m along the line; the end speeds must be reachable (feasible)."""
    vp = min(v, math.sqrt(max(0.0, (2.0 * a * length + s0 * s0 + s1 * s1) / 2.0)))
    vp = max(vp, s0, s1, 1e-9)
    xa = min(length, (vp * vp - s0 * s0) / (2.0 * a))
    xb = max(xa, length - (vp * vp - s1 * s1) / (2.0 * a))
    return vp, xa, xb


def _at(x: float, s0: float, a: float, vp: float, xa: float, xb: float) -> tuple[float, float, float]:
    """(time from the line's start, speed, along-line acceleration) at ``x`` m on a :func:`_profile`."""
    if x < xa:
        sp = math.sqrt(s0 * s0 + 2.0 * a * x)
        return (sp - s0) / a, sp, a
    t = (vp - s0) / a
    if x <= xb:
        return t + (x - xa) / vp, vp, 0.0
    sp = math.sqrt(max(vp * vp - 2.0 * a * (x - xb), 0.0))
    return t + (xb - xa) / vp + (vp - sp) / a, sp, -a


MERGE_FRACTION = 0.25
"""A straight part shorter than this fraction of its two zones is given to the zones (no segment of its own)."""
MIN_PIECE_S = 0.25
"""A profile breakpoint closer than this (s) to a knot on the same line gets no knot of its own."""
ZONE_SPEED_MARGIN = 1.5
"""A zone is at most this many times the length a turn at the speed limit needs at the acceleration limit
(gamma theta v^2 / a): longer zones would only let the speed wander inside them."""
MIN_ZONE_FRACTION = 0.1
"""Zones are at least this fraction of their limit (half the shorter adjacent line), even at a straight-on
waypoint, which needs none."""
REFINE_FRACTION = 0.75
"""The exact limit search covers the segments whose sampled speed or acceleration ratio is at least this fraction
of the largest (a segment's sampled maximum is within a few per cent of its true one)."""
ZONE_RAMP_FRACTION = 0.5
"""Inside a turn zone the speed may change at this fraction of the line's ramp acceleration (when the straight
part of the line is too short for the change)."""


def _zone_speeds(length: float, s0: float, s1: float, z0: float, z1: float, a: float) -> tuple[float, float]:
    """Speeds at the ends of a line's straight part: the corner speeds, unless the straight part is too short
    for the change, then the rest of the change is made in the zones (in proportion to their lengths)."""
    straight = max(length - z0 - z1, 0.0)
    delta = s1 * s1 - s0 * s0
    excess = abs(delta) - 2.0 * a * straight
    if excess <= 0.0 or z0 + z1 <= 0.0:
        return s0, s1
    sign = 1.0 if delta > 0.0 else -1.0
    lo = math.sqrt(max(s0 * s0 + sign * excess * z0 / (z0 + z1), 0.0))
    hi = math.sqrt(max(s1 * s1 - sign * excess * z1 / (z0 + z1), 0.0))
    return lo, hi


def _feasible(speeds: np.ndarray, lengths: np.ndarray, zone: np.ndarray, ramp: np.ndarray,
              keep_first: bool) -> np.ndarray:
    """Corner speeds lowered so that each line can change between its end speeds: at its ramp acceleration
    on the straight part, at :data:`ZONE_RAMP_FRACTION` of it in the zones."""
    s = speeds.copy()
    n = len(lengths)
    room = 2.0 * ramp * (np.maximum(lengths - zone[:-1] - zone[1:], 0.0) + ZONE_RAMP_FRACTION * (zone[:-1] + zone[1:]))
    for k in range(n):
        s[k + 1] = min(s[k + 1], math.sqrt(s[k] * s[k] + room[k]))
    for k in range(n - 1, 0 if keep_first else -1, -1):
        s[k] = min(s[k], math.sqrt(s[k + 1] * s[k + 1] + room[k]))
    return s


def _build(geo: _Geometry, zone: np.ndarray, speed: np.ndarray, stop: np.ndarray, ramp: np.ndarray,
           v_max: float, start_vel: np.ndarray) -> _Build:
    """The knots of a layout (see the module docstring, steps 1 and 2) and the durations between them."""
    n = geo.n
    # per knot: line index, distance along it, speed, along-line acceleration, kind, waypoint index (-1: none);
    # kind 0: waypoint at rest (all known), 1: position and velocity known, 2: position, velocity and acceleration
    rows: list[tuple[int, float, float, float, int, int]] = [(0, 0.0, 0.0, 0.0, 0, 0)]
    seg_line: list[int] = []
    durs: list[float] = []
    wknots = [0]
    lengths = geo.length.tolist()
    speeds = speed.tolist()
    zones = zone.tolist()
    ramps = ramp.tolist()
    paths = geo.path_factor.tolist()
    for k in range(n):
        length, a = lengths[k], ramps[k]
        s0, s1, z0, z1 = speeds[k], speeds[k + 1], zones[k], zones[k + 1]
        straight = max(length - z0 - z1, 0.0)
        if 0.0 < straight < MERGE_FRACTION * (z0 + z1):  # too short for a segment of its own: the zones meet
            z0, z1 = z0 * length / (z0 + z1), z1 * length / (z0 + z1)
            straight = 0.0
        lo, hi = _zone_speeds(length, s0, s1, z0, z1, a)
        vp, xa, xb = _profile(straight, lo, hi, v_max, a)
        t_lo = paths[k] * 2.0 * z0 / (s0 + lo) if z0 > _EPS_M else 0.0
        t_prev = 0.0
        if straight <= _EPS_M:
            t_end = t_lo + (paths[k + 1] * 2.0 * z1 / (hi + s1) if z1 > _EPS_M else 0.0)
            if z0 > _EPS_M and z1 > _EPS_M:  # the zones meet: one knot, its acceleration free
                rows.append((k, z0, lo, 0.0, 1, -1))
                durs.append(t_lo)
                seg_line.append(k)
                t_prev = t_lo
        else:
            t_straight, knots = _straight_knots(straight, lo, a, vp, xa, xb, z0 > _EPS_M, z1 > _EPS_M)
            t_end = t_lo + t_straight + (paths[k + 1] * 2.0 * z1 / (hi + s1) if z1 > _EPS_M else 0.0)
            for x, t, sp, ac in knots:
                t += t_lo
                rows.append((k, z0 + x, sp, ac, 2, -1))
                durs.append(t - t_prev)
                seg_line.append(k)
                t_prev = t
        durs.append(t_end - t_prev)
        seg_line.append(k)
        at_rest = k + 1 == n or bool(stop[k + 1])
        rows.append((k, length, 0.0 if at_rest else s1, 0.0, 0 if at_rest else 1, k + 1))
        wknots.append(len(rows) - 1)
    return _assemble(geo, rows, seg_line, durs, wknots, stop, start_vel)


def _straight_knots(straight: float, lo: float, a: float, vp: float, xa: float, xb: float, zone_before: bool,
                    zone_after: bool) -> tuple[float, list[tuple[float, float, float, float]]]:
    """The straight part of a line: its duration and its knots (distance on it, time, speed, acceleration): the
    profile's breakpoints and cruise pieces, its start after a zone and its end before one."""
    t_straight = _at(straight, lo, a, vp, xa, xb)[0]
    marks, mark_t = [0.0], [0.0]
    for x in (xa, xb):  # the profile's breakpoints, unless within MIN_PIECE_S of a knot
        t_x = _at(x, lo, a, vp, xa, xb)[0]
        if t_x - mark_t[-1] >= MIN_PIECE_S and t_straight - t_x >= MIN_PIECE_S:
            marks.append(x)
            mark_t.append(t_x)
    marks.append(straight)
    mark_t.append(t_straight)
    # (distance on the straight part, time, speed, acceleration) of its knots
    knots: list[tuple[float, float, float, float]] = [(0.0, 0.0, lo, 0.0)] if zone_before else []
    for i in range(len(marks) - 1):
        p, q = marks[i], marks[i + 1]
        pieces = max(1, math.ceil((mark_t[i + 1] - mark_t[i]) / CRUISE_PIECE_S - 1e-9))
        for j in range(1, pieces):
            x = p + (q - p) * j / pieces
            knots.append((x, *_at(x, lo, a, vp, xa, xb)))
        if i + 2 < len(marks) or zone_after:  # (the end of the straight part may be the waypoint)
            knots.append((q, mark_t[i + 1], _at(q, lo, a, vp, xa, xb)[1], 0.0))  # a breakpoint or zone end
    return t_straight, knots


def _assemble(geo: _Geometry, rows: list[tuple[int, float, float, float, int, int]], seg_line: list[int],
              durs: list[float], wknots: list[int], stop: np.ndarray, start_vel: np.ndarray) -> _Build:
    """The knot rows of :func:`_build` as arrays: values and what is known of them, segments and their corners."""
    n = geo.n
    table = np.array(rows)
    li = table[:, 0].astype(int)
    dirs = geo.u[li]
    kinds = table[:, 4].astype(int)
    wp = table[:, 5].astype(int)
    m = len(li)
    values = np.zeros((m, 4, 3))
    values[:, 0] = geo.p[li] + dirs * table[:, 1:2]
    vdir = np.where(((wp > 0) & (kinds == 1))[:, None], geo.tangent[np.maximum(wp, 0)], dirs)
    values[:, 1] = vdir * table[:, 2:3]
    values[:, 2] = dirs * table[:, 3:4]
    values[0, 0] = geo.p[0]
    values[0, 1] = start_vel
    values[wknots, 0] = geo.p  # exact waypoint positions
    known = np.zeros((m, 4), dtype=bool)
    known[:, 0] = True
    known[:, 1] = True
    known[kinds != 1, 2] = True
    known[kinds == 0, 3] = True
    seg = np.asarray(seg_line)
    first = np.ones(len(seg), dtype=bool)
    first[1:] = seg[1:] != seg[:-1]
    last = np.ones(len(seg), dtype=bool)
    last[:-1] = seg[:-1] != seg[1:]
    corner = np.zeros(n + 1, dtype=bool)
    corner[1:-1] = ~stop[1:-1]
    other = seg.copy()
    starts_at_corner = first & corner[seg]
    other[starts_at_corner] = seg[starts_at_corner] - 1
    ends_at_corner = last & corner[seg + 1]
    other[ends_at_corner] = seg[ends_at_corner] + 1
    return _Build(values, known, np.asarray(durs), wp, seg, other, wknots)


def _sampled(geo: _Geometry, b: _Build, coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment, from :data:`DEVIATION_SAMPLES` samples: the largest distance to the polyline (to its own line
    and, at a corner, the corner's other line), the largest speed and the largest acceleration norm."""
    m = len(b.durations)
    u = np.linspace(0.0, 1.0, DEVIATION_SAMPLES)
    tau = b.durations[:, None] * u[None, :]
    powers = np.empty((m, MAX_DEGREE + 1, DEVIATION_SAMPLES))
    powers[:, 0] = 1.0
    for k in range(1, MAX_DEGREE + 1):
        powers[:, k] = powers[:, k - 1] * tau
    rows = np.matmul(np.concatenate((coeffs, np.matmul(coeffs, _D1T), np.matmul(coeffs, _D2T)), axis=1), powers)
    pts, vel, acc = rows[:, 0:3], rows[:, 3:6], rows[:, 6:9]  # (M, 3, G) each
    best: np.ndarray | None = None
    for line in (b.seg_line, b.seg_other):
        d = geo.u[line]
        rel = pts - geo.p[line][:, :, None]
        w = np.clip(np.einsum("mkg,mk->mg", rel, d), 0.0, geo.length[line][:, None])
        off = rel - w[:, None, :] * d[:, :, None]
        dist = np.einsum("mkg,mkg->mg", off, off)
        best = dist if best is None else np.minimum(best, dist)
    assert best is not None
    speed = np.sqrt(np.einsum("mkg,mkg->mg", vel, vel).max(axis=1))
    accel = np.sqrt(np.einsum("mkg,mkg->mg", acc, acc).max(axis=1))
    return np.sqrt(best.max(axis=1)), speed, accel


_D1T = np.ascontiguousarray(_DERIV[1].T)
_D2T = np.ascontiguousarray(_DERIV[2].T)


def _shape(theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    deg = np.degrees(theta)
    return np.interp(deg, _SHAPE[:, 0], _SHAPE[:, 1]), np.interp(deg, _SHAPE[:, 0], _SHAPE[:, 2])


def corner_layout(
    pts: Sequence[Vec3],
    max_speed_m_s: float,
    max_acc_m_s2: float,
    max_deviation_m: float,
    stop_turn_rad: float = DEFAULT_STOP_TURN_RAD,
    start_vel_ned_m_s: Vec3 = (0.0, 0.0, 0.0),
) -> CornerLayout | None:
    """The corner-aware layout through ``pts`` (NED, m; validated, no duplicates) within the limits and the bound
    (see the module docstring). None when the start velocity cannot be fitted by scaling (brake first)."""
    geo = _Geometry(pts)
    v0 = np.asarray(start_vel_ned_m_s, dtype=float)
    moving = bool(np.any(v0 != 0.0))
    st = _State(geo, max_speed_m_s, max_acc_m_s2, max_deviation_m, stop_turn_rad, v0)
    rounds = shrinks = 0
    while True:
        b, coeffs, s_use = st.solve()
        seg_dev, seg_speed, seg_acc = _sampled(geo, b, coeffs)
        dev, speed, acc, line_acc = st.stats(b, seg_dev, seg_speed, seg_acc)
        if rounds < MAX_ROUNDS:
            rounds += 1
            if st.correct(s_use, dev, speed, acc, line_acc, grow=rounds == 1):
                continue
        over = st.corner & (dev > max_deviation_m)
        if not over.any():
            break
        shrinks += 1
        if shrinks <= MAX_SHRINKS:  # still beyond the bound: tighter zones there, slower to keep the acceleration
            factor = DEVIATION_AIM * max_deviation_m / dev[over]
            st.zone[over] *= factor
            st.speed[over] = s_use[over] * np.sqrt(factor)
        else:  # stop there: exact lines on both sides
            st.stop |= over
            st.corner &= ~over
    ratio = np.maximum(seg_speed / max_speed_m_s, np.sqrt(seg_acc / max_acc_m_s2))
    return _finish(geo, st, b, coeffs, float(seg_dev.max()), moving, ratio)


class _State:
    """The layout's parameters per waypoint (zone half-length, corner speed, stop) and per line (ramp
    acceleration), and the measure-and-correct step."""

    def __init__(self, geo: _Geometry, v_max: float, a_max: float, bound: float, stop_turn_rad: float,
                 v0: np.ndarray) -> None:
        n = geo.n
        self.geo = geo
        self.v_max, self.a_max, self.bound = v_max, a_max, bound
        self.v0 = v0
        self.moving = bool(np.any(v0 != 0.0))
        beta, gamma = _shape(geo.theta)
        self.half = np.sin(0.5 * geo.theta)
        self.stop = np.zeros(n + 1, dtype=bool)
        self.stop[1:-1] = geo.theta[1:-1] >= stop_turn_rad
        self.corner = np.zeros(n + 1, dtype=bool)
        self.corner[1:-1] = ~self.stop[1:-1]
        c = self.corner
        # a zone need not be longer than a turn at the speed limit needs (then the corner is flown at full speed)
        need = ZONE_SPEED_MARGIN * gamma * geo.theta * v_max * v_max / a_max
        self.zone_cap = np.minimum(geo.zone_limit, np.maximum(need, MIN_ZONE_FRACTION * geo.zone_limit))
        self.zone = np.zeros(n + 1)
        self.zone[c] = np.minimum(bound * DEVIATION_AIM / (beta[c] * np.maximum(self.half[c], 1e-12)),
                                  self.zone_cap[c])
        self.speed = np.zeros(n + 1)
        self.speed[c] = np.sqrt(a_max * self.zone[c] / (gamma[c] * np.maximum(geo.theta[c], 1e-12)))
        self.speed = np.minimum(self.speed, v_max)
        self.speed[0] = max(0.0, float(v0 @ geo.u[0]))
        self.ramp = np.full(n, RAMP_ACC_START * a_max)

    def solve(self) -> tuple[_Build, np.ndarray, np.ndarray]:
        interior = np.arange(self.geo.n + 1) > 0
        self.zone[~self.corner] = 0.0
        self.speed[~self.corner & interior] = 0.0
        s_use = _feasible(self.speed, self.geo.length, self.zone, self.ramp, keep_first=self.moving)
        b = _build(self.geo, self.zone, s_use, self.stop, self.ramp, self.v_max, self.v0)
        coeffs = solve_min_snap_constrained(b.durations, b.values, b.known)
        return b, coeffs, s_use

    def stats(self, b: _Build, seg_dev: np.ndarray, seg_speed: np.ndarray,
              seg_acc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per waypoint: deviation, peak speed and peak acceleration of its turn; per line: peak acceleration of its
        ramps. Deviation on a line between corners counts for both corners; that of the first segment from a start
        velocity (which may point off the line) for none."""
        n = self.geo.n
        if self.moving:
            seg_dev = seg_dev.copy()
            seg_dev[0] = 0.0
        start_wp = b.knot_wp[:-1]
        end_wp = b.knot_wp[1:]
        turn_of = np.where((end_wp >= 0) & self.corner[np.maximum(end_wp, 0)], end_wp,
                           np.where((start_wp >= 0) & self.corner[np.maximum(start_wp, 0)], start_wp, -1))
        dev = np.zeros(n + 1)
        speed = np.zeros(n + 1)
        acc = np.zeros(n + 1)
        line_acc = np.zeros(n)
        t = turn_of >= 0
        np.maximum.at(dev, turn_of[t], seg_dev[t])
        np.maximum.at(acc, turn_of[t], seg_acc[t])
        np.maximum.at(speed, turn_of[t], seg_speed[t])
        lines = b.seg_line[~t]
        np.maximum.at(line_acc, lines, seg_acc[~t])
        np.maximum.at(dev, lines, seg_dev[~t])
        np.maximum.at(dev, lines + 1, seg_dev[~t])
        dev[~self.corner] = 0.0
        return dev, speed, acc, line_acc

    def correct(self, s_use: np.ndarray, dev: np.ndarray, speed: np.ndarray, acc: np.ndarray,
                line_acc: np.ndarray, grow: bool) -> bool:
        """Move zones toward the deviation aim (longer ones only when ``grow``), corner speeds and ramp
        accelerations toward the acceleration limit; True when anything changed noticeably."""
        bound, a_max = self.bound, self.a_max
        changed = False
        c = self.corner.copy()
        zone = self.zone
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = np.where(dev > 0.0, bound * DEVIATION_AIM / dev, 2.0)
        factor = np.clip(factor, 0.2, 2.0)
        longer = c & (dev < 0.75 * bound) & (zone < 0.99 * self.zone_cap) & grow
        shrink = c & (dev > 0.97 * bound)
        new_zone = zone.copy()
        new_zone[longer | shrink] = np.minimum(zone[longer | shrink] * factor[longer | shrink],
                                              self.zone_cap[longer | shrink])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(acc > 0.0, a_max / acc, 4.0) * np.where(zone > 0.0, new_zone / zone, 1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            v_ratio = np.where(speed > 0.0, self.v_max / speed, 2.0)
        new_speed = np.minimum(s_use * np.minimum(np.sqrt(np.clip(ratio, 0.25, 4.0)), v_ratio), self.v_max)
        moved = c & ((np.abs(new_zone - zone) > SETTLED * np.maximum(zone, 1e-9))
                     | (np.abs(new_speed - self.speed) > SETTLED * np.maximum(self.speed, 1e-9)))
        if moved.any():
            changed = True
        self.zone[c] = new_zone[c]
        self.speed[c] = new_speed[c]
        slow = c & (self.speed < MIN_CORNER_SPEED_FRACTION * self.v_max)
        if slow.any():
            self.stop |= slow
            self.corner &= ~slow
            changed = True
        with np.errstate(divide="ignore"):
            r = np.where(line_acc > 0.0, a_max / line_acc, 2.0)
        new_ramp = np.clip(self.ramp * np.clip(r, 0.5, 2.0), 0.2 * a_max, a_max)
        if np.any(np.abs(new_ramp - self.ramp) > 2.0 * SETTLED * self.ramp):
            changed = True
        self.ramp = new_ramp
        return changed


def _limit_scale(durs: np.ndarray, coeffs: np.ndarray, v_max: float, a_max: float,
                 sampled_ratio: np.ndarray | None) -> float:
    """The time-scale factor that brings the exact maximum speed and acceleration onto the limits. With the
    segments' sampled limit ratios, only those within :data:`REFINE_FRACTION` of the largest are searched."""
    idx = np.arange(len(durs)) if sampled_ratio is None else np.nonzero(
        sampled_ratio >= REFINE_FRACTION * sampled_ratio.max())[0]
    breaks = np.concatenate(([0.0], np.cumsum(durs[idx])))
    v, a = segment_max_norms(breaks, coeffs[idx], overall=True)
    return max(float(v.max()) / v_max, math.sqrt(float(a.max()) / a_max)) * (1.0 + 1e-9)


def _finish(geo: _Geometry, st: _State, b: _Build, coeffs: np.ndarray, deviation: float, moving: bool,
            sampled_ratio: np.ndarray) -> CornerLayout | None:
    """Uniform time scaling onto the limits (with a start velocity: solved again until it fits)."""
    v_max, a_max = st.v_max, st.a_max
    best: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    durs = b.durations
    values = b.values.copy()
    for i in range(20):
        scale = _limit_scale(durs, coeffs, v_max, a_max, sampled_ratio if i == 0 else None)
        if not moving:
            best = (durs * scale, time_scale(coeffs, scale), values[:, 1] / scale)
            break
        if scale <= 1.0 and (best is None or durs.sum() < best[0].sum()):
            best = (durs, coeffs, values[:, 1].copy())
        if 1.0 - 1e-3 <= scale <= 1.0:
            break
        step = scale if scale < 1.0 else scale * (1.0 + 1e-3)
        durs = durs * step
        values[1:, 1] /= step
        values[1:, 2] /= step * step
        coeffs = solve_min_snap_constrained(durs, values, b.known)
    if best is None:
        return None
    durs, coeffs, vel = best
    if moving:  # solved again at other times: the path changed a little
        final = _Build(values, b.known, durs, b.knot_wp, b.seg_line, b.seg_other, b.waypoint_knots)
        deviation = float(_sampled(geo, final, coeffs)[0].max())
    speeds = tuple(float(np.linalg.norm(vel[w])) for w in b.waypoint_knots)
    return CornerLayout(
        knots_ned_m=b.values[:, 0].copy(),
        durations_s=durs,
        coeffs=coeffs,
        waypoint_knots=tuple(b.waypoint_knots),
        stops=tuple(bool(x) for x in st.stop),
        corner_speeds_m_s=speeds,
        deviation_m=deviation,
    )
