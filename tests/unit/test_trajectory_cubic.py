"""The paper's cubic between two points and its generator through a set of points (section VII)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.guidance.trajectory import CubicTrajectory, PaperWaypointTrajectory, TrajectoryError, cubic_duration_s

POINTS = [(0.0, 0.0, 0.0), (2.0, 0.0, -1.0), (2.0, 3.0, -1.0), (0.5, 3.0, -2.0), (0.5, 2.8, -2.0)]


def dense_limits(traj: CubicTrajectory | PaperWaypointTrajectory, count: int = 10001) -> tuple[float, float]:
    ts = np.linspace(0.0, traj.duration_s, count)
    pts = [traj.sample(float(t)) for t in ts[:-1]]
    return max(math.hypot(*p.vel_ned_m_s) for p in pts), max(math.hypot(*p.acc_ned_m_s2) for p in pts)


def test_cubic_coefficients_endpoints_and_derivatives() -> None:
    # p(t) = a0 + a1 t + a2 t^2 + a3 t^3 with a0 = p0, a1 = 0, a2 = 3 d / T^2, a3 = -2 d / T^3
    p0, p1, t_end = (1.0, -2.0, -0.5), (3.0, 2.0, -4.5), 4.0
    traj = CubicTrajectory(p0, p1, t_end)
    c = traj.pos_coeffs
    for k in range(3):
        d = p1[k] - p0[k]
        assert c[0, k, :4] == pytest.approx([p0[k], 0.0, 3 * d / t_end**2, -2 * d / t_end**3])
        assert not np.any(c[0, k, 4:])
    start, mid = traj.sample(0.0), traj.sample(t_end / 2)
    assert start.pos_ned_m == p0 and start.vel_ned_m_s == (0.0, 0.0, 0.0)
    assert math.dist(traj.sample(t_end - 1e-12).pos_ned_m, p1) < 1e-9
    length = math.dist(p0, p1)
    # speed peaks at mid-time (1.5 L / T), acceleration at the ends (6 L / T^2); the jerk is constant, snap zero
    assert math.hypot(*mid.vel_ned_m_s) == pytest.approx(1.5 * length / t_end)
    assert math.hypot(*start.acc_ned_m_s2) == pytest.approx(6 * length / t_end**2)
    assert mid.acc_ned_m_s2 == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert traj.sample(0.3).jerk_ned_m_s3 == pytest.approx(traj.sample(3.1).jerk_ned_m_s3)
    assert traj.sample(1.0).snap_ned_m_s4 == (0.0, 0.0, 0.0)


@pytest.mark.parametrize(("v_max", "a_max", "binding"), [(1.0, 10.0, "speed"), (10.0, 1.0, "acc")])
def test_cubic_from_limits_reaches_the_binding_limit(v_max: float, a_max: float, binding: str) -> None:
    traj = CubicTrajectory.from_limits((0.0, 0.0, 0.0), (3.0, 4.0, 0.0), v_max, a_max)
    assert traj.duration_s == pytest.approx(cubic_duration_s(5.0, v_max, a_max))
    v, a = dense_limits(traj)
    assert v <= v_max * (1 + 1e-6) and a <= a_max * (1 + 1e-6)
    assert (v / v_max if binding == "speed" else a / a_max) == pytest.approx(1.0, rel=1e-6)


def test_cubic_yaw_turns_the_short_way() -> None:
    traj = CubicTrajectory((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 2.0, yaw_rad=3.0, end_yaw_rad=-3.0)
    mid = traj.sample(1.0)
    assert abs(mid.yaw_rad) > 3.0  # through pi, not through 0
    assert mid.yaw_rate_rad_s > 0.0
    assert traj.sample(2.0).yaw_rad == pytest.approx(-3.0)


def test_cubic_invalid_input() -> None:
    with pytest.raises(TrajectoryError) as err:
        CubicTrajectory((0, 0, 0), (1, 0, 0), 0.0)
    assert err.value.field == "duration_s"
    with pytest.raises(TrajectoryError) as err:
        CubicTrajectory.from_limits((0, 0, 0), (0, 0, 0), 1.0, 1.0)
    assert err.value.field == "end_ned_m"
    with pytest.raises(TrajectoryError) as err:
        CubicTrajectory.from_limits((0, 0, 0), (1, 0, 0), 1.0, math.nan)
    assert err.value.field == "max_acc_m_s2"


def test_paper_generator_stops_at_each_point() -> None:
    traj = PaperWaypointTrajectory(POINTS, 1.5, 2.0)
    assert len(traj.breaks_s) == len(POINTS)
    for t, p in zip(traj.breaks_s, POINTS, strict=True):
        reached = traj.sample(t)
        assert math.dist(reached.pos_ned_m, p) < 1e-9
        assert math.hypot(*reached.vel_ned_m_s) < 1e-9
    # each leg is the shortest cubic within the limits, along the straight line between its points
    for i in range(len(POINTS) - 1):
        leg = traj.breaks_s[i + 1] - traj.breaks_s[i]
        assert leg == pytest.approx(cubic_duration_s(math.dist(POINTS[i], POINTS[i + 1]), 1.5, 2.0))
        t_mid = 0.5 * (traj.breaks_s[i] + traj.breaks_s[i + 1])
        mid = np.array(traj.sample(t_mid).pos_ned_m)
        assert mid == pytest.approx(0.5 * (np.array(POINTS[i]) + np.array(POINTS[i + 1])))


@pytest.mark.parametrize("continuity", ["stop", "smooth"])
def test_paper_generator_respects_the_limits(continuity: str) -> None:
    traj = PaperWaypointTrajectory(POINTS, 1.2, 1.5, continuity=continuity)  # type: ignore[arg-type]
    v, a = dense_limits(traj)
    assert v <= 1.2 * (1 + 1e-6)
    assert a <= 1.5 * (1 + 1e-6)
    assert max(v / 1.2, a / 1.5) > 0.999


def test_smooth_variant_passes_through_without_stopping() -> None:
    stop = PaperWaypointTrajectory(POINTS, 1.5, 2.0)
    smooth = PaperWaypointTrajectory(POINTS, 1.5, 2.0, continuity="smooth")
    c = smooth.pos_coeffs
    b = smooth.breaks_s
    for i in range(len(POINTS) - 2):
        tau = b[i + 1] - b[i]
        left_v = sum(k * c[i, :, k] * tau ** (k - 1) for k in range(1, 4))
        left_a = sum(k * (k - 1) * c[i, :, k] * tau ** (k - 2) for k in range(2, 4))
        assert left_v == pytest.approx(c[i + 1, :, 1], abs=1e-9)  # C1
        assert left_a == pytest.approx(2 * c[i + 1, :, 2], abs=1e-9)  # C2
        assert math.dist(smooth.sample(b[i + 1]).pos_ned_m, POINTS[i + 1]) < 1e-9
    assert max(math.hypot(*smooth.sample(t).vel_ned_m_s) for t in b[1:-1]) > 0.1
    assert smooth.sample(0.0).vel_ned_m_s == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert smooth.duration_s < stop.duration_s


def test_paper_generator_per_point_yaw() -> None:
    yaws = [0.0, 1.5, 3.0, -3.0, 0.0]
    traj = PaperWaypointTrajectory(POINTS, 1.5, 2.0, yaws=yaws)
    for t, y in zip(traj.breaks_s, yaws, strict=True):
        assert math.cos(traj.sample(t).yaw_rad - y) == pytest.approx(1.0)
        assert traj.sample(t).yaw_rate_rad_s == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("points", "v", "a", "continuity", "field"),
    [
        ([(0, 0, 0)], 1.0, 1.0, "stop", "len(points)"),
        ([(0, 0, 0), (0, 0, 1e-9)], 1.0, 1.0, "stop", "points[1]"),
        ([(0, 0, 0), (1, 0, math.inf)], 1.0, 1.0, "stop", "points[1]"),
        ([(0, 0, 0), (1, 0, 0)], -1.0, 1.0, "stop", "max_speed_m_s"),
        ([(0, 0, 0), (1, 0, 0)], 1.0, 0.0, "stop", "max_acc_m_s2"),
        ([(0, 0, 0), (1, 0, 0)], 1.0, 1.0, "c1", "continuity"),
    ],
)
def test_paper_generator_invalid_input(points: list, v: float, a: float, continuity: str, field: str) -> None:
    with pytest.raises(TrajectoryError) as err:
        PaperWaypointTrajectory(points, v, a, continuity=continuity)  # type: ignore[arg-type]
    assert err.value.field == field
