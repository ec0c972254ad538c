"""Properties every trajectory generator shares: derivatives consistent with finite differences, the ends held,
plain-float outputs, and the Trajectory protocol."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from autopilot.guidance.trajectory import (
    CubicTrajectory,
    Helix,
    MinSnapTrajectory,
    PaperWaypointTrajectory,
    Trajectory,
    TrajectorySequence,
    plan_through,
    point_to_point,
)
from autopilot.model.frames import wrap_pi
from autopilot.model.types import TrajectoryPoint

POINTS = [(0.0, 0.0, 0.0), (1.0, 0.5, -1.0), (2.0, -0.5, -1.5), (1.5, -1.5, -1.0), (0.0, -1.0, -0.5)]
YAWS = [0.0, 1.0, 3.0, -3.0, -1.5]

GENERATORS: dict[str, Callable[[], Trajectory]] = {
    "helix": lambda: Helix((0.0, 0.0, -2.0), 1.5, 0.3, 0.8, 12.0, phase_rad=0.4, yaw_mode="tangent"),
    "helix_ramped": lambda: Helix((1.0, 2.0, -2.0), 1.0, -0.2, -1.2, 12.0, ramp_in_s=3.0, ramp_out_s=2.0),
    "cubic": lambda: CubicTrajectory((0.0, 0.0, 0.0), (2.0, 1.0, -3.0), 4.0, yaw_rad=0.5, end_yaw_rad=-2.5),
    "paper_stop": lambda: PaperWaypointTrajectory(POINTS, 1.5, 2.0, yaws=YAWS),
    "paper_smooth": lambda: PaperWaypointTrajectory(POINTS, 1.5, 2.0, yaws=YAWS, continuity="smooth"),
    "minsnap": lambda: MinSnapTrajectory.through(POINTS, 1.5, 2.0, yaws=YAWS),
    "minsnap_travel": lambda: MinSnapTrajectory.through(POINTS, 1.5, 2.0, yaws="travel"),
    "minsnap_start_vel": lambda: MinSnapTrajectory.through(POINTS, 1.5, 2.0, start_vel_ned_m_s=(0.5, -0.5, 0.2)),
    "minsnap_bounded": lambda: MinSnapTrajectory.through(POINTS, 1.5, 2.0, yaws=YAWS, max_deviation_m=0.2),
    "minsnap_bounded_start_vel": lambda: MinSnapTrajectory.through(
        POINTS, 1.5, 2.0, yaws="travel", start_vel_ned_m_s=(-0.5, 0.5, 0.2), max_deviation_m=0.2
    ),
    "point_to_point": lambda: point_to_point((0.0, 0.0, 0.0), (3.0, -4.0, -2.0), 2.0, 1.5, 0.0, 2.0),
    "sequence": lambda: TrajectorySequence(
        [
            point_to_point((0.0, 0.0, 0.0), (0.0, 0.0, -2.0), 1.0, 1.0),
            plan_through([(0.0, 0.0, -2.0), (2.0, 0.0, -2.0)], 1.0, 1.0),
        ]
    ),
}

DERIVATIVE_CHAIN = (
    ("pos_ned_m", "vel_ned_m_s"),
    ("vel_ned_m_s", "acc_ned_m_s2"),
    ("acc_ned_m_s2", "jerk_ned_m_s3"),
    ("jerk_ned_m_s3", "snap_ned_m_s4"),
)


def _joints(traj: Trajectory) -> list[float]:
    joints = list(getattr(traj, "breaks_s", ()))
    if isinstance(traj, Helix):
        joints += [traj.ramp_in_s, traj.duration_s - traj.ramp_out_s]
    if isinstance(traj, TrajectorySequence):
        for start, part in zip(traj.part_starts_s, traj.parts, strict=True):
            joints += [start + b for b in getattr(part, "breaks_s", ())]
    return joints


def _interior_times(traj: Trajectory, count: int, margin_s: float) -> list[float]:
    joints = _joints(traj) + [0.0, traj.duration_s]
    rng = np.random.default_rng(7)
    times: list[float] = []
    while len(times) < count:
        t = float(rng.uniform(0.0, traj.duration_s))
        if min(abs(t - j) for j in joints) > 2.0 * margin_s:
            times.append(t)
    return times


@pytest.mark.parametrize("name", sorted(GENERATORS))
def test_derivatives_match_finite_differences(name: str) -> None:
    # GIVEN a generator, WHEN its outputs are differentiated numerically away from joints,
    # THEN each derivative matches the next field it reports (central differences, O(h^2)).
    traj = GENERATORS[name]()
    h = 1e-4
    for t in _interior_times(traj, 40, h):
        before, now, after = traj.sample(t - h), traj.sample(t), traj.sample(t + h)
        for low, high in DERIVATIVE_CHAIN:
            numeric = [(a - b) / (2 * h) for a, b in zip(getattr(after, low), getattr(before, low), strict=True)]
            analytic = getattr(now, high)
            scale = 1.0 + max(abs(x) for x in analytic)
            for n, a in zip(numeric, analytic, strict=True):
                assert n == pytest.approx(a, abs=1e-5 * scale), f"{name} t={t:.4f} d({low})/dt"
        yaw_rate = wrap_pi(after.yaw_rad - before.yaw_rad) / (2 * h)
        assert yaw_rate == pytest.approx(now.yaw_rate_rad_s, abs=1e-5 * (1 + abs(now.yaw_rate_rad_s)))
        yaw_acc = (after.yaw_rate_rad_s - before.yaw_rate_rad_s) / (2 * h)
        assert yaw_acc == pytest.approx(now.yaw_acc_rad_s2, abs=1e-5 * (1 + abs(now.yaw_acc_rad_s2)))
        assert -math.pi <= now.yaw_rad < math.pi


@pytest.mark.parametrize("name", sorted(GENERATORS))
def test_ends_are_held(name: str) -> None:
    # before the start: the point at 0; at and after the end: the final point, every derivative zero
    traj = GENERATORS[name]()
    assert isinstance(traj, Trajectory)
    start = traj.sample(0.0)
    assert traj.sample(-1.0) == start
    assert traj.sample(-1e9) == start
    end = traj.sample(traj.duration_s)
    just_before = traj.sample(traj.duration_s - 1e-7)
    for t in (traj.duration_s, traj.duration_s + 0.5, traj.duration_s + 1e6):
        p = traj.sample(t)
        assert p.pos_ned_m == end.pos_ned_m
        for field in ("vel_ned_m_s", "acc_ned_m_s2", "jerk_ned_m_s3", "snap_ned_m_s4"):
            assert getattr(p, field) == (0.0, 0.0, 0.0)
        assert p.yaw_rate_rad_s == 0.0 and p.yaw_acc_rad_s2 == 0.0
    # the held point is where the trajectory got to
    assert math.dist(just_before.pos_ned_m, end.pos_ned_m) < 1e-5
    assert abs(wrap_pi(just_before.yaw_rad - end.yaw_rad)) < 1e-5


@pytest.mark.parametrize("name", sorted(GENERATORS))
def test_outputs_are_plain_floats(name: str) -> None:
    traj = GENERATORS[name]()
    p = traj.sample(0.37 * traj.duration_s)
    assert isinstance(p, TrajectoryPoint)
    for field in ("pos_ned_m", "vel_ned_m_s", "acc_ned_m_s2", "jerk_ned_m_s3", "snap_ned_m_s4"):
        v = getattr(p, field)
        assert type(v) is tuple and len(v) == 3 and all(type(c) is float for c in v)
    assert all(type(v) is float for v in (p.yaw_rad, p.yaw_rate_rad_s, p.yaw_acc_rad_s2))


@pytest.mark.parametrize("name", sorted(GENERATORS))
def test_sampling_is_repeatable(name: str) -> None:
    # sample() keeps a one-entry cache: asking again, or going back in time, gives the same answers
    traj = GENERATORS[name]()
    times = [0.1 * traj.duration_s * k for k in range(11)]
    first = [traj.sample(t) for t in times]
    second = [traj.sample(t) for t in reversed(times)][::-1]
    assert first == second
