"""The feedback-linearized law (paper III): it cancels the model exactly, and its tilt map is exact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.control import PARAMS
from autopilot.control.base import NominalModel
from autopilot.control.feedback_linearization import (
    FeedbackLinearizationController,
    FLGains,
    inverse_dynamics_law,
    tilt_feedforward,
)
from autopilot.model.frames import (
    GRAVITY_M_S2,
    euler_from_quat,
    euler_rates_from_body_rates,
    quat_from_euler,
    rotate_frd_to_ned,
)
from autopilot.model.params import ParamStore
from autopilot.model.types import TrajectoryPoint, VehicleState

G = GRAVITY_M_S2


def random_case(rng: np.random.Generator) -> tuple[VehicleState, TrajectoryPoint]:
    euler = (float(rng.uniform(-0.4, 0.4)), float(rng.uniform(-0.4, 0.4)), float(rng.uniform(-3.0, 3.0)))
    st = VehicleState(time_s=0.0, pos_ned_m=tuple(rng.normal(0, 0.1, 3)), vel_ned_m_s=tuple(rng.normal(0, 0.2, 3)),
                      q_ned_frd=quat_from_euler(*euler), rate_frd_rad_s=tuple(rng.normal(0, 1.0, 3)))
    sp = TrajectoryPoint(pos_ned_m=tuple(rng.normal(0, 0.1, 3)), vel_ned_m_s=tuple(rng.normal(0, 0.2, 3)),
                         acc_ned_m_s2=tuple(rng.normal(0, 0.5, 3)), yaw_rad=float(euler[2] + rng.normal(0, 0.2)))
    return st, sp  # type: ignore[return-value]


def euler_of(st: VehicleState) -> tuple[float, float, float]:
    return euler_from_quat(st.q_ned_frd)


def test_law_cancels_the_rigid_body_model_exactly() -> None:
    """Applying u to the model (eq. 1's z row, Euler rigid body with the pendulum term) gives q_dd = v."""
    rng = np.random.default_rng(2024)
    gains = FLGains.from_params(ParamStore(PARAMS))
    alpha = (0.18, 0.00025, 0.0003, 0.00037, 0.002)                 # with a pendulum m r
    m, ixx, iyy, izz, mr = alpha
    for _ in range(50):
        st, sp = random_case(rng)
        t = inverse_dynamics_law(st, sp, gains, alpha, (0.0, 0.0, 0.0))
        phi, theta, _ = euler_of(st)
        # v of eq. 11 (the sign-fixed PD); zero jerk/snap and yaw rate here, so the tilt feed-forward is 0
        e = t.error
        v = (-sp.acc_ned_m_s2[2] - gains.kp_z * e[0] - gains.kd_z * e[4],
             -gains.kp_rp * e[1] - gains.kd_rp * e[5],
             -gains.kp_rp * e[2] - gains.kd_rp * e[6],
             -gains.kp_yaw * e[3] - gains.kd_yaw * e[7])
        assert v[0] > -0.9 * G                    # not at the law's least-upward-thrust clamp
        # vertical: m h_dd = F cos(phi) cos(theta) - m g
        h_dd = t.thrust_n * math.cos(phi) * math.cos(theta) / m - G
        assert h_dd == pytest.approx(v[0], abs=1e-9)
        # attitude: J w_dot + w x J w - m r g (sin phi, sin theta, 0) = tau ; eta_dd = d/dt W(eta) w
        p, q, r = st.rate_frd_rad_s
        tx, ty, tz = t.torque_frd_nm
        wd = ((tx - (izz - iyy) * q * r + mr * G * math.sin(phi)) / ixx,
              (ty - (ixx - izz) * r * p + mr * G * math.sin(theta)) / iyy,
              (tz - (iyy - ixx) * p * q) / izz)
        eta_d = euler_rates_from_body_rates(phi, theta, st.rate_frd_rad_s)
        h = 1e-6
        plus, minus = (euler_rates_from_body_rates(phi + s * eta_d[0], theta + s * eta_d[1],
                                                   (p + s * wd[0], q + s * wd[1], r + s * wd[2])) for s in (h, -h))
        eta_dd = tuple((a - b) / (2 * h) for a, b in zip(plus, minus, strict=True))
        for got, want in zip(eta_dd, v[1:], strict=True):
            assert got == pytest.approx(want, abs=1e-5 * max(1.0, abs(want)))


def test_at_hover_the_law_is_the_papers_diagonal_model() -> None:
    # level, no rates: tau = I v (eq. 9 with M of eq. 3), F = m (g + v_z)
    params = ParamStore(PARAMS)
    c = FeedbackLinearizationController(params, NominalModel(0.18, (0.00025, 0.0003, 0.00037)))
    st = VehicleState(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    sp = TrajectoryPoint(pos_ned_m=(0.0, 0.0, -0.1), yaw_rad=0.1)
    w = c.update(st, sp, 0.002)
    g = c.gains
    assert w.thrust_n == pytest.approx(0.18 * (G + g.kp_z * 0.1), rel=1e-12)
    assert w.torque_frd_nm[2] == pytest.approx(0.00037 * g.kp_yaw * 0.1, rel=1e-12)


def test_desired_tilt_points_the_thrust_along_the_demanded_acceleration() -> None:
    rng = np.random.default_rng(5)
    for _ in range(100):
        acc = tuple(float(a) for a in rng.normal(0, 2.0, 3))
        yaw = float(rng.uniform(-math.pi, math.pi))
        phi, _, _, theta, _, _ = tilt_feedforward(acc, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw, 0.0, 0.0)  # type: ignore
        thrust_dir = rotate_frd_to_ned(quat_from_euler(phi, theta, yaw), (0.0, 0.0, -1.0))
        want = (acc[0], acc[1], acc[2] - G)
        n = math.sqrt(sum(c * c for c in want))
        for got, w in zip(thrust_dir, want, strict=True):
            assert got == pytest.approx(w / n, abs=1e-12)


def test_tilt_feedforward_derivatives_match_finite_differences() -> None:
    # along a helix-like trajectory with yaw motion, the returned rates/accelerations are d/dt of the angles
    def traj(t: float):
        acc = (-0.8 * math.cos(1.3 * t), -0.8 * math.sin(1.3 * t), 0.3 * math.sin(0.7 * t))
        jerk = (0.8 * 1.3 * math.sin(1.3 * t), -0.8 * 1.3 * math.cos(1.3 * t), 0.3 * 0.7 * math.cos(0.7 * t))
        snap = (0.8 * 1.69 * math.cos(1.3 * t), 0.8 * 1.69 * math.sin(1.3 * t), -0.3 * 0.49 * math.sin(0.7 * t))
        yaw, yaw_d, yaw_dd = 0.5 * t + 0.2 * t * t, 0.5 + 0.4 * t, 0.4
        return tilt_feedforward(acc, jerk, snap, yaw, yaw_d, yaw_dd)

    h = 1e-5
    for t in (0.0, 0.7, 2.1):
        phi, phi_d, phi_dd, theta, theta_d, theta_dd = traj(t)
        p1, t1 = traj(t + h), traj(t - h)
        assert phi_d == pytest.approx((p1[0] - t1[0]) / (2 * h), abs=1e-7)
        assert phi_dd == pytest.approx((p1[1] - t1[1]) / (2 * h), abs=1e-6)
        assert theta_d == pytest.approx((p1[3] - t1[3]) / (2 * h), abs=1e-7)
        assert theta_dd == pytest.approx((p1[4] - t1[4]) / (2 * h), abs=1e-6)
        assert abs(phi) < 0.2 and abs(theta) < 0.2


def test_thrust_compensates_the_tilt() -> None:
    # eq. 1: holding altitude while tilted takes m g / (cos phi cos theta)
    params = ParamStore(PARAMS)
    c = FeedbackLinearizationController(params)
    st = VehicleState(0.0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0), q_ned_frd=quat_from_euler(0.2, -0.3, 0.0))
    w = c.update(st, TrajectoryPoint(pos_ned_m=(0.0, 0.0, -5.0)), 0.002)
    assert w.thrust_n == pytest.approx(0.18 * G / (math.cos(0.2) * math.cos(0.3)), rel=1e-12)


def test_nominal_drag_is_fed_forward_on_the_setpoint_velocity() -> None:
    params = ParamStore(PARAMS)
    params.set("NOM_DRAG_XY", 0.02)
    c = FeedbackLinearizationController(params)
    st = VehicleState(0.0, (0.0, 0.0, -5.0), (1.0, 0.0, 0.0))
    c.update(st, TrajectoryPoint(pos_ned_m=(0.0, 0.0, -5.0), vel_ned_m_s=(1.0, 0.0, 0.0)), 0.002)
    terms = c.last_terms
    assert terms is not None
    # flying north at 1 m/s against 0.02 N of drag: pitch down by atan(0.02 / (m g))
    assert terms.q_des[2] == pytest.approx(-math.atan2(0.02 / 0.18, G), rel=1e-9)
