"""Guidance: the trajectories it plans respect the speed and acceleration limits and do what the mode says."""

from __future__ import annotations

import math

import pytest

from autopilot.flight.param_table import make_param_store
from autopilot.guidance.planner import (
    BrakeTrajectory,
    DescentTrajectory,
    Guidance,
    GuidanceLimits,
    Phase,
    line_limit,
)
from autopilot.model.frames import Vec3, quat_from_euler
from autopilot.model.types import SpeedKind, TrajectoryPoint, VehicleState

LIMITS = GuidanceLimits(cruise_xy_m_s=2.0, max_xy_m_s=5.0, up_m_s=1.5, down_m_s=1.0, acc_hor_m_s2=2.0,
                        acc_up_m_s2=2.0, acc_down_m_s2=1.5, land_speed_m_s=0.5, land_alt2_m=2.0,
                        rtl_return_alt_m=5.0)
DT = 0.01
TOL = 1e-6
GEN_TOL = 1e-3
"""Relative tolerance on the generators' own limit fitting (the min-snap one finds its maximum speed on a grid)."""


def state(pos: Vec3, vel: Vec3 = (0.0, 0.0, 0.0), yaw: float = 0.0, t: float = 0.0) -> VehicleState:
    return VehicleState(time_s=t, pos_ned_m=pos, vel_ned_m_s=vel, q_ned_frd=quat_from_euler(0.0, 0.0, yaw))


def samples(g: Guidance, t0: float, duration: float) -> list[TrajectoryPoint]:
    n = int(round(duration / DT))
    out = []
    for k in range(n + 1):
        sp = g.sample(t0 + k * DT)
        assert sp is not None
        out.append(sp)
    return out


def hspeed(p: TrajectoryPoint) -> float:
    return math.hypot(p.vel_ned_m_s[0], p.vel_ned_m_s[1])


def hacc(p: TrajectoryPoint) -> float:
    return math.hypot(p.acc_ned_m_s2[0], p.acc_ned_m_s2[1])


def plan_duration(g: Guidance, t0: float) -> float:
    t = t0
    while not g.finished(t):
        t += 0.05
        assert t - t0 < 600, "plan never finishes"
    return t - t0


def test_line_limit_keeps_both_components_within_their_limits() -> None:
    assert line_limit((1.0, 0.0, 0.0), 2.0, 1.5, 1.0) == pytest.approx(2.0)
    assert line_limit((0.0, 0.0, -3.0), 2.0, 1.5, 1.0) == pytest.approx(1.5)
    assert line_limit((0.0, 0.0, 3.0), 2.0, 1.5, 1.0) == pytest.approx(1.0)
    s = line_limit((1.0, 0.0, -1.0), 2.0, 1.5, 1.0)  # 45 degrees up: the climb binds
    assert s / math.sqrt(2.0) == pytest.approx(1.5)
    assert line_limit((0.0, 0.0, 0.0), 2.0, 1.5, 1.0) == 2.0


@pytest.mark.parametrize("kind", ["minsnap", "paper", "paper_smooth"])
def test_leg_passes_every_waypoint_within_the_limits(kind: str) -> None:
    g = Guidance(_limits(traj_kind=kind))
    points = [(5.0, 0.0, -3.0), (5.0, 5.0, -3.0), (0.0, 5.0, -4.0), (0.0, 0.0, -3.0)]
    g.plan_leg(10.0, state((0.0, 0.0, -3.0)), points)
    duration = plan_duration(g, 10.0)
    sps = samples(g, 10.0, duration)
    assert max(hspeed(p) for p in sps) <= LIMITS.cruise_xy_m_s * (1 + GEN_TOL)
    assert max(math.sqrt(sum(v * v for v in p.vel_ned_m_s)) for p in sps) <= LIMITS.cruise_xy_m_s * (1 + GEN_TOL)
    assert max(hacc(p) for p in sps) <= LIMITS.acc_hor_m_s2 * (1 + GEN_TOL)
    assert max(abs(p.vel_ned_m_s[2]) for p in sps) <= LIMITS.down_m_s
    for wp in points:
        assert min(math.dist(p.pos_ned_m, wp) for p in sps) < 0.02
    assert sps[0].pos_ned_m == pytest.approx((0.0, 0.0, -3.0))
    assert sps[-1].pos_ned_m == pytest.approx(points[-1])
    assert sps[-1].vel_ned_m_s == (0.0, 0.0, 0.0)
    assert g.phase(10.0 + duration / 2) is Phase.CRUISE
    if kind == "paper":  # stops at every point
        for wp in points[:-1]:
            closest = min(sps, key=lambda p: math.dist(p.pos_ned_m, wp))
            assert math.sqrt(sum(v * v for v in closest.vel_ned_m_s)) < 0.05


