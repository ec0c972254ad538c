"""The mixer: allocation signs from the airframe, round trip, limits and desaturation priorities."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.control.mixer import PARAMS, Mixer, MixerError
from autopilot.model.params import ParamStore
from autopilot.model.types import Wrench
from autopilot.model.vehicle import Airframe


@pytest.fixture
def mixer(airframe: Airframe) -> Mixer:
    return Mixer(airframe, ParamStore(PARAMS))


def hover_wrench(airframe: Airframe, torque: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Wrench:
    return Wrench(thrust_n=airframe.weight_n, torque_frd_nm=torque)


def test_hover_gives_equal_hover_commands(mixer: Mixer, airframe: Airframe) -> None:
    out = mixer.mix(hover_wrench(airframe))
    for c in out.commands:
        assert c == pytest.approx(airframe.hover_command, abs=1e-12)
    assert not out.saturation.any


def test_thrust_to_command_is_quadratic_in_speed(mixer: Mixer, airframe: Airframe) -> None:
    # a command maps linearly to speed, thrust = k_f speed^2: halving the speed quarters the thrust
    out = mixer.mix(hover_wrench(airframe))
    for c, f in zip(out.commands, out.thrusts_n, strict=True):
        w = airframe.command_to_speed_rad_s(c)
        assert airframe.thrust_coefficient_n_per_rad2_s2 * w * w == pytest.approx(f, rel=1e-12)
        assert c == pytest.approx(airframe.thrust_to_command(f), rel=1e-12)


@pytest.mark.parametrize(("torque", "more_thrust"), [
    ((0.01, 0.0, 0.0), lambda m: m.position_frd_m[1] < 0.0),    # roll right: left motors push harder
    ((0.0, 0.01, 0.0), lambda m: m.position_frd_m[0] > 0.0),    # pitch up: front motors push harder
    ((0.0, 0.0, 0.001), lambda m: m.yaw_sign > 0.0),            # yaw right (cw from above): ccw rotors
])
def test_torque_directions_follow_the_airframe(mixer: Mixer, airframe: Airframe, torque, more_thrust) -> None:
    base = mixer.mix(hover_wrench(airframe)).thrusts_n
    out = mixer.mix(hover_wrench(airframe, torque)).thrusts_n
    for motor, f0, f1 in zip(airframe.motors, base, out, strict=True):
        assert (f1 > f0) == more_thrust(motor), motor


def test_round_trip_when_unsaturated(mixer: Mixer, airframe: Airframe) -> None:
    # GIVEN random feasible motor thrusts, WHEN their wrench is mixed, THEN the same thrusts and wrench return
    rng = np.random.default_rng(7)
    lo, hi = mixer.thrust_min_n, mixer.thrust_max_n
    for _ in range(200):
        thrusts = tuple(float(v) for v in rng.uniform(lo + 1e-3, hi - 1e-3, 4))
        wrench = mixer.wrench_from_thrusts(thrusts)  # type: ignore[arg-type]
        out = mixer.mix(wrench)
        assert not out.saturation.any
        assert max(abs(a - b) for a, b in zip(out.thrusts_n, thrusts, strict=True)) < 1e-9
        assert abs(out.achieved.thrust_n - wrench.thrust_n) < 1e-9
        for a, b in zip(out.achieved.torque_frd_nm, wrench.torque_frd_nm, strict=True):
            assert abs(a - b) < 1e-9


def test_thrust_saturating_high_keeps_roll_and_pitch(mixer: Mixer, airframe: Airframe) -> None:
    demand = Wrench(thrust_n=4.0 * mixer.thrust_max_n, torque_frd_nm=(0.01, -0.008, 0.0))
    out = mixer.mix(demand)
    assert out.saturation.thrust_high and not out.saturation.thrust_low
    assert not out.saturation.roll and not out.saturation.pitch
    assert out.achieved.torque_frd_nm[0] == pytest.approx(0.01, abs=1e-12)
    assert out.achieved.torque_frd_nm[1] == pytest.approx(-0.008, abs=1e-12)
    assert max(out.thrusts_n) == pytest.approx(mixer.thrust_max_n, rel=1e-12)
    assert out.achieved.thrust_n < demand.thrust_n


def test_thrust_saturating_low_keeps_roll_and_pitch_and_no_negative_thrust(mixer: Mixer) -> None:
    demand = Wrench(thrust_n=0.0, torque_frd_nm=(-0.006, 0.01, 0.0))
    out = mixer.mix(demand)
    assert out.saturation.thrust_low
    assert not out.saturation.roll and not out.saturation.pitch
    assert out.achieved.torque_frd_nm[0] == pytest.approx(-0.006, abs=1e-12)
    assert out.achieved.torque_frd_nm[1] == pytest.approx(0.01, abs=1e-12)
    assert min(out.thrusts_n) >= mixer.thrust_min_n - 1e-15
    assert min(out.commands) >= mixer.idle_command - 1e-12


def test_yaw_is_sacrificed_first(mixer: Mixer, airframe: Airframe) -> None:
    # GIVEN hover thrust, some roll and a yaw demand far beyond what the rotors' drag can make
    demand = hover_wrench(airframe, (0.005, 0.0, 0.5))
    out = mixer.mix(demand)
    # THEN thrust and roll/pitch are delivered exactly, yaw partly, in the demanded direction
    assert out.saturation.yaw
    assert not (out.saturation.roll or out.saturation.pitch or out.saturation.thrust_high or out.saturation.thrust_low)
    assert out.achieved.thrust_n == pytest.approx(demand.thrust_n, abs=1e-9)
    assert out.achieved.torque_frd_nm[0] == pytest.approx(0.005, abs=1e-12)
    assert 0.0 < out.achieved.torque_frd_nm[2] < 0.5
    assert max(out.thrusts_n) == pytest.approx(mixer.thrust_max_n, rel=1e-9) or \
        min(out.thrusts_n) == pytest.approx(mixer.thrust_min_n, abs=1e-12)


def test_yaw_never_costs_thrust_or_roll_pitch(mixer: Mixer) -> None:
    rng = np.random.default_rng(3)
    for _ in range(300):
        thrust = float(rng.uniform(-0.5, 4.5))
        rp = (float(rng.normal(0, 0.02)), float(rng.normal(0, 0.02)))
        without = mixer.mix(Wrench(thrust, (rp[0], rp[1], 0.0))).achieved
        with_yaw = mixer.mix(Wrench(thrust, (rp[0], rp[1], float(rng.normal(0, 0.02))))).achieved
        assert abs(with_yaw.thrust_n - thrust) <= abs(without.thrust_n - thrust) + 1e-9
        assert with_yaw.torque_frd_nm[0] == pytest.approx(without.torque_frd_nm[0], abs=1e-9)
        assert with_yaw.torque_frd_nm[1] == pytest.approx(without.torque_frd_nm[1], abs=1e-9)


def _priority_optimum(mixer: Mixer, w: Wrench) -> tuple[float, float, float]:
    """(k, s, m) by three linear programs: max roll/pitch fraction k, then the collective s nearest the
    demand, then max yaw fraction m, with every motor thrust s ct + k d + m y within the limits."""
    from scipy.optimize import linprog

    a = np.array(mixer.allocation)
    inv = np.linalg.inv(a)
    ct, d, y = inv[:, 0], inv[:, 1:3] @ np.array(w.torque_frd_nm[:2]), inv[:, 3] * w.torque_frd_nm[2]
    lo, hi = mixer.thrust_min_n, mixer.thrust_max_n

    def limits(cols: list[np.ndarray], fixed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        g = np.column_stack(cols)
        return np.vstack([g, -g]), np.concatenate([hi - fixed, fixed - lo])

    # stage 1: variables (k, s), m = 0
    a_ub, b_ub = limits([d, ct], np.zeros(4))
    k = linprog([-1.0, 0.0], A_ub=a_ub, b_ub=b_ub, bounds=[(0, 1), (None, None)]).x[0]
    # stage 2: variables (s, m, t) with t >= |s - T|
    a_ub, b_ub = limits([ct, y, np.zeros(4)], k * d)
    a_ub = np.vstack([a_ub, [1.0, 0.0, -1.0], [-1.0, 0.0, -1.0]])
    b_ub = np.concatenate([b_ub, [w.thrust_n, -w.thrust_n]])
    s = linprog([0.0, 0.0, 1.0], A_ub=a_ub, b_ub=b_ub, bounds=[(None, None), (0, 1), (0, None)]).x[0]
    # stage 3: variable m at that collective
    a_ub, b_ub = limits([y], k * d + s * ct)
    m = linprog([-1.0], A_ub=a_ub, b_ub=b_ub + 1e-12, bounds=[(0, 1)]).x[0]
    return k, s, m


def test_desaturation_matches_the_lexicographic_optimum(mixer: Mixer) -> None:
    rng = np.random.default_rng(21)
    for _ in range(60):
        w = Wrench(thrust_n=float(rng.uniform(-0.5, 4.5)),
                   torque_frd_nm=(float(rng.normal(0, 0.04)), float(rng.normal(0, 0.04)), float(rng.normal(0, 0.01))))
        k, s, m = _priority_optimum(mixer, w)
        out = mixer.mix(w).achieved
        assert out.torque_frd_nm[0] == pytest.approx(k * w.torque_frd_nm[0], abs=1e-7)
        assert out.torque_frd_nm[1] == pytest.approx(k * w.torque_frd_nm[1], abs=1e-7)
        assert out.thrust_n == pytest.approx(s, abs=1e-7)
        assert out.torque_frd_nm[2] == pytest.approx(m * w.torque_frd_nm[2], abs=1e-7)


def test_roll_pitch_beyond_authority_is_scaled_keeping_direction(mixer: Mixer, airframe: Airframe) -> None:
    demand = hover_wrench(airframe, (0.3, 0.2, 0.01))
    out = mixer.mix(demand)
    ax, ay, _ = out.achieved.torque_frd_nm
    assert out.saturation.roll and out.saturation.pitch
    assert ax / ay == pytest.approx(0.3 / 0.2, rel=1e-9)
    assert 0.0 < ax < 0.3
    # the largest roll/pitch the motors can make: one pair at max, the other at min thrust
    assert max(out.thrusts_n) == pytest.approx(mixer.thrust_max_n, rel=1e-9)
    assert min(out.thrusts_n) == pytest.approx(mixer.thrust_min_n, abs=1e-12)


def test_every_output_respects_the_limits(mixer: Mixer) -> None:
    rng = np.random.default_rng(11)
    for _ in range(500):
        w = Wrench(thrust_n=float(rng.uniform(-1.0, 5.0)),
                   torque_frd_nm=(float(rng.normal(0, 0.05)), float(rng.normal(0, 0.05)), float(rng.normal(0, 0.01))))
        out = mixer.mix(w)
        for f, c in zip(out.thrusts_n, out.commands, strict=True):
            assert mixer.thrust_min_n - 1e-12 <= f <= mixer.thrust_max_n + 1e-12
            assert 0.0 <= c <= 1.0


def test_idle_parameter_sets_the_minimum(airframe: Airframe) -> None:
    params = ParamStore(PARAMS)
    mixer = Mixer(airframe, params)
    assert min(mixer.mix(Wrench(0.0, (0.0, 0.0, 0.0))).commands) == pytest.approx(0.05)
    params.set("MOT_IDLE", 0.0)
    out = mixer.mix(Wrench(0.0, (0.0, 0.0, 0.0)))
    assert out.commands == (0.0, 0.0, 0.0, 0.0)
    assert not out.saturation.any
    params.set("MOT_IDLE", 0.2)
    out = mixer.mix(Wrench(0.0, (0.0, 0.0, 0.0)))
    assert out.commands == pytest.approx((0.2,) * 4)
    assert out.saturation.thrust_low


def test_non_finite_wrench_is_rejected(mixer: Mixer) -> None:
    with pytest.raises(MixerError, match="thrust_n=nan"):
        mixer.mix(Wrench(math.nan, (0.0, 0.0, 0.0)))
    with pytest.raises(MixerError, match="torque_frd_nm"):
        mixer.mix(Wrench(1.0, (0.0, math.inf, 0.0)))
