"""The trajectory interface, its input errors, and the piecewise-polynomial engine the generators share.

A trajectory is a function of time relative to its own start: ``sample(t_s) -> TrajectoryPoint`` with
position, velocity, acceleration, jerk and snap in NED (m, m/s, m/s^2, m/s^3, m/s^4) and yaw (rad,
wrapped to [-pi, pi)) with its rate and acceleration. Conventions (the same for every generator):

- ``t_s < 0`` returns the point at ``t_s = 0`` (with its derivatives);
- ``t_s >= duration_s`` returns the final point held: final position and yaw, all derivatives zero.

:class:`PolynomialTrajectory` holds segments of polynomials in local time (coefficients ascending,
stored once per segment in an (18, 8) matrix whose rows are position, velocity, acceleration, jerk and
snap per axis and yaw, its rate and acceleration); ``sample`` finds the segment by binary search over
the segment start times and evaluates all 18 rows with one small matrix-vector product. It is called
by the 500 Hz control loop; construction may use numpy freely.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np

from autopilot.model.frames import Vec3, wrap_pi
from autopilot.model.types import ZERO3, TrajectoryPoint

MAX_DEGREE = 7
"""Highest polynomial degree the engine stores (min-snap segments are 7th order)."""

DUPLICATE_TOLERANCE_M = 1e-6
"""Consecutive points closer than this are duplicates (see :func:`check_points`)."""


def wrap_yaw(yaw_rad: float) -> float:
    """``frames.wrap_pi`` that leaves angles already in [-pi, pi) bit-exact (no rounding by the modulo)."""
    return yaw_rad if -math.pi <= yaw_rad < math.pi else wrap_pi(yaw_rad)


class TrajectoryError(ValueError):
    """Invalid input to a trajectory generator. ``field`` names the argument (with index), ``value`` its value."""

    def __init__(self, field: str, value: object, reason: str) -> None:
        super().__init__(f"{field} = {value!r}: {reason}")
        self.field = field
        self.value = value
        self.reason = reason


@runtime_checkable
class Trajectory(Protocol):
    """What the flight core and the controllers consume. Pure: ``sample`` has no side effects visible outside."""

    @property
    def duration_s(self) -> float:
        """Time from the start to the final point (s); may be ``math.inf`` for an open-ended hold."""
        ...

    def sample(self, t_s: float) -> TrajectoryPoint:
        """The setpoint at ``t_s`` seconds after the trajectory's start (see the module docstring for the ends)."""
        ...


# ---------------------------------------------------------------------------------------------------------------
# input checks (shared by every generator)


