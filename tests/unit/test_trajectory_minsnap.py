"""Minimum-snap trajectories: optimality, continuity to snap at the joints, waypoints, rest ends, limits, yaw."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.guidance.trajectory import MinSnapTrajectory, TrajectoryError, point_to_point, solve_min_snap
from autopilot.guidance.trajectory.base import _DERIV
from autopilot.model.frames import wrap_pi


def random_waypoints(rng: np.random.Generator, count: int) -> list[tuple[float, float, float]]:
    """A random walk with steps of 0.5-1.5 m."""
    pts = [np.zeros(3)]
    for _ in range(count - 1):
        d = rng.normal(size=3)
        pts.append(pts[-1] + d / np.linalg.norm(d) * rng.uniform(0.5, 1.5))
    return [(float(p[0]), float(p[1]), float(p[2])) for p in pts]


def poly_derivs(coeffs: np.ndarray, tau: float) -> np.ndarray:
    """(5, 3): position..snap of (3, 8) coefficients at local time tau."""
    powers = tau ** np.arange(8)
    return np.array([(_DERIV[r] @ coeffs.T).T @ powers for r in range(5)])


def dense_min_snap(durations: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Reference: min-snap by a dense KKT system on the coefficients (rest at both ends), (N, 8)."""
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
                c = fact[k] / fact[k - 4] * fact[j] / fact[j - 4]
                q[8 * i + k, 8 * i + j] = c * t ** (k + j - 7) / (k + j - 7)
        rows += [drow(i, 0, 0.0), drow(i, 0, t)]
        rhs += [values[i], values[i + 1]]
        if i + 1 < n:
            for order in (1, 2, 3):
                rows.append(drow(i, order, t) - drow(i + 1, order, 0.0))
                rhs.append(0.0)
    for order in (1, 2, 3):
        rows += [drow(0, order, 0.0), drow(n - 1, order, durations[-1])]
        rhs += [0.0, 0.0]
    a = np.array(rows)
    kkt = np.block([[2 * q, a.T], [a, np.zeros((len(rows), len(rows)))]])
    sol = np.linalg.solve(kkt, np.concatenate((np.zeros(8 * n), rhs)))
    return sol[: 8 * n].reshape(n, 8)


def test_banded_solution_equals_dense_kkt_optimum() -> None:
    # GIVEN 5 segments with uneven durations, WHEN solved by the banded joint-derivative formulation,
    # THEN the coefficients are those of the dense coefficient-space KKT optimum.
    rng = np.random.default_rng(3)
    durations = np.array([0.7, 1.9, 1.1, 0.4, 2.5])
    values = rng.uniform(-2.0, 2.0, size=(6, 2))
    banded = solve_min_snap(durations, values)
    for axis in range(2):
        reference = dense_min_snap(durations, values[:, axis])
        np.testing.assert_allclose(banded[:, axis, :], reference, rtol=1e-7, atol=1e-8)


@pytest.mark.parametrize("count", [2, 3, 5, 20, 50])
def test_continuous_to_snap_at_every_joint(count: int) -> None:
    rng = np.random.default_rng(count)
    traj = MinSnapTrajectory.through(random_waypoints(rng, count), 2.0, 3.0)
    coeffs = traj.pos_coeffs
    breaks = traj.breaks_s
    scale = np.max(np.abs([poly_derivs(coeffs[i], 0.0) for i in range(len(coeffs))]), axis=(0, 2))  # per order
    for i in range(len(coeffs) - 1):
        left = poly_derivs(coeffs[i], breaks[i + 1] - breaks[i])
        right = poly_derivs(coeffs[i + 1], 0.0)
        for order in range(5):
            err = np.max(np.abs(left[order] - right[order]))
            assert err <= 1e-6 * max(scale[order], 1.0), f"joint {i + 1} derivative {order}: {err}"


