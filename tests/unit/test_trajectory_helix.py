"""The helix of the paper's simulations (section VI): geometry, rates, ramps, yaw."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.guidance.trajectory import Helix, TrajectoryError
from autopilot.model.frames import wrap_pi

CENTER = (1.0, -2.0, -3.0)


def test_geometry_radius_climb_and_speed() -> None:
    helix = Helix(CENTER, 1.5, 0.25, 0.8, 20.0, phase_rad=0.3)
    assert helix.start_pos_ned_m == pytest.approx((1.0 + 1.5 * math.cos(0.3), -2.0 + 1.5 * math.sin(0.3), -3.0))
    for t in np.linspace(0.0, 19.9, 50):
        p = helix.sample(float(t))
        n, e, d = p.pos_ned_m
        assert math.hypot(n - CENTER[0], e - CENTER[1]) == pytest.approx(1.5)
        assert d == pytest.approx(-3.0 - 0.25 * t)  # climbing: down decreases
        assert p.vel_ned_m_s[2] == pytest.approx(-0.25)
        assert math.hypot(*p.vel_ned_m_s) == pytest.approx(helix.cruise_speed_m_s)
        # centripetal acceleration r omega^2 towards the axis
        acc_h = (p.acc_ned_m_s2[0], p.acc_ned_m_s2[1])
        assert math.hypot(*acc_h) == pytest.approx(1.5 * 0.8**2)
        assert acc_h[0] * (n - CENTER[0]) + acc_h[1] * (e - CENTER[1]) < 0.0
    assert helix.cruise_speed_m_s == pytest.approx(math.hypot(1.5 * 0.8, 0.25))


def test_positive_angular_rate_turns_clockwise_seen_from_above() -> None:
    # from phase 0 (north of the axis), clockwise (north -> east) means moving east first
    cw = Helix(CENTER, 1.0, 0.0, 0.5, 20.0)
    ccw = Helix(CENTER, 1.0, 0.0, -0.5, 20.0)
    assert cw.sample(0.5).pos_ned_m[1] > CENTER[1]
    assert ccw.sample(0.5).pos_ned_m[1] < CENTER[1]
    # a full turn takes 2 pi / omega
    assert cw.sample(2 * math.pi / 0.5).pos_ned_m == pytest.approx(cw.start_pos_ned_m, abs=1e-9)


def test_without_ramp_it_starts_at_full_speed() -> None:
    helix = Helix(CENTER, 1.0, 0.2, 1.0, 10.0)
    assert math.hypot(*helix.sample(0.0).vel_ned_m_s) == pytest.approx(helix.cruise_speed_m_s)


def test_ramps_start_and_end_at_rest_and_join_smoothly() -> None:
    helix = Helix(CENTER, 1.0, 0.3, 1.2, 15.0, ramp_in_s=3.0, ramp_out_s=2.0)
    start = helix.sample(0.0)
    for field in ("vel_ned_m_s", "acc_ned_m_s2", "jerk_ned_m_s3"):
        assert getattr(start, field) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    end = helix.sample(15.0 - 1e-9)
    assert end.vel_ned_m_s == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
    assert end.acc_ned_m_s2 == pytest.approx((0.0, 0.0, 0.0), abs=1e-6)
    # position through snap continuous where each ramp meets the cruise
    eps = 1e-7
    for t_join in (3.0, 13.0):
        a, b = helix.sample(t_join - eps), helix.sample(t_join + eps)
        for field in ("pos_ned_m", "vel_ned_m_s", "acc_ned_m_s2", "jerk_ned_m_s3", "snap_ned_m_s4"):
            assert getattr(a, field) == pytest.approx(getattr(b, field), abs=1e-4), (t_join, field)
    # between the ramps it is the same helix at full speed
    mid = helix.sample(8.0)
    assert math.hypot(*mid.vel_ned_m_s) == pytest.approx(helix.cruise_speed_m_s)
    # the ramps cover half their time's worth of helix: total climb = 0.3 * (15 - (3 + 2) / 2)
    assert helix.end_pos_ned_m[2] == pytest.approx(CENTER[2] - 0.3 * (15.0 - 2.5))
    # speed never exceeds the cruise speed
    speeds = [math.hypot(*helix.sample(float(t)).vel_ned_m_s) for t in np.linspace(0, 15, 3001)]
    assert max(speeds) <= helix.cruise_speed_m_s * (1 + 1e-9)


def test_yaw_fixed_or_along_the_tangent() -> None:
    fixed = Helix(CENTER, 1.0, 0.1, 0.7, 10.0, yaw_rad=0.4)
    assert {fixed.sample(float(t)).yaw_rad for t in np.linspace(0, 10, 20)} == {0.4}
    for omega in (0.7, -0.7):
        tangent = Helix(CENTER, 1.0, 0.1, omega, 10.0, yaw_mode="tangent")
        for t in np.linspace(0.1, 9.9, 20):
            p = tangent.sample(float(t))
            heading = math.atan2(p.vel_ned_m_s[1], p.vel_ned_m_s[0])
            assert wrap_pi(p.yaw_rad - heading) == pytest.approx(0.0, abs=1e-9)
            assert p.yaw_rate_rad_s == pytest.approx(omega)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"radius_m": 0.0}, "radius_m"),
        ({"angular_rate_rad_s": 0.0}, "angular_rate_rad_s"),
        ({"climb_rate_m_s": math.nan}, "climb_rate_m_s"),
        ({"duration_s": -1.0}, "duration_s"),
        ({"center_ned_m": (0.0, 0.0)}, "center_ned_m"),
        ({"ramp_in_s": -1.0}, "ramp_in_s"),
        ({"ramp_in_s": 6.0, "ramp_out_s": 5.0}, "ramp_in_s + ramp_out_s"),
        ({"yaw_mode": "center"}, "yaw_mode"),
    ],
)
def test_invalid_input_names_the_field(kwargs: dict, field: str) -> None:
    args = {"center_ned_m": CENTER, "radius_m": 1.0, "climb_rate_m_s": 0.1, "angular_rate_rad_s": 1.0}
    args["duration_s"] = 10.0
    args.update(kwargs)
    with pytest.raises(TrajectoryError) as err:
        Helix(**args)
    assert err.value.field == field
