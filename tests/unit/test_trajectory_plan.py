"""Hold, sequences of trajectories, plan_through (guidance's entry point) and the shared engine's checks."""

from __future__ import annotations

import math

import pytest

from autopilot.guidance.trajectory import (
    Hold,
    MinSnapTrajectory,
    PaperWaypointTrajectory,
    PolynomialTrajectory,
    TrajectoryError,
    TrajectorySequence,
    plan_through,
    point_to_point,
    travel_headings,
)


def test_hold_is_constant_with_zero_derivatives() -> None:
    hold = Hold((1.0, 2.0, -3.0), yaw_rad=4.0)
    assert hold.duration_s == math.inf
    p = hold.sample(123.0)
    assert p == hold.sample(-5.0) == hold.point
    assert p.pos_ned_m == (1.0, 2.0, -3.0)
    assert p.yaw_rad == pytest.approx(4.0 - 2 * math.pi)
    assert p.vel_ned_m_s == p.acc_ned_m_s2 == p.jerk_ned_m_s3 == p.snap_ned_m_s4 == (0.0, 0.0, 0.0)
    with pytest.raises(TrajectoryError) as err:
        Hold((0.0, 0.0, 0.0), duration_s=-1.0)
    assert err.value.field == "duration_s"


def test_sequence_flies_parts_back_to_back() -> None:
    climb = point_to_point((0.0, 0.0, 0.0), (0.0, 0.0, -2.0), 1.0, 1.0)
    leg = point_to_point((0.0, 0.0, -2.0), (3.0, 0.0, -2.0), 1.0, 1.0)
    seq = TrajectorySequence([climb, leg, Hold((3.0, 0.0, -2.0), duration_s=5.0)])
    assert seq.duration_s == pytest.approx(climb.duration_s + leg.duration_s + 5.0)
    assert seq.part_starts_s == pytest.approx((0.0, climb.duration_s, climb.duration_s + leg.duration_s))
    t = climb.duration_s + 0.4 * leg.duration_s
    assert seq.sample(t) == leg.sample(t - climb.duration_s)
    assert seq.sample(climb.duration_s).pos_ned_m == pytest.approx((0.0, 0.0, -2.0))
    assert seq.sample(1e6).pos_ned_m == (3.0, 0.0, -2.0)


def test_sequence_rejects_gaps_and_open_ended_middles() -> None:
    a = point_to_point((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 1.0, 1.0)
    b = point_to_point((1.5, 0.0, 0.0), (2.0, 0.0, 0.0), 1.0, 1.0)
    with pytest.raises(TrajectoryError) as err:
        TrajectorySequence([a, b])
    assert err.value.field == "parts[1]"
    TrajectorySequence([a, b], join_tolerance_m=None)
    with pytest.raises(TrajectoryError) as err:
        TrajectorySequence([Hold((0.0, 0.0, 0.0)), a])
    assert err.value.field == "parts[0].duration_s"


def test_plan_through_kinds() -> None:
    pts = [(0.0, 0.0, 0.0), (0.0, 0.0, -2.0), (2.0, 1.0, -2.0)]
    assert isinstance(plan_through(pts, 1.0, 1.0), MinSnapTrajectory)
    paper = plan_through(pts, 1.0, 1.0, kind="paper")
    assert isinstance(paper, PaperWaypointTrajectory) and paper.continuity == "stop"
    smooth = plan_through(pts, 1.0, 1.0, kind="paper_smooth")
    assert isinstance(smooth, PaperWaypointTrajectory) and smooth.continuity == "smooth"
    with pytest.raises(TrajectoryError) as err:
        plan_through(pts, 1.0, 1.0, kind="rrt")  # type: ignore[arg-type]
    assert err.value.field == "kind"
    with pytest.raises(TrajectoryError) as err:
        plan_through(pts, 1.0, 1.0, kind="paper", start_vel_ned_m_s=(0.5, 0.0, 0.0))
    assert err.value.field == "start_vel_ned_m_s"


def test_plan_through_from_the_vehicle_drops_duplicates() -> None:
    # the vehicle is already at the first target: that point is dropped with its yaw
    here = (1.0, 1.0, -2.0)
    traj = plan_through([here, here, (3.0, 1.0, -2.0)], 1.0, 1.0, yaws=[0.0, 0.5, 1.0])
    assert isinstance(traj, MinSnapTrajectory)
    assert traj.points == (here, (3.0, 1.0, -2.0))
    assert traj.sample(0.0).yaw_rad == 0.0
    assert traj.sample(traj.duration_s).yaw_rad == pytest.approx(1.0)


def test_plan_through_a_single_distinct_point_is_a_hold() -> None:
    traj = plan_through([(1.0, 2.0, -3.0), (1.0, 2.0, -3.0)], 1.0, 1.0, yaws=[0.2, 0.9])
    assert isinstance(traj, Hold)
    assert traj.duration_s == 0.0
    assert traj.sample(0.0).yaw_rad == pytest.approx(0.9)
    single = plan_through([(1.0, 2.0, -3.0)], 1.0, 1.0, yaws=0.3)
    assert isinstance(single, Hold) and single.sample(0.0).yaw_rad == 0.3


def test_plan_through_keeps_the_start_velocity() -> None:
    traj = plan_through([(0.0, 0.0, -2.0), (3.0, 0.0, -2.0)], 2.0, 2.0, start_vel_ned_m_s=(0.0, 1.0, 0.0))
    assert traj.sample(0.0).vel_ned_m_s == pytest.approx((0.0, 1.0, 0.0))


def test_plan_through_invalid_input() -> None:
    with pytest.raises(TrajectoryError) as err:
        plan_through([], 1.0, 1.0)
    assert err.value.field == "len(points)"
    with pytest.raises(TrajectoryError) as err:
        plan_through([(0, 0, 0), (1, 0, 0)], 0.0, 1.0)
    assert err.value.field == "max_speed_m_s"
    with pytest.raises(TrajectoryError) as err:
        plan_through([(0, 0, 0), (math.nan, 0, 0)], 1.0, 1.0)
    assert err.value.field == "points[1]"


def test_travel_headings() -> None:
    pts = [(0.0, 0.0, 0.0), (0.0, 0.0, -1.0), (1.0, 1.0, -1.0), (1.0, 1.0, -2.0), (1.0, 0.0, -2.0)]
    heads = travel_headings(pts)
    assert heads == pytest.approx([math.pi / 4, math.pi / 4, math.pi / 4, -math.pi / 2, -math.pi / 2])


def test_polynomial_engine_checks_its_input() -> None:
    with pytest.raises(TrajectoryError) as err:
        PolynomialTrajectory([0.0, 1.0, 1.0], [[[0.0]] * 3] * 2)
    assert err.value.field == "breaks_s"
    with pytest.raises(TrajectoryError) as err:
        PolynomialTrajectory([0.0, 1.0], [[[0.0] * 9] * 3])
    assert err.value.field == "pos_coeffs.shape"
    with pytest.raises(TrajectoryError) as err:
        PolynomialTrajectory([0.0, 1.0], [[[0.0], [1.0], [2.0]]], [[0.0, 1.0], [1.0, 2.0]])
    assert err.value.field == "yaw_coeffs.shape"