@pytest.mark.parametrize("count", [2, 5, 20])
def test_passes_through_waypoints_and_starts_and_ends_at_rest(count: int) -> None:
    rng = np.random.default_rng(100 + count)
    pts = random_waypoints(rng, count)
    traj = MinSnapTrajectory.through(pts, 1.5, 2.0)
    assert len(traj.breaks_s) == count
    for t, p in zip(traj.breaks_s, pts, strict=True):
        assert math.dist(traj.sample(t).pos_ned_m, p) < 1e-9
    start = traj.sample(0.0)
    end_coeffs = traj.pos_coeffs[-1]
    end = poly_derivs(end_coeffs, traj.breaks_s[-1] - traj.breaks_s[-2])
    for vec in (start.vel_ned_m_s, start.acc_ned_m_s2, start.jerk_ned_m_s3):
        assert max(abs(c) for c in vec) < 1e-9
    assert np.max(np.abs(end[1:4])) < 1e-7
    assert traj.sample(traj.duration_s).pos_ned_m == pts[-1]


@pytest.mark.parametrize(("v_max", "a_max"), [(2.0, 3.0), (0.5, 5.0), (5.0, 0.5), (1.0, 1.0)])
def test_limits_respected_when_sampled_densely_and_one_is_binding(v_max: float, a_max: float) -> None:
    rng = np.random.default_rng(11)
    traj = MinSnapTrajectory.through(random_waypoints(rng, 12), v_max, a_max)
    samples = [traj.sample(float(t)) for t in np.linspace(0.0, traj.duration_s, 10001)]
    speeds = [math.hypot(*p.vel_ned_m_s) for p in samples]
    accs = [math.hypot(*p.acc_ned_m_s2) for p in samples]
    assert max(speeds) <= v_max * (1 + 1e-6)
    assert max(accs) <= a_max * (1 + 1e-6)
    # time-optimal under uniform scaling: the binding limit is reached
    assert max(max(speeds) / v_max, max(accs) / a_max) > 0.999


def test_start_velocity_is_honoured_within_limits() -> None:
    rng = np.random.default_rng(5)
    pts = random_waypoints(rng, 6)
    v0 = (0.8, -0.4, 0.1)
    traj = MinSnapTrajectory.through(pts, 1.5, 2.0, start_vel_ned_m_s=v0)
    assert traj.sample(0.0).vel_ned_m_s == pytest.approx(v0, abs=1e-9)
    assert traj.sample(0.0).acc_ned_m_s2 == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    samples = [traj.sample(float(t)) for t in np.linspace(0.0, traj.duration_s, 10001)]
    assert max(math.hypot(*p.vel_ned_m_s) for p in samples) <= 1.5 * (1 + 1e-6)
    assert max(math.hypot(*p.acc_ned_m_s2) for p in samples) <= 2.0 * (1 + 1e-6)
    # the knots are the waypoints (with a braking point inserted first if braking was quicker)
    assert [p for p in traj.points if p != traj.braking_point] == pts
    for t, p in zip(traj.breaks_s, traj.points, strict=True):
        assert math.dist(traj.sample(t).pos_ned_m, p) < 1e-9


def test_start_velocity_away_from_the_path_brakes_first() -> None:
    # GIVEN a vehicle flying south at 0.9 m/s, WHEN asked to go north, THEN it brakes along its velocity to rest
    # (a straight quintic-smoothstep stop at the acceleration limit), then flies the waypoints from there.
    pts = [(0.0, 0.0, 0.0), (3.0, 0.0, 0.0), (3.0, 3.0, 0.0)]
    traj = MinSnapTrajectory.through(pts, 1.0, 1.0, start_vel_ned_m_s=(-0.9, 0.0, 0.0))
    assert traj.braking_point is not None
    t_brake = 1.875 * 0.9 / 1.0
    assert traj.breaks_s[1] == pytest.approx(t_brake)
    assert traj.braking_point == pytest.approx((-0.9 * t_brake / 2, 0.0, 0.0))
    assert traj.points == (pts[0], traj.braking_point, pts[1], pts[2])
    stop = traj.sample(t_brake)
    assert stop.vel_ned_m_s == pytest.approx((0, 0, 0), abs=1e-9)
    assert stop.acc_ned_m_s2 == pytest.approx((0, 0, 0), abs=1e-9)
    assert traj.sample(0.0).vel_ned_m_s == pytest.approx((-0.9, 0.0, 0.0))
    for t, p in zip(traj.breaks_s[2:], pts[1:], strict=True):
        assert math.dist(traj.sample(t).pos_ned_m, p) < 1e-9
    samples = [traj.sample(float(t)) for t in np.linspace(0.0, traj.duration_s, 10001)]
    assert max(math.hypot(*p.vel_ned_m_s) for p in samples) <= 1.0 * (1 + 1e-6)
    assert max(math.hypot(*p.acc_ned_m_s2) for p in samples) <= 1.0 * (1 + 1e-6)
    # flying the same way as the path needs no braking
    along = MinSnapTrajectory.through(pts, 1.0, 1.0, start_vel_ned_m_s=(0.9, 0.0, 0.0))
    assert along.braking_point is None
    assert along.duration_s < traj.duration_s


