"""Corner-aware minimum snap (autopilot.guidance.trajectory.corners): the path keeps within its bound of the polyline
through
the waypoints at every speed, within the limits, continuous to snap except at stops, and faster than the plain
min-snap on the missions people fly (squares, a survey, a figure-eight); the constrained banded solver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.guidance.trajectory import MinSnapTrajectory, TrajectoryError, plan_through
from autopilot.guidance.trajectory.base import _DERIV
from autopilot.guidance.trajectory.snap import solve_min_snap_constrained
from autopilot.model.frames import wrap_pi

Pt = tuple[float, float, float]


def square(side: float) -> list[Pt]:
    return [(0.0, 0.0, -3.0), (side, 0.0, -3.0), (side, side, -3.0), (0.0, side, -3.0), (0.0, 0.0, -3.0)]


def lawnmower() -> list[Pt]:
    pts: list[Pt] = []
    for k in range(6):
        lane = [(0.0, 5.0 * k, -10.0), (30.0, 5.0 * k, -10.0)]
        pts += lane if k % 2 == 0 else lane[::-1]
    return pts


def figure_eight() -> list[Pt]:
    return [(10.0 * math.sin(s), 10.0 * math.sin(s) * math.cos(s), -5.0)
            for s in (2.0 * math.pi * k / 24 for k in range(25))]


PATHS = {"square5": square(5.0), "square20": square(20.0), "lawnmower": lawnmower(), "figure8": figure_eight()}


def dense(traj: MinSnapTrajectory, order: int, per_segment: int = 400) -> np.ndarray:
    """(S, 3) samples of derivative ``order`` over every segment (ends included), from the coefficients."""
    coeffs = traj.pos_coeffs @ _DERIV[order].T
    tau = np.diff(traj.breaks_s)[:, None] * np.linspace(0.0, 1.0, per_segment)[None, :]
    out = np.matmul(coeffs, tau[:, None, :] ** np.arange(8)[None, :, None])  # (N, 3, S)
    return np.asarray(out.transpose(0, 2, 1).reshape(-1, 3))


def polyline_distance(p: np.ndarray, pts: list[Pt]) -> np.ndarray:
    best = np.full(len(p), np.inf)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        a_, d = np.asarray(a), np.subtract(b, a)
        w = np.clip((p - a_) @ d / (d @ d), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - a_ - w[:, None] * d, axis=1))
    return best


def max_norm(traj: MinSnapTrajectory, order: int) -> float:
    return float(np.linalg.norm(dense(traj, order), axis=1).max())


@pytest.mark.parametrize("speed", [2.0, 5.0])
@pytest.mark.parametrize("name", sorted(PATHS))
def test_deviation_stays_within_the_bound_within_the_limits_and_faster(name: str, speed: float) -> None:
    # GIVEN a mission path, WHEN planned with a 0.5 m bound at 2 m/s^2, THEN the path keeps within 0.5 m of the
    # polyline (the plain min-snap swings 2.5-9.8 m wide on the squares and the survey), the limits hold with one
    # binding, every waypoint is passed at its time; at 2 m/s it is quicker than the plain min-snap (whose
    # rest-to-rest time allocation is slow), at 5 m/s at most 10 % slower (the plain one cuts the corners wide).
    pts = PATHS[name]
    traj = MinSnapTrajectory.through(pts, speed, 2.0, max_deviation_m=0.5)
    plain = MinSnapTrajectory.through(pts, speed, 2.0)
    deviation = float(polyline_distance(dense(traj, 0), pts).max())
    assert deviation <= 0.5
    assert traj.deviation_m == pytest.approx(deviation, abs=0.01)
    if name != "figure8":
        assert float(polyline_distance(dense(plain, 0), pts).max()) > 2.0  # what the bound is for
    v, a = max_norm(traj, 1), max_norm(traj, 2)
    assert v <= speed * (1 + 1e-6) and a <= 2.0 * (1 + 1e-6)
    assert max(v / speed, a / 2.0) > 0.999
    assert len(traj.waypoint_times_s) == len(pts)
    for t, p in zip(traj.waypoint_times_s, pts, strict=True):
        assert math.dist(traj.sample(t).pos_ned_m, p) < 1e-6
    assert traj.duration_s <= (0.9 if speed == 2.0 else 1.1) * plain.duration_s


def test_a_tighter_bound_keeps_closer_and_a_looser_one_is_quicker() -> None:
    pts = PATHS["square20"]
    durations = []
    for bound in (0.1, 0.25, 0.5, 1.0, 2.0):
        traj = MinSnapTrajectory.through(pts, 5.0, 2.0, max_deviation_m=bound)
        assert float(polyline_distance(dense(traj, 0), pts).max()) <= bound
        durations.append(traj.duration_s)
    assert durations[-1] < 0.95 * durations[0]


def test_continuous_to_snap_except_at_stops_where_the_vehicle_is_at_rest() -> None:
    # GIVEN gentle turns, 90-degree corners and a reversal (180 degrees: a stop), THEN position through snap are
    # continuous at every knot but the stop; there velocity, acceleration and jerk are zero on both sides.
    pts = [(0.0, 0.0, 0.0), (10.0, 0.0, 0.0), (20.0, 2.0, 0.0), (20.0, 12.0, -1.0), (10.0, 12.0, -1.0),
           (25.0, 12.0, -1.0), (25.0, 20.0, -1.0)]
    traj = MinSnapTrajectory.through(pts, 3.0, 2.0, max_deviation_m=0.3)
    assert traj.stops == (False, False, False, False, True, False, False)
    stop_t = traj.waypoint_times_s[4]
    coeffs = traj.pos_coeffs
    breaks = traj.breaks_s
    scale = [max(1.0, float(np.abs(coeffs @ _DERIV[r].T).max())) for r in range(5)]
    for i in range(len(coeffs) - 1):
        tau = breaks[i + 1] - breaks[i]
        left = [coeffs[i] @ _DERIV[r].T @ tau ** np.arange(8) for r in range(5)]
        right = [coeffs[i + 1] @ _DERIV[r].T @ (0.0 ** np.arange(8)) for r in range(5)]
        at_stop = abs(breaks[i + 1] - stop_t) < 1e-9
        for r in range(5 if not at_stop else 4):
            assert np.max(np.abs(left[r] - right[r])) <= 1e-6 * scale[r], f"knot {i + 1} derivative {r}"
        if at_stop:
            for r in (1, 2, 3):
                assert np.max(np.abs(left[r])) < 1e-9 and np.max(np.abs(right[r])) < 1e-9
    assert float(polyline_distance(dense(traj, 0), pts).max()) <= 0.3


def test_corner_speed_falls_with_the_turn_angle_and_gentle_turns_keep_the_speed() -> None:
    # long lines (40 m) between turns of 10, 45, 90 and 135 degrees at 5 m/s, 2 m/s^2, bound 0.5 m
    pts: list[Pt] = [(0.0, 0.0, 0.0)]
    heading = 0.0
    for turn in (0.0, 10.0, 45.0, 90.0, 135.0):
        heading += math.radians(turn)
        last = pts[-1]
        pts.append((last[0] + 40.0 * math.cos(heading), last[1] + 40.0 * math.sin(heading), 0.0))
    traj = MinSnapTrajectory.through(pts, 5.0, 2.0, max_deviation_m=0.5)
    speeds = [math.hypot(*traj.sample(t).vel_ned_m_s) for t in traj.waypoint_times_s[1:-1]]
    assert speeds[0] > 0.95 * 5.0  # 10 degrees: hardly slower
    assert speeds[0] > speeds[1] > speeds[2] > speeds[3] > 0.3
    assert not any(traj.stops)
    assert float(polyline_distance(dense(traj, 0), pts).max()) <= 0.5


def test_sharp_turns_stop_at_the_stop_angle() -> None:
    pts = [(0.0, 0.0, 0.0), (10.0, 0.0, 0.0), (10.0 - 10.0 * math.cos(math.radians(20.0)),
                                                10.0 * math.sin(math.radians(20.0)), 0.0)]  # a 160-degree turn
    stopped = MinSnapTrajectory.through(pts, 2.0, 2.0, max_deviation_m=0.5)
    assert stopped.stops == (False, True, False)
    assert stopped.sample(stopped.waypoint_times_s[1]).vel_ned_m_s == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    flown = MinSnapTrajectory.through(pts, 2.0, 2.0, max_deviation_m=0.5, stop_turn_rad=math.pi)
    assert flown.stops == (False, False, False)
    assert math.hypot(*flown.sample(flown.waypoint_times_s[1]).vel_ned_m_s) > 0.1
    assert float(polyline_distance(dense(flown, 0), pts).max()) <= 0.5


def test_start_velocity_along_the_path_and_away_from_it() -> None:
    pts = [(0.0, 0.0, -2.0), (15.0, 0.0, -2.0), (15.0, 15.0, -2.0)]
    along = MinSnapTrajectory.through(pts, 3.0, 2.0, start_vel_ned_m_s=(2.0, 0.0, 0.0), max_deviation_m=0.5)
    assert along.braking_point is None
    assert along.sample(0.0).vel_ned_m_s == pytest.approx((2.0, 0.0, 0.0), abs=1e-9)
    assert float(polyline_distance(dense(along, 0), pts).max()) <= 0.5
    away = MinSnapTrajectory.through(pts, 3.0, 2.0, start_vel_ned_m_s=(-2.0, 0.0, 0.0), max_deviation_m=0.5)
    assert away.braking_point is not None and away.braking_point[0] < 0.0
    assert away.sample(0.0).vel_ned_m_s == pytest.approx((-2.0, 0.0, 0.0), abs=1e-9)
    assert away.duration_s > along.duration_s
    for traj in (along, away):
        assert max_norm(traj, 1) <= 3.0 * (1 + 1e-6) and max_norm(traj, 2) <= 2.0 * (1 + 1e-6)
        for t, p in zip(traj.waypoint_times_s, pts, strict=True):
            assert math.dist(traj.sample(t).pos_ned_m, p) < 1e-6


def test_per_waypoint_yaw_is_reached_at_each_waypoint() -> None:
    pts = PATHS["square20"]
    yaws = [0.0, 1.5, 3.0, -1.5, 0.0]
    traj = MinSnapTrajectory.through(pts, 5.0, 2.0, yaws=yaws, max_deviation_m=0.5)
    for t, y in zip(traj.waypoint_times_s, yaws, strict=True):
        assert wrap_pi(traj.sample(t).yaw_rad - y) == pytest.approx(0.0, abs=1e-9)
    assert traj.sample(0.0).yaw_rate_rad_s == pytest.approx(0.0, abs=1e-9)
    travel = MinSnapTrajectory.through(pts, 5.0, 2.0, yaws="travel", max_deviation_m=0.5)
    assert travel.sample(travel.waypoint_times_s[1] - 1e-3).yaw_rad == pytest.approx(math.pi / 2, abs=0.2)


def test_plan_through_passes_the_bound_to_minsnap_only() -> None:
    pts = PATHS["square5"]
    bounded = plan_through(pts, 2.0, 2.0, "minsnap", max_deviation_m=0.5)
    assert isinstance(bounded, MinSnapTrajectory) and bounded.deviation_m is not None
    plain = plan_through(pts, 2.0, 2.0, "minsnap")
    assert isinstance(plain, MinSnapTrajectory) and plain.deviation_m is None and plain.stops == ()
    paper = plan_through(pts, 2.0, 2.0, "paper", max_deviation_m=0.5)
    assert not isinstance(paper, MinSnapTrajectory)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"max_deviation_m": 0.0}, "max_deviation_m"),
        ({"max_deviation_m": float("nan")}, "max_deviation_m"),
        ({"max_deviation_m": 0.5, "stop_turn_rad": 0.0}, "stop_turn_rad"),
        ({"max_deviation_m": 0.5, "stop_turn_rad": 4.0}, "stop_turn_rad"),
    ],
)
def test_invalid_bound_names_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(TrajectoryError) as err:
        MinSnapTrajectory.through([(0, 0, 0), (1, 0, 0), (1, 1, 0)], 1.0, 1.0, **kwargs)
    assert err.value.field == field


def dense_constrained(durations: np.ndarray, knots: np.ndarray, known: np.ndarray) -> np.ndarray:
    """Reference: min-snap on the coefficients by a dense KKT system with the known knot values as equality
    constraints and continuity of position..jerk at the joints, one channel, (N, 8)."""
    n = len(durations)
    fact = [math.factorial(k) for k in range(8)]
    q = np.zeros((8 * n, 8 * n))
    rows: list[np.ndarray] = []
    rhs: list[float] = []

    def drow(seg: int, order: int, tau: float) -> np.ndarray:
        r = np.zeros(8 * n)
        for k in range(order, 8):
            r[8 * seg + k] = fact[k] / fact[k - order] * tau ** (k - order)
        return r

    for i, t in enumerate(durations):
        for k in range(4, 8):
            for j in range(4, 8):
                q[8 * i + k, 8 * i + j] = fact[k] / fact[k - 4] * fact[j] / fact[j - 4] * t ** (k + j - 7) / (k + j - 7)
        if i + 1 < n:
            for order in range(4):
                rows.append(drow(i, order, t) - drow(i + 1, order, 0.0))
                rhs.append(0.0)
    for k in range(n + 1):
        for order in range(4):
            if known[k, order]:
                rows.append(drow(k, order, 0.0) if k < n else drow(n - 1, order, durations[-1]))
                rhs.append(knots[k, order])
    a = np.array(rows)
    kkt = np.block([[2 * q, a.T], [a, np.zeros((len(rows), len(rows)))]])
    sol = np.linalg.solve(kkt, np.concatenate((np.zeros(8 * n), rhs)))
    return sol[: 8 * n].reshape(n, 8)


def test_constrained_banded_solve_equals_the_dense_kkt_optimum() -> None:
    # GIVEN 6 segments, positions fixed at some knots only, a velocity and an acceleration fixed inside,
    # WHEN solved by the banded knot-value formulation, THEN it is the dense coefficient-space optimum.
    rng = np.random.default_rng(8)
    durations = np.array([0.7, 1.9, 1.1, 0.4, 2.5, 0.9])
    knots = rng.uniform(-2.0, 2.0, size=(7, 4, 2))
    known = np.zeros((7, 4), dtype=bool)
    known[0] = known[-1] = True
    known[[1, 2, 4, 5], 0] = True  # knot 3: position free
    known[2, 1] = True
    known[4, 1:3] = True
    banded = solve_min_snap_constrained(durations, knots, known)
    for axis in range(2):
        reference = dense_constrained(durations, knots[:, :, axis], known)
        np.testing.assert_allclose(banded[:, axis, :], reference, rtol=1e-7, atol=1e-7)