def check_finite(field: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise TrajectoryError(field, value, "must be a finite number")
    return v


def check_positive(field: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v > 0.0):
        raise TrajectoryError(field, value, "must be a finite number > 0")
    return v


def check_non_negative(field: str, value: float) -> float:
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise TrajectoryError(field, value, "must be a finite number >= 0")
    return v


def check_vec3(field: str, value: Sequence[float]) -> Vec3:
    try:
        n = len(value)
    except TypeError:
        raise TrajectoryError(field, value, "must be a sequence of 3 numbers (north, east, down)") from None
    if n != 3:
        raise TrajectoryError(field, value, "must be a sequence of 3 numbers (north, east, down)")
    out = (float(value[0]), float(value[1]), float(value[2]))
    if not all(math.isfinite(c) for c in out):
        raise TrajectoryError(field, value, "every component must be finite")
    return out


def check_points(field: str, points: Sequence[Sequence[float]], *, drop_duplicates: bool = False) -> list[Vec3]:
    """Validate a list of NED points (m): at least 2, finite, no consecutive duplicates.

    Consecutive points closer than :data:`DUPLICATE_TOLERANCE_M` raise a :class:`TrajectoryError`, or are
    dropped (keeping the first of each run) when ``drop_duplicates``; at least 2 distinct points must remain.
    """
    try:
        n = len(points)
    except TypeError:
        raise TrajectoryError(field, points, "must be a sequence of NED points") from None
    if n < 2:
        raise TrajectoryError(f"len({field})", n, "need at least 2 points")
    out: list[Vec3] = []
    for i, p in enumerate(points):
        q = check_vec3(f"{field}[{i}]", p)
        if out and distance(out[-1], q) < DUPLICATE_TOLERANCE_M:
            if drop_duplicates:
                continue
            raise TrajectoryError(f"{field}[{i}]", p, f"duplicates the previous point {out[-1]!r}")
        out.append(q)
    if len(out) < 2:
        raise TrajectoryError(f"len({field})", len(out), "need at least 2 distinct points")
    return out


def distance(a: Vec3, b: Vec3) -> float:
    return math.sqrt((b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2 + (b[2] - a[2]) ** 2)


def unwrap_yaws(field: str, yaws: Sequence[float], count: int) -> list[float]:
    """Per-point yaws (rad) made continuous: each step is the shortest turn (in [-pi, pi)) from the previous."""
    if len(yaws) != count:
        raise TrajectoryError(f"len({field})", len(yaws), f"need one yaw per point ({count})")
    out: list[float] = []
    for i, y in enumerate(yaws):
        v = check_finite(f"{field}[{i}]", y)
        out.append(wrap_yaw(v) if not out else out[-1] + wrap_pi(v - out[-1]))
    return out


def trapezoid_time_s(distance_m: float, max_speed_m_s: float, max_acc_m_s2: float) -> float:
    """Rest-to-rest time over a distance with a trapezoidal (bang-coast-bang) speed profile."""
    if distance_m * max_acc_m_s2 >= max_speed_m_s * max_speed_m_s:
        return distance_m / max_speed_m_s + max_speed_m_s / max_acc_m_s2
    return 2.0 * math.sqrt(distance_m / max_acc_m_s2)


# ---------------------------------------------------------------------------------------------------------------
# piecewise polynomials

_FACT = [math.factorial(k) for k in range(MAX_DEGREE + 1)]


def _derivative_matrix(order: int) -> np.ndarray:
    """(8, 8) D with coeffs_of_derivative = D @ coeffs (ascending powers)."""
    d = np.zeros((MAX_DEGREE + 1, MAX_DEGREE + 1))
    for k in range(order, MAX_DEGREE + 1):
        d[k - order, k] = _FACT[k] / _FACT[k - order]
    return d


_DERIV = [_derivative_matrix(r) for r in range(5)]
_DERIV_T = [np.ascontiguousarray(d.T) for d in _DERIV]


class PolynomialTrajectory:
    """Piecewise polynomials in local time, one segment between consecutive ``breaks_s``.

    ``pos_coeffs``: shape (N, 3, k) with k <= 8, ascending powers of ``t - breaks_s[i]`` for north, east,
    down (m). ``yaw_coeffs``: shape (N, k) likewise for an unwrapped yaw (rad), or None for the constant
    ``yaw_rad``. The final held point is ``final_pos_ned_m`` (default: the last segment's end) with
    ``final_yaw_rad``; giving the exact end point keeps rounding out of the hold.
    """

    def __init__(
        self,
        breaks_s: np.ndarray | Sequence[float],
        pos_coeffs: np.ndarray | Sequence[Sequence[Sequence[float]]],
        yaw_coeffs: np.ndarray | Sequence[Sequence[float]] | None = None,
        *,
        yaw_rad: float = 0.0,
        final_pos_ned_m: Vec3 | None = None,
        final_yaw_rad: float | None = None,
    ) -> None:
        breaks = np.asarray(breaks_s, dtype=float)
        pc = np.asarray(pos_coeffs, dtype=float)
        n = len(breaks) - 1
        if n < 1 or not np.all(np.isfinite(breaks)) or np.any(np.diff(breaks) <= 0.0) or breaks[0] != 0.0:
            raise TrajectoryError("breaks_s", breaks_s, "need >= 2 finite, strictly increasing times from 0")
        if pc.ndim != 3 or pc.shape[0] != n or pc.shape[1] != 3 or not 1 <= pc.shape[2] <= MAX_DEGREE + 1:
            raise TrajectoryError("pos_coeffs.shape", pc.shape, f"need ({n}, 3, <= {MAX_DEGREE + 1})")
        full = np.zeros((n, 3, MAX_DEGREE + 1))
        full[:, :, : pc.shape[2]] = pc
        yfull = np.zeros((n, MAX_DEGREE + 1))
        if yaw_coeffs is None:
            yfull[:, 0] = check_finite("yaw_rad", yaw_rad)
        else:
            yc = np.asarray(yaw_coeffs, dtype=float)
            if yc.ndim != 2 or yc.shape[0] != n or not 1 <= yc.shape[1] <= MAX_DEGREE + 1:
                raise TrajectoryError("yaw_coeffs.shape", yc.shape, f"need ({n}, <= {MAX_DEGREE + 1})")
            yfull[:, : yc.shape[1]] = yc
        if not (np.all(np.isfinite(full)) and np.all(np.isfinite(yfull))):
            raise TrajectoryError("pos_coeffs", "non-finite", "coefficients must be finite")
        # rows: pos xyz, vel xyz, acc xyz, jerk xyz, snap xyz, yaw, yaw rate, yaw acc  -> (N, 18, 8)
        rows = [np.einsum("ij,nkj->nki", _DERIV[r], full) for r in range(5)]
        yrows = [np.einsum("ij,nj->ni", _DERIV[r], yfull)[:, None, :] for r in range(3)]
        mat = np.concatenate(rows + yrows, axis=1)
        self._mats: list[np.ndarray] = [np.ascontiguousarray(m) for m in mat]
        self._starts: list[float] = breaks[:-1].tolist()
        self._breaks: tuple[float, ...] = tuple(breaks.tolist())
        self._duration_s = float(breaks[-1])
        self._pos_coeffs = full
        self._yaw_coeffs = yfull
        self._start_point = self._evaluate(0, 0.0)
        end = self._evaluate(n - 1, self._duration_s - self._starts[-1])
        fpos = end.pos_ned_m if final_pos_ned_m is None else final_pos_ned_m
        fyaw = end.yaw_rad if final_yaw_rad is None else wrap_yaw(final_yaw_rad)
        self._final_point = TrajectoryPoint(pos_ned_m=fpos, yaw_rad=fyaw)
        self._last_t = math.nan
        self._last_point = self._start_point

    @property
    def duration_s(self) -> float:
        return self._duration_s

    @property
    def breaks_s(self) -> tuple[float, ...]:
        """Segment boundaries (s): 0, the time of each interior joint (waypoint), and ``duration_s``."""
        return self._breaks

    @property
    def segment_count(self) -> int:
        return len(self._starts)

    @property
    def pos_coeffs(self) -> np.ndarray:
        """A copy of the (N, 3, 8) position coefficients (ascending powers of local time)."""
        return self._pos_coeffs.copy()

    @property
    def yaw_coeffs(self) -> np.ndarray:
        """A copy of the (N, 8) unwrapped-yaw coefficients."""
        return self._yaw_coeffs.copy()

    def _evaluate(self, i: int, tau: float) -> TrajectoryPoint:
        t2 = tau * tau
        t3 = t2 * tau
        t4 = t2 * t2
        r = self._mats[i].dot(np.array((1.0, tau, t2, t3, t4, t4 * tau, t4 * t2, t4 * t3))).tolist()
        return TrajectoryPoint(
            (r[0], r[1], r[2]),
            (r[3], r[4], r[5]),
            (r[6], r[7], r[8]),
            (r[9], r[10], r[11]),
            (r[12], r[13], r[14]),
            wrap_yaw(r[15]),
            r[16],
            r[17],
        )

    def sample(self, t_s: float) -> TrajectoryPoint:
        if t_s == self._last_t:
            return self._last_point
        if t_s >= self._duration_s:
            return self._final_point
        if t_s <= 0.0:
            return self._start_point
        i = bisect_right(self._starts, t_s) - 1
        p = self._evaluate(i, t_s - self._starts[i])
        self._last_t = t_s
        self._last_point = p
        return p

    def limits(self) -> tuple[float, float]:
        """(max speed m/s, max acceleration norm m/s^2) over the whole trajectory, see :func:`poly_max_norms`."""
        v, a = poly_max_norms(np.asarray(self._breaks), self._pos_coeffs)
        return (v, a)


def poly_max_norms(breaks_s: np.ndarray, pos_coeffs: np.ndarray, grid: int = 33) -> tuple[float, float]:
    """Maximum speed and acceleration norm of piecewise polynomials (N, 3, 8) over all their segments
    (see :func:`segment_max_norms`)."""
    v, a = segment_max_norms(breaks_s, pos_coeffs, grid, overall=True)
    return (float(v.max()), float(a.max()))


def segment_max_norms(breaks_s: np.ndarray, pos_coeffs: np.ndarray, grid: int = 33,
                      overall: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Per segment, the maximum speed and acceleration norm of piecewise polynomials (N, 3, 8): two (N,) arrays.

    Evaluates a grid of ``grid`` points per segment; every grid point that is a discrete local maximum of the
    squared norm (segment ends included, compared with their one neighbour) brackets a true maximum between it
    and the neighbour its slope points to; bisection on the slope's sign narrows the bracket
    (:data:`MAX_BISECTIONS` halvings), then Newton steps on the slope inside it converge (:data:`NEWTON_STEPS`).
    The result is the true maximum to rounding unless two maxima lie within one grid step (a negligible bump).
    (Refining only interior grid points, as a first version did, misses a maximum between a segment's end and its
    neighbouring grid point by up to a few 1e-4 relative: ``through`` then exceeded its speed limit slightly.)
    ``overall``: only the overall maximum matters: discrete maxima below :data:`OVERALL_REFINE_FRACTION` of the
    largest squared grid value (a grid step hides far less) are not refined; those segments keep their grid
    maxima.
    """
    durations = np.diff(breaks_s)
    u = np.linspace(0.0, 1.0, grid)
    tau = durations[:, None] * u[None, :]  # (N, G)
    powers = np.empty((len(tau), MAX_DEGREE + 1, grid))
    powers[:, 0] = 1.0
    for k in range(1, MAX_DEGREE + 1):
        powers[:, k] = powers[:, k - 1] * tau
    derivs = [np.matmul(pos_coeffs, _DERIV_T[r]) for r in (1, 2, 3, 4)]  # (N, 3, 8) each
    grid_vals = np.matmul(np.concatenate(derivs, axis=1), powers)  # (N, 12, G): vel, acc, jerk, snap
    exps = np.arange(MAX_DEGREE + 1)
    results = []
    for q, (f, df, ddf) in enumerate(((derivs[0], derivs[1], derivs[2]), (derivs[1], derivs[2], derivs[3]))):
        fv = grid_vals[:, 3 * q : 3 * q + 3]
        sq = np.sum(fv * fv, axis=1)  # (N, G)
        best = sq.max(axis=1)
        peak = np.ones(sq.shape, dtype=bool)
        peak[:, 1:] &= sq[:, 1:] >= sq[:, :-1]
        peak[:, :-1] &= sq[:, :-1] >= sq[:, 1:]
        if overall:
            peak &= sq >= OVERALL_REFINE_FRACTION * sq.max()
        seg_idx, g_idx = np.nonzero(peak)
        slope = np.sum(fv * grid_vals[:, 3 * q + 3 : 3 * q + 6], axis=1)[seg_idx, g_idx]  # half d/dt of the square
        up = (slope > 0.0) & (g_idx < grid - 1)
        keep = up | ((slope < 0.0) & (g_idx > 0))
        seg_idx, g_idx, up = seg_idx[keep], g_idx[keep], up[keep]
        if len(seg_idx):
            t_g = tau[seg_idx, g_idx]
            lo = np.where(up, t_g, tau[seg_idx, np.maximum(g_idx - 1, 0)])
            hi = np.where(up, tau[seg_idx, np.minimum(g_idx + 1, grid - 1)], t_g)
            stacked = np.concatenate((f[seg_idx], df[seg_idx], ddf[seg_idx]), axis=1)  # (M, 9, 8)
            t = _refine_maxima(stacked, lo, hi, exps)
            a = np.matmul(f[seg_idx], (t[:, None] ** exps[None, :])[:, :, None])[:, :, 0]
            np.maximum.at(best, seg_idx, np.sum(a * a, axis=1))
        results.append(np.sqrt(best))
    return (results[0], results[1])


def _refine_maxima(stacked: np.ndarray, lo: np.ndarray, hi: np.ndarray, exps: np.ndarray) -> np.ndarray:
    """Where in each bracket ``[lo, hi]`` the squared norm of ``f`` peaks: bisection on the sign of its slope
    (:data:`MAX_BISECTIONS` halvings), then Newton steps on the slope kept inside the bracket (:data:`NEWTON_STEPS`).
    ``stacked`` (M, 9, 8): the coefficients of f, f' and f'' of each bracket's segment."""
    t = 0.5 * (lo + hi)
    for it in range(MAX_BISECTIONS + NEWTON_STEPS):
        vals = np.matmul(stacked, (t[:, None] ** exps[None, :])[:, :, None])[:, :, 0]  # (M, 9)
        a, b, c = vals[:, 0:3], vals[:, 3:6], vals[:, 6:9]
        g1 = np.sum(a * b, axis=1)
        rising = g1 > 0.0
        lo = np.where(rising, t, lo)
        hi = np.where(rising, hi, t)
        if it < MAX_BISECTIONS:
            t = 0.5 * (lo + hi)
        else:  # Newton on the slope, kept inside the bracket (halving it where not concave)
            g2 = np.sum(b * b + a * c, axis=1)
            newton = np.clip(t - g1 / np.where(g2 < 0.0, g2, -1.0), lo, hi)
            t = np.where(g2 < 0.0, newton, 0.5 * (lo + hi))
    return t


MAX_BISECTIONS = 2
"""Halvings of the bracket around each discrete maximum in :func:`segment_max_norms`, before Newton steps."""
NEWTON_STEPS = 4
"""Newton steps on the slope after the halvings (clamped to the bracket; quadratic convergence)."""
OVERALL_REFINE_FRACTION = 0.8
"""With ``overall``, only discrete maxima of the squared norm above this fraction of the largest are refined."""


def hold_point(pos_ned_m: Vec3, yaw_rad: float) -> TrajectoryPoint:
    """A setpoint at rest: position and yaw, every derivative zero."""
    return TrajectoryPoint(pos_ned_m=pos_ned_m, vel_ned_m_s=ZERO3, yaw_rad=wrap_yaw(yaw_rad))


YawSpec = float | Sequence[float] | str | None
"""How a generator through points sets yaw: None -> fixed at 0 (north); a float -> fixed at that yaw (rad);
a sequence -> one yaw per point (rad), interpolated along the shortest turn; ``"travel"`` -> per point, the
heading of the horizontal direction of travel (see :func:`travel_headings`)."""


def travel_headings(points: Sequence[Vec3], initial_yaw_rad: float = 0.0) -> list[float]:
    """Per-point yaw (rad) facing along the path: point ``i`` takes the heading of the segment leaving it, the last
    point that of the segment arriving. Segments with no horizontal extent (< 1 cm) keep the previous heading
    (``initial_yaw_rad`` if there is none yet)."""
    heads: list[float] = []
    prev = initial_yaw_rad
    for i in range(len(points) - 1):
        dn = points[i + 1][0] - points[i][0]
        de = points[i + 1][1] - points[i][1]
        if dn * dn + de * de >= 1e-4:
            prev = math.atan2(de, dn)
        heads.append(prev)
    heads.append(prev)
    # vertical first segments: take the first real heading so the vehicle does not turn twice
    first_real = next((i for i in range(len(points) - 1) if _horizontal(points[i], points[i + 1])), None)
    if first_real is not None:
        for i in range(first_real):
            heads[i] = heads[first_real]
    return heads


def _horizontal(a: Vec3, b: Vec3) -> bool:
    return (b[0] - a[0]) ** 2 + (b[1] - a[1]) ** 2 >= 1e-4


def resolve_yaws(field: str, yaws: YawSpec, points: Sequence[Vec3]) -> tuple[list[float] | None, float]:
    """(per-point unwrapped yaws or None, fixed yaw) from a :data:`YawSpec`."""
    if yaws is None:
        return None, 0.0
    if isinstance(yaws, str):
        if yaws != "travel":
            raise TrajectoryError(field, yaws, "must be None, a yaw in rad, one yaw per point, or 'travel'")
        return unwrap_yaws(field, travel_headings(points), len(points)), 0.0
    if isinstance(yaws, (int, float)):
        return None, wrap_yaw(check_finite(field, yaws))
    return unwrap_yaws(field, yaws, len(points)), 0.0