def test_start_velocity_above_the_speed_limit_is_rejected() -> None:
    with pytest.raises(TrajectoryError) as err:
        MinSnapTrajectory.through([(0, 0, 0), (1, 0, 0)], 1.0, 1.0, start_vel_ned_m_s=(2.0, 0.0, 0.0))
    assert err.value.field == "start_vel_ned_m_s"


def test_with_durations_keeps_the_given_times() -> None:
    pts = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, -1.0)]
    traj = MinSnapTrajectory.with_durations(pts, [2.0, 3.0])
    assert traj.breaks_s == pytest.approx((0.0, 2.0, 5.0))
    assert math.dist(traj.sample(2.0).pos_ned_m, pts[1]) < 1e-9


def test_time_scaling_does_not_change_the_path() -> None:
    # the optimum for scaled times is the time-scaled optimum: the same points at proportional times
    pts = [(0.0, 0.0, 0.0), (1.0, 0.3, -0.5), (2.0, -0.2, -1.0), (2.5, 1.0, -1.0)]
    fast = MinSnapTrajectory.with_durations(pts, [1.0, 2.0, 1.5])
    slow = MinSnapTrajectory.with_durations(pts, [2.0, 4.0, 3.0])
    for u in np.linspace(0.0, 1.0, 17):
        a = fast.sample(float(u) * fast.duration_s)
        b = slow.sample(float(u) * slow.duration_s)
        assert a.pos_ned_m == pytest.approx(b.pos_ned_m, abs=1e-9)
        assert a.vel_ned_m_s == pytest.approx(tuple(2 * v for v in b.vel_ned_m_s), abs=1e-9)


def test_per_waypoint_yaw_takes_the_shortest_turn() -> None:
    # from 3.0 rad to -3.0 rad the short way is through +-pi (0.28 rad), not through 0 (6 rad)
    pts = [(0.0, 0.0, 0.0), (2.0, 0.0, 0.0), (2.0, 2.0, 0.0)]
    traj = MinSnapTrajectory.through(pts, 1.0, 1.0, yaws=[3.0, -3.0, -3.0 + 2 * math.pi])
    for t, y in zip(traj.breaks_s, (3.0, -3.0, -3.0), strict=True):
        assert wrap_pi(traj.sample(t).yaw_rad - y) == pytest.approx(0.0, abs=1e-9)
    ts = np.linspace(0.0, traj.duration_s, 2001)
    assert min(abs(traj.sample(float(t)).yaw_rad) for t in ts) > 2.9
    assert traj.sample(0.0).yaw_rate_rad_s == pytest.approx(0.0, abs=1e-9)
    assert traj.sample(traj.duration_s).yaw_rad == pytest.approx(-3.0)


def test_fixed_and_travel_yaw() -> None:
    pts = [(0.0, 0.0, 0.0), (0.0, 0.0, -2.0), (0.0, 3.0, -2.0), (-3.0, 3.0, -2.0)]
    fixed = MinSnapTrajectory.through(pts, 1.0, 1.0, yaws=0.7)
    assert {fixed.sample(t).yaw_rad for t in np.linspace(0.0, fixed.duration_s, 50)} == {0.7}
    travel = MinSnapTrajectory.through(pts, 1.0, 1.0, yaws="travel")
    # vertical first leg: face east (the first horizontal leg) from the start; then west at the end
    assert travel.sample(0.0).yaw_rad == pytest.approx(math.pi / 2)
    assert abs(wrap_pi(travel.sample(travel.duration_s).yaw_rad - math.pi)) < 1e-9


