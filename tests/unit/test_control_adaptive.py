"""The adaptive controller (paper IV): Lyapunov P, adaptation direction, projection, freezing, closed loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_control_sim import fly, hover_sim

from autopilot.control import PARAMS, ControllerError
from autopilot.control.adaptive import (
    AdaptiveController,
    closed_loop_matrix,
    lyapunov_p,
    step_neutral_rate_weights,
)
from autopilot.control.feedback_linearization import FeedbackLinearizationController
from autopilot.model.frames import GRAVITY_M_S2
from autopilot.model.params import ParamStore
from autopilot.model.types import Saturation, TrajectoryPoint, VehicleState
from autopilot.model.vehicle import Airframe

PAPER_WRONG = {"NOM_MASS": 0.05, "NOM_IYY": 0.00015, "NOM_IXX": 0.000332, "NOM_IZZ": 0.0002728}
HOVER = TrajectoryPoint(pos_ned_m=(0.0, 0.0, -10.0))


def params(**overrides: float) -> ParamStore:
    p = ParamStore(PARAMS)
    p.update(overrides)
    return p


def still(down_m: float, accel_down_m_s2: float = 0.0) -> VehicleState:
    """Level, at rest at ``down_m``, accelerometer reading an acceleration ``accel_down_m_s2`` (NED)."""
    return VehicleState(time_s=0.0, pos_ned_m=(0.0, 0.0, down_m), vel_ned_m_s=(0.0, 0.0, 0.0),
                        specific_force_frd_m_s2=(0.0, 0.0, accel_down_m_s2 - GRAVITY_M_S2))


def test_lyapunov_p_solves_eq_21_and_is_positive_definite() -> None:
    kp, kd = (25.0, 120.0, 120.0, 40.0), (9.0, 18.0, 18.0, 12.0)
    p = lyapunov_p(kp, kd, 1.0, 2.0)
    a = closed_loop_matrix(kp, kd)
    q = np.diag([1.0] * 4 + [2.0] * 4)
    assert np.allclose(a.T @ p + p @ a, -q, atol=1e-10)
    assert np.allclose(p, p.T, atol=1e-14)
    assert np.min(np.linalg.eigvalsh(p)) > 0.0
    # eq. 20's structure: [[0, I], [-Kp, -Kd]]
    assert np.array_equal(a[:4, 4:], np.eye(4)) and np.array_equal(a[4:, :4], -np.diag(kp))


def test_non_hurwitz_gains_are_rejected() -> None:
    with pytest.raises(ControllerError, match="Hurwitz"):
        lyapunov_p((0.0, 1.0, 1.0, 1.0), (1.0, 1.0, 1.0, 1.0), 1.0, 1.0)


def test_controller_exposes_the_lyapunov_matrix_of_its_gains() -> None:
    store = params()
    c = AdaptiveController(store)
    p0 = c.lyapunov_matrix
    store.set("FL_KP_Z", 36.0)
    c.update(still(-10.0), HOVER, 0.002)
    assert not np.allclose(c.lyapunov_matrix, p0)
    kp, kd = c.gains.kp4, c.gains.kd4
    a = closed_loop_matrix(kp, kd)
    q = np.diag(c.lyapunov_q)
    assert np.allclose(a.T @ c.lyapunov_matrix + c.lyapunov_matrix @ a, -q, atol=1e-10)
    assert c.lyapunov_q[4:] == step_neutral_rate_weights(kp, kd, store["ADP_Q_POS"])
    store.set("ADP_Q_AUTO", 0.0)
    c.update(still(-10.0), HOVER, 0.002)
    assert c.lyapunov_q == (store["ADP_Q_POS"],) * 4 + (store["ADP_Q_VEL"],) * 4


def test_step_neutral_weights_leave_no_net_drift_after_a_step() -> None:
    # GIVEN the linear error dynamics of one axis after a step e(0) = 1, WHEN B^T P x is integrated
    # THEN it integrates to ~0 with the step-neutral Q, and clearly not with Q = I
    from scipy.integrate import solve_ivp
    kp, kd = 25.0, 9.0

    def drift(q_vel: float) -> float:
        p = lyapunov_p((kp,) * 4, (kd,) * 4, 1.0, q_vel)
        p12, p22 = p[4, 0], p[4, 4]
        sol = solve_ivp(lambda t, y: [y[1], -kp * y[0] - kd * y[1], p12 * y[0] + p22 * y[1]], (0.0, 20.0),
                        [1.0, 0.0, 0.0], rtol=1e-10, atol=1e-12)
        return float(sol.y[2, -1])

    neutral = step_neutral_rate_weights((kp,) * 4, (kd,) * 4, 1.0)[0]
    assert neutral == pytest.approx((kd * kd - kp) / kp**2)
    assert abs(drift(neutral)) < 1e-8
    assert abs(drift(1.0)) > 0.05


def test_alpha_hat_starts_at_the_nominal_model() -> None:
    c = AdaptiveController(params(**PAPER_WRONG))
    assert c.alpha_hat == pytest.approx((0.05, 0.000332, 0.00015, 0.0002728, 0.0))


@pytest.mark.parametrize(("nom_mass", "down_m", "direction"), [
    (0.05, -9.5, +1.0),     # mass too small: sits 0.5 m low -> the estimate grows
    (0.40, -10.5, -1.0),    # mass too large: sits 0.5 m high -> the estimate shrinks
])
def test_mass_estimate_moves_the_right_way(nom_mass: float, down_m: float, direction: float) -> None:
    c = AdaptiveController(params(NOM_MASS=nom_mass))
    for _ in range(10):
        c.update(still(down_m), HOVER, 0.002)
    assert direction * (c.alpha_hat[0] - nom_mass) > 1e-4
    assert c.alpha_hat[1:4] == pytest.approx((0.00025, 0.00025, 0.00037), rel=1e-9)   # no attitude error


@pytest.mark.parametrize(("roll_rad", "direction"), [
    (-0.05, +1.0),     # behind the desired roll while accelerating toward it: more inertia than assumed
    (+0.15, -1.0),     # past it and still accelerating away: less inertia than assumed
])
def test_roll_inertia_estimate_moves_the_right_way(roll_rad: float, direction: float) -> None:
    from autopilot.model.frames import quat_from_euler
    c = AdaptiveController(params(ADP_GAM_M=1e12, ADP_GAM_MR=1e12))
    sp = TrajectoryPoint(pos_ned_m=(0.0, 0.1, -10.0))            # east error: desired roll ~ +0.06 rad
    ixx0 = c.alpha_hat[1]
    for k in range(5):                                          # roll rate rising: positive angular acceleration
        st = VehicleState(time_s=k * 0.002, pos_ned_m=(0.0, 0.0, -10.0), vel_ned_m_s=(0.0, 0.0, 0.0),
                          q_ned_frd=quat_from_euler(roll_rad, 0.0, 0.0), rate_frd_rad_s=(0.01 * k, 0.0, 0.0),
                          specific_force_frd_m_s2=(0.0, 0.0, -GRAVITY_M_S2))
        c.update(st, sp, 0.002)
    assert c.last_terms is not None
    assert direction * (c.alpha_hat[1] - ixx0) > 0.0
    assert c.alpha_hat[0] == 0.18                               # the mass row saw no reason to move


def test_adaptation_freezes_while_the_mixer_saturates() -> None:
    c = AdaptiveController(params(NOM_MASS=0.05))
    for sat in (Saturation(thrust_high=True), Saturation(roll=True), Saturation(yaw=True)):
        c.update(still(-9.0), HOVER, 0.002, sat)
        assert c.alpha_hat[0] == 0.05
    c.set_adaptation_enabled(False)
    c.update(still(-9.0), HOVER, 0.002)
    assert c.alpha_hat[0] == 0.05
    c.set_adaptation_enabled(True)
    c.update(still(-9.0), HOVER, 0.002)
    assert c.alpha_hat[0] > 0.05


def test_projection_keeps_alpha_hat_physical() -> None:
    # GIVEN absurdly fast adaptation and large errors in every channel, THEN alpha_hat never leaves the box
    store = params(ADP_GAM_M=1e-3, ADP_GAM_IXX=1e-3, ADP_GAM_IYY=1e-3, ADP_GAM_IZZ=1e-3, ADP_GAM_MR=1e-3)
    c = AdaptiveController(store)
    lo = (store["ADP_M_MIN"], store["ADP_I_MIN"], store["ADP_I_MIN"], store["ADP_I_MIN"], -store["ADP_MR_MAX"])
    hi = (store["ADP_M_MAX"], store["ADP_I_MAX"], store["ADP_I_MAX"], store["ADP_I_MAX"], store["ADP_MR_MAX"])
    rng = np.random.default_rng(99)
    seen_lo = [False] * 5
    seen_hi = [False] * 5
    for k in range(400):
        from autopilot.model.frames import quat_from_euler
        st = VehicleState(time_s=k * 0.002, pos_ned_m=tuple(rng.normal(0, 2.0, 3)),  # type: ignore[arg-type]
                          vel_ned_m_s=tuple(rng.normal(0, 2.0, 3)),  # type: ignore[arg-type]
                          q_ned_frd=quat_from_euler(*rng.normal(0, 0.3, 3)),
                          rate_frd_rad_s=tuple(rng.normal(0, 3.0, 3)),  # type: ignore[arg-type]
                          specific_force_frd_m_s2=tuple(rng.normal(0, 5.0, 3)))  # type: ignore[arg-type]
        c.update(st, HOVER, 0.002)
        for i, a in enumerate(c.alpha_hat):
            assert lo[i] <= a <= hi[i]
            seen_lo[i] |= a == lo[i]
            seen_hi[i] |= a == hi[i]
    assert all(a or b for a, b in zip(seen_lo, seen_hi, strict=True))          # the bounds were exercised
    c.reset()
    assert c.alpha_hat == pytest.approx((0.18, 0.00025, 0.00025, 0.00037, 0.0))


def test_empty_projection_box_is_rejected() -> None:
    with pytest.raises(ControllerError, match="ADP_M_MIN"):
        AdaptiveController(params(ADP_M_MIN=0.5, ADP_M_MAX=0.4))


def test_adaptation_removes_the_papers_z_error_in_closed_loop(airframe: Airframe) -> None:
    """Paper VI.B-C on the rigid-body model with motor lag: FL with the paper's wrong model sits low;
    the adaptive controller from the same wrong model converges, alpha_hat bounded throughout."""
    def final_z_error(controller, seconds: float, alphas: list | None = None) -> float:
        sim = hover_sim(airframe)
        log = fly(sim, controller, lambda t: HOVER, seconds,
                  on_step=(lambda s, o: alphas.append(controller.alpha_hat)) if alphas is not None else None)
        tail = [p[2] - HOVER.pos_ned_m[2] for p in log.pos[-1000:]]
        return sum(tail) / len(tail)

    fl_err = final_z_error(FeedbackLinearizationController(params(**PAPER_WRONG)), 8.0)
    # FL: m_hat (g + Kp e) = m g  =>  e = g (m / m_hat - 1) / Kp  (the paper's constant z error)
    assert fl_err == pytest.approx(GRAVITY_M_S2 * (0.18 / 0.05 - 1.0) / 25.0, rel=0.02)

    adaptive = AdaptiveController(params(**PAPER_WRONG))
    alphas: list = []
    ad_err = final_z_error(adaptive, 12.0, alphas)
    assert abs(ad_err) < 0.02 * abs(fl_err)
    assert adaptive.alpha_hat[0] == pytest.approx(0.18, rel=0.03)
    assert all(0.02 <= a[0] <= 1.0 and all(5e-5 <= i <= 5e-3 for i in a[1:4]) for a in alphas)
    # settling: over the last 2 s the mass estimate moves by less than 1 %
    late = [a[0] for a in alphas[-1000:]]
    assert (max(late) - min(late)) / 0.18 < 0.01
    assert math.isfinite(sum(sum(a) for a in alphas))


def test_a_setpoint_step_barely_disturbs_a_correct_estimate(airframe: Airframe) -> None:
    # GIVEN the true model, WHEN the setpoint jumps 1 m up (an error that is not a parameter error),
    # THEN m_hat stays within 20 % of the truth and is back within 1 % after 4 s
    c = AdaptiveController(params())
    masses: list[float] = []
    fly(hover_sim(airframe), c, lambda t: TrajectoryPoint(pos_ned_m=(0.0, 0.0, -11.0)), 5.0,
        on_step=lambda s, o: masses.append(c.alpha_hat[0]))
    assert max(abs(m - 0.18) for m in masses) < 0.2 * 0.18
    assert abs(masses[-1] - 0.18) < 0.01 * 0.18