def _limits(**kw: object) -> GuidanceLimits:
    d = {f: getattr(LIMITS, f) for f in LIMITS.__dataclass_fields__}
    d.update(kw)
    return GuidanceLimits(**d)  # type: ignore[arg-type]


def test_leg_from_a_moving_vehicle_starts_at_its_velocity() -> None:
    for kind in ("minsnap", "paper"):
        g = Guidance(_limits(traj_kind=kind))
        v0 = (1.5, 0.5, 0.0)
        g.plan_leg(0.0, state((0.0, 0.0, -3.0), v0), [(10.0, 0.0, -3.0), (10.0, 10.0, -3.0)])
        sp = g.sample(0.0)
        assert sp is not None
        assert sp.vel_ned_m_s == pytest.approx(v0, abs=1e-6)
        sps = samples(g, 0.0, plan_duration(g, 0.0))
        # no jumps: consecutive setpoints move by at most the speed times the step
        for a, b in zip(sps[:-1], sps[1:], strict=True):
            assert math.dist(a.pos_ned_m, b.pos_ned_m) <= (LIMITS.cruise_xy_m_s + 0.05) * DT
        assert sps[-1].pos_ned_m == pytest.approx((10.0, 10.0, -3.0))


def test_speed_override_and_its_clip() -> None:
    g = Guidance(LIMITS)
    assert g.set_speed(SpeedKind.HORIZONTAL, 4.0) == 4.0
    g.plan_leg(0.0, state((0.0, 0.0, -3.0)), [(40.0, 0.0, -3.0)])
    fast = samples(g, 0.0, plan_duration(g, 0.0))
    assert max(hspeed(p) for p in fast) == pytest.approx(4.0, rel=1e-3)
    assert g.set_speed(SpeedKind.HORIZONTAL, 50.0) == LIMITS.max_xy_m_s
    g.reset_speeds()
    assert g.cruise_speed_m_s == LIMITS.cruise_xy_m_s
    with pytest.raises(ValueError):
        g.set_speed("sideways", 1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        g.set_speed(SpeedKind.CLIMB, -1.0)


def test_climb_is_vertical_within_the_climb_speed() -> None:
    g = Guidance(LIMITS)
    g.plan_climb(0.0, state((1.0, 2.0, 0.0)), -10.0)
    sps = samples(g, 0.0, plan_duration(g, 0.0))
    assert all(p.pos_ned_m[0] == pytest.approx(1.0) and p.pos_ned_m[1] == pytest.approx(2.0) for p in sps)
    assert max(-p.vel_ned_m_s[2] for p in sps) == pytest.approx(LIMITS.up_m_s, rel=1e-3)
    assert max(-p.acc_ned_m_s2[2] for p in sps) <= LIMITS.acc_up_m_s2 + TOL
    assert sps[-1].pos_ned_m[2] == pytest.approx(-10.0)
    assert g.phase(0.5) is Phase.CLIMB


def test_descent_is_fast_then_slow_and_open_ended() -> None:
    d = DescentTrajectory((0.0, 0.0, -20.0), fast_m_s=1.0, slow_m_s=0.5, slow_below_down_m=-2.0, acc_m_s2=1.5,
                          yaw_rad=0.3)
    assert d.duration_s == math.inf
    prev = d.sample(0.0)
    assert prev.vel_ned_m_s == (0.0, 0.0, 0.0)
    t = 0.0
    reached_slow_at = None
    while t < 60.0:
        t += DT
        p = d.sample(t)
        vz = p.vel_ned_m_s[2]
        assert 0.0 <= vz <= 1.0 + TOL
        assert abs(p.acc_ned_m_s2[2]) <= 1.5 + TOL
        # velocity is the derivative of position (no jumps)
        assert (p.pos_ned_m[2] - prev.pos_ned_m[2]) / DT == pytest.approx(0.5 * (vz + prev.vel_ned_m_s[2]), abs=1e-3)
        if reached_slow_at is None and p.pos_ned_m[2] >= -2.0:
            reached_slow_at = t
            assert vz == pytest.approx(0.5, abs=1e-6)  # at MPC_LAND_ALT2: already slow
        if p.pos_ned_m[2] > -2.0:
            assert vz == pytest.approx(0.5, abs=1e-6)
        prev = p
    assert reached_slow_at is not None
    assert d.sample(1e4).pos_ned_m[2] > 1000.0  # goes on until the touchdown stops it
    low = DescentTrajectory((0.0, 0.0, -1.0), 1.0, 0.5, -2.0, 1.5, 0.0)  # already below: slow at once
    assert max(low.sample(k * DT).vel_ned_m_s[2] for k in range(1000)) == pytest.approx(0.5)


def test_brake_stops_smoothly_within_the_acceleration() -> None:
    b = BrakeTrajectory((0.0, 0.0, -3.0), (2.0, 0.0, 0.0), 2.0, 0.0)
    assert b.duration_s == pytest.approx(1.5)
    assert b.stop_point_ned_m == pytest.approx((1.5, 0.0, -3.0))  # 0.75 v^2 / a
    start = b.sample(0.0)
    assert start.vel_ned_m_s == pytest.approx((2.0, 0.0, 0.0)) and start.acc_ned_m_s2 == pytest.approx((0, 0, 0))
    accs = [b.sample(k * DT).acc_ned_m_s2[0] for k in range(200)]
    assert min(accs) == pytest.approx(-2.0, abs=1e-3)
    assert b.sample(5.0).pos_ned_m == b.stop_point_ned_m


def test_hold_brakes_from_the_current_velocity() -> None:
    g = Guidance(LIMITS)
    g.plan_hold(0.0, state((0.0, 0.0, -3.0), (2.0, 0.0, 0.0), yaw=0.5))
    sp0 = g.sample(0.0)
    assert sp0 is not None and sp0.vel_ned_m_s == pytest.approx((2.0, 0.0, 0.0))
    end = g.sample(100.0)
    assert end is not None and end.pos_ned_m == pytest.approx((1.5, 0.0, -3.0))
    assert end.yaw_rad == pytest.approx(0.5)
    g.plan_hold(0.0, state((1.0, 1.0, -2.0)))  # at rest: hold right here
    here = g.sample(3.0)
    assert here is not None and here.pos_ned_m == (1.0, 1.0, -2.0)


def test_land_flies_to_the_point_then_descends() -> None:
    g = Guidance(LIMITS)
    g.plan_land(0.0, state((0.0, 0.0, -6.0)), ground_down_m=0.0, at_ned_m=(4.0, 0.0, 0.0))
    assert g.phase(0.1) is Phase.CRUISE
    t = 0.0
    while g.phase(t) is Phase.CRUISE:
        t += DT
    sp = g.sample(t)
    assert sp is not None and sp.pos_ned_m[:2] == pytest.approx((4.0, 0.0), abs=1e-6)
    assert sp.pos_ned_m[2] == pytest.approx(-6.0, abs=1e-3)
    assert g.phase(t + 1.0) is Phase.DESCEND
    assert not g.finished(t + 1000.0)


def test_rtl_climbs_flies_home_and_descends() -> None:
    g = Guidance(LIMITS)
    home = (0.0, 0.0, 0.0)
    g.plan_rtl(0.0, state((20.0, 10.0, -2.0)), home, acceptance_radius_m=1.0)
    phases: list[Phase | None] = []
    t = 0.0
    top = 0.0
    while t < 120.0:
        sp = g.sample(t)
        assert sp is not None
        ph = g.phase(t)
        if not phases or phases[-1] is not ph:
            phases.append(ph)
        if ph is Phase.CRUISE:
            assert sp.pos_ned_m[2] == pytest.approx(-LIMITS.rtl_return_alt_m, abs=1e-6)
        top = min(top, sp.pos_ned_m[2])
        t += 0.05
    assert phases == [Phase.CLIMB, Phase.CRUISE, Phase.DESCEND]
    assert top == pytest.approx(-LIMITS.rtl_return_alt_m, abs=1e-6)
    end = g.sample(60.0)
    assert end is not None and end.pos_ned_m[:2] == pytest.approx((0.0, 0.0), abs=1e-6)
    # higher than the return altitude: no climb, return at the current altitude
    g.plan_rtl(0.0, state((20.0, 10.0, -8.0)), home, 1.0)
    assert g.phase(0.01) is Phase.CRUISE
    # close to home: land over home straight away
    g.plan_rtl(0.0, state((0.3, 0.0, -4.0)), home, 1.0)
    assert g.plan_name == "rtl"
    t = 0.0
    while g.phase(t) is not Phase.DESCEND:
        t += DT
    sp = g.sample(t + 20.0)
    assert sp is not None and sp.pos_ned_m[:2] == pytest.approx((0.0, 0.0), abs=1e-6)


def test_offboard_velocity_target_within_limits() -> None:
    g = Guidance(LIMITS)
    g.start_offboard(state((0.0, 0.0, -3.0)))
    g.set_offboard_target(None, (10.0, 0.0, -5.0), None)  # beyond the limits
    prev_v = (0.0, 0.0, 0.0)
    sp = None
    for k in range(1, 1001):
        sp = g.sample(k * DT, DT)
        assert sp is not None
        assert hspeed(sp) <= LIMITS.max_xy_m_s + TOL
        assert -sp.vel_ned_m_s[2] <= LIMITS.up_m_s + TOL
        assert (sp.vel_ned_m_s[0] - prev_v[0]) / DT <= LIMITS.acc_hor_m_s2 + TOL
        prev_v = sp.vel_ned_m_s
    assert sp is not None
    assert sp.vel_ned_m_s == pytest.approx((LIMITS.max_xy_m_s, 0.0, -LIMITS.up_m_s), abs=1e-3)
    assert g.phase(1.0) is Phase.OFFBOARD


def test_offboard_position_target_stops_there() -> None:
    g = Guidance(LIMITS)
    g.start_offboard(state((0.0, 0.0, -3.0)))
    g.set_offboard_target((6.0, -3.0, -5.0), None, 1.0)
    sp = None
    for k in range(1, 3001):
        sp = g.sample(k * DT, DT)
        assert sp is not None
        assert sp.pos_ned_m[0] <= 6.0 + 0.05  # no real overshoot
    assert sp is not None
    assert sp.pos_ned_m == pytest.approx((6.0, -3.0, -5.0), abs=0.01)
    assert sp.yaw_rad == pytest.approx(1.0, abs=1e-6)


def test_limits_come_from_the_parameters() -> None:
    store = make_param_store()
    store.set("MPC_XY_CRUISE", 3.0)
    store.set("MIS_TRAJ_TYPE", 2)
    store.set("MPC_LAND_SPEED", 2.0)
    store.set("MIS_PATH_DEV", 0.8)
    store.set("MIS_STOP_TURN", 120.0)
    lim = GuidanceLimits.from_params(store)
    assert lim.cruise_xy_m_s == 3.0 and lim.traj_kind == "paper_smooth"
    assert lim.land_speed_m_s == store.get("MPC_Z_VEL_MAX_DN")  # the land speed never exceeds the descent limit
    assert lim.path_dev_m == pytest.approx(0.8) and lim.stop_turn_rad == pytest.approx(math.radians(120.0))


def _polyline_distance(p: Vec3, path: list[Vec3]) -> float:
    best = math.inf
    for a, b in zip(path[:-1], path[1:], strict=True):
        d = [b[i] - a[i] for i in range(3)]
        rel = [p[i] - a[i] for i in range(3)]
        w = min(1.0, max(0.0, sum(x * y for x, y in zip(rel, d, strict=True)) / sum(x * x for x in d)))
        best = min(best, math.dist(p, tuple(a[i] + w * d[i] for i in range(3))))
    return best


@pytest.mark.parametrize("cruise", [2.0, 5.0])
def test_leg_round_a_square_keeps_near_the_lines_unless_the_bound_is_off(cruise: float) -> None:
    # GIVEN a 20 m square leg from where the vehicle is, WHEN planned with the default MIS_PATH_DEV (0.5 m),
    # THEN the setpoints keep within it of the lines between the points (and pass every point) within the limits;
    # with MIS_PATH_DEV 0 (plain minimum snap) the corners swing metres wide.
    start = (0.0, 0.0, -3.0)
    points = [(20.0, 0.0, -3.0), (20.0, 20.0, -3.0), (0.0, 20.0, -3.0), (0.0, 0.0, -3.0)]
    path = [start, *points]
    bounded = Guidance(_limits(cruise_xy_m_s=cruise))
    assert bounded.limits.path_dev_m == 0.5
    bounded.plan_leg(0.0, state(start), points)
    sps = samples(bounded, 0.0, plan_duration(bounded, 0.0))
    assert max(_polyline_distance(p.pos_ned_m, path) for p in sps) <= 0.5
    for wp in points:
        assert min(math.dist(p.pos_ned_m, wp) for p in sps) < 0.05
    assert max(hspeed(p) for p in sps) <= cruise * (1 + GEN_TOL)
    assert max(hacc(p) for p in sps) <= LIMITS.acc_hor_m_s2 * (1 + GEN_TOL)
    plain = Guidance(_limits(cruise_xy_m_s=cruise, path_dev_m=0.0))
    plain.plan_leg(0.0, state(start), points)
    wide = samples(plain, 0.0, plan_duration(plain, 0.0))
    assert max(_polyline_distance(p.pos_ned_m, path) for p in wide) > 5.0


def test_leg_from_faster_than_the_limit_slows_down_first() -> None:
    g = Guidance(LIMITS)  # cruise 2 m/s
    g.plan_leg(0.0, state((0.0, 0.0, -3.0), (3.0, 0.0, 0.0)), [(20.0, 0.0, -3.0)])
    sps = samples(g, 0.0, plan_duration(g, 0.0))
    assert sps[0].vel_ned_m_s == pytest.approx((3.0, 0.0, 0.0))
    slowed = next(i for i, p in enumerate(sps) if hspeed(p) <= LIMITS.cruise_xy_m_s)
    assert max(hspeed(p) for p in sps[slowed:]) <= LIMITS.cruise_xy_m_s * (1 + GEN_TOL)
    assert max(hacc(p) for p in sps) <= LIMITS.acc_hor_m_s2 * (1 + GEN_TOL)
    assert sps[-1].pos_ned_m == pytest.approx((20.0, 0.0, -3.0))