def test_point_to_point_is_a_straight_line_at_rest_at_both_ends() -> None:
    a, b = (1.0, 2.0, -1.0), (4.0, -2.0, -3.0)
    traj = point_to_point(a, b, 2.0, 1.0)
    direction = np.subtract(b, a) / math.dist(a, b)
    for t in np.linspace(0.0, traj.duration_s, 101):
        p = traj.sample(float(t))
        off = np.subtract(p.pos_ned_m, a)
        assert np.linalg.norm(off - direction * (off @ direction)) < 1e-9
    assert traj.sample(0.0).vel_ned_m_s == pytest.approx((0, 0, 0), abs=1e-12)
    v, acc = traj.limits()
    assert v <= 2.0 * (1 + 1e-9) and acc <= 1.0 * (1 + 1e-9)
    assert max(v / 2.0, acc / 1.0) > 0.999


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"waypoints": [(0, 0, 0)]}, "len(waypoints)"),
        ({"waypoints": [(0, 0, 0), (1, float("nan"), 0)]}, "waypoints[1]"),
        ({"waypoints": [(0, 0, 0), (1, 0)]}, "waypoints[1]"),
        ({"waypoints": [(0, 0, 0), (1, 0, 0), (1, 0, 0)]}, "waypoints[2]"),
        ({"max_speed_m_s": 0.0}, "max_speed_m_s"),
        ({"max_speed_m_s": float("inf")}, "max_speed_m_s"),
        ({"max_acc_m_s2": -1.0}, "max_acc_m_s2"),
        ({"yaws": [0.0, 1.0]}, "len(yaws)"),
        ({"yaws": [0.0, float("nan"), 1.0]}, "yaws[1]"),
        ({"yaws": "north"}, "yaws"),
    ],
)
def test_invalid_input_names_the_field(kwargs: dict, field: str) -> None:
    args = {"waypoints": [(0, 0, 0), (1, 0, 0), (1, 1, 0)], "max_speed_m_s": 1.0, "max_acc_m_s2": 1.0}
    args.update(kwargs)
    with pytest.raises(TrajectoryError) as err:
        MinSnapTrajectory.through(**args)
    assert err.value.field == field
    assert isinstance(err.value, ValueError)
    assert field in str(err.value)


@pytest.mark.parametrize(
    ("pts", "v_max", "a_max"),
    [
        # a speed maximum just after a joint (the old limit search gave 2.0000224 m/s when sampled)
        ([(0.0, 0.0, 0.0), (-0.6039223165350696, 0.8761665644516173, 0.4696297544484112),
          (-1.1774115785873123, -0.0378709949911914, 1.1283347045472996),
          (-0.5289010223226434, 1.0590782867553252, 1.5804453404401733),
          (-0.948676921737704, 1.9227794894271173, 2.6444883601939857),
          (-0.7239447672129754, 1.4077842574925792, 2.120376634726412),
          (-0.8763617606450878, 1.9084689231230216, 1.4971672655490067)], 2.0, 3.0),
        # an acceleration maximum between a joint and the next grid point (was 2.0041 m/s^2)
        ([(0.0, 0.0, 0.0), (0.7940484024174141, 0.11345183866259072, 0.8275654494446695),
          (-0.08194257207859601, 0.8534252974155887, 0.27770060561367493)], 2.0, 2.0),
    ],
)
def test_limits_hold_near_joints_when_sampled_densely(pts: list[tuple[float, float, float]], v_max: float,
                                                      a_max: float) -> None:
    # GIVEN waypoints whose extreme speed or acceleration lies within one search-grid step of a joint,
    # THEN the limits hold to rounding everywhere (every segment sampled at 4001 points), and one is binding.
    traj = MinSnapTrajectory.through(pts, v_max, a_max)
    tau = np.diff(traj.breaks_s)[:, None] * np.linspace(0.0, 1.0, 4001)[None, :]
    powers = tau[:, None, :] ** np.arange(8)[None, :, None]
    speed = np.linalg.norm(np.matmul(traj.pos_coeffs @ _DERIV[1].T, powers), axis=1).max()
    acc = np.linalg.norm(np.matmul(traj.pos_coeffs @ _DERIV[2].T, powers), axis=1).max()
    assert speed <= v_max * (1 + 1e-9) and acc <= a_max * (1 + 1e-9)
    assert max(speed / v_max, acc / a_max) > 1 - 1e-6
