"""The geometric SE(3) controller (Lee et al. 2010): desired attitude, attitude error, feed-forward rates."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.control import PARAMS
from autopilot.control.geometric import GeometricController
from autopilot.model.frames import GRAVITY_M_S2, rotation_matrix_to_quat
from autopilot.model.params import ParamStore
from autopilot.model.types import TrajectoryPoint, VehicleState

G = GRAVITY_M_S2


def controller(**overrides: float) -> GeometricController:
    p = ParamStore(PARAMS)
    p.update({"NOM_DRAG_XY": 0.0, **overrides})
    return GeometricController(p)


def rd_matrix(c: GeometricController) -> np.ndarray:
    assert c.last_rd is not None
    return np.column_stack([np.array(v) for v in c.last_rd])


def test_desired_attitude_is_a_rotation_pointing_thrust_along_the_demand() -> None:
    c = controller()
    rng = np.random.default_rng(8)
    for _ in range(50):
        acc = tuple(float(a) for a in rng.normal(0, 2.0, 3))
        yaw = float(rng.uniform(-math.pi, math.pi))
        st = VehicleState(0.0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0))
        c.update(st, TrajectoryPoint(pos_ned_m=(0.0, 0.0, -5.0), acc_ned_m_s2=acc, yaw_rad=yaw), 0.002)  # type: ignore
        rd = rd_matrix(c)
        assert np.allclose(rd.T @ rd, np.eye(3), atol=1e-12)
        assert np.linalg.det(rd) == pytest.approx(1.0, abs=1e-12)
        want = np.array([acc[0], acc[1], acc[2] - G])
        tilt = math.acos(-want[2] / np.linalg.norm(want))
        if tilt < 0.6:                                        # inside the tilt limit: exact direction
            assert np.allclose(-rd[:, 2], want / np.linalg.norm(want), atol=1e-12)
        # the heading: b1d lies in the vertical plane of the commanded yaw
        heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        assert float(np.cross(rd[:, 0], heading) @ rd[:, 2]) == pytest.approx(0.0, abs=1e-12)


def test_at_the_desired_attitude_no_torque_and_exact_thrust() -> None:
    c = controller()
    sp = TrajectoryPoint(pos_ned_m=(0.0, 0.0, -5.0), acc_ned_m_s2=(1.0, -0.5, 0.3), yaw_rad=0.7)
    level = VehicleState(0.0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0))
    c.update(level, sp, 0.002)
    q = rotation_matrix_to_quat(tuple(tuple(float(v) for v in row) for row in rd_matrix(c)))  # type: ignore[arg-type]
    w = c.update(VehicleState(0.0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0), q_ned_frd=q), sp, 0.002)
    assert max(abs(t) for t in w.torque_frd_nm) < 1e-15
    assert w.thrust_n == pytest.approx(0.18 * math.sqrt(1.0 + 0.25 + (0.3 - G) ** 2), rel=1e-12)


def test_attitude_error_is_lees_e_r() -> None:
    # a pure roll error of angle a gives e_R = (sin a, 0, 0): torque -J kR sin(a) about x
    c = controller()
    a = 0.3
    st = VehicleState(0.0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0), q_ned_frd=(math.cos(a / 2), math.sin(a / 2), 0.0, 0.0))
    w = c.update(st, TrajectoryPoint(pos_ned_m=(0.0, 0.0, -5.0)), 0.002)
    kr = ParamStore(PARAMS)["GEO_KR_RP"]
    assert w.torque_frd_nm[0] == pytest.approx(-0.00025 * kr * math.sin(a), rel=1e-12)
    assert w.thrust_n == pytest.approx(0.18 * G * math.cos(a), rel=1e-12)      # f = -F_des . R e3


def test_feedforward_rates_are_the_derivative_of_the_desired_attitude() -> None:
    # with zero position gains Rd follows the setpoint alone: Om_d = vee(Rd^T dRd/dt), Om_d_dot = d/dt Om_d
    c = controller(GEO_KX=0.0, GEO_KV=0.0)
    st = VehicleState(0.0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0))

    def setpoint(t: float) -> TrajectoryPoint:
        w = 1.2
        return TrajectoryPoint(
            pos_ned_m=(0.0, 0.0, -5.0),
            acc_ned_m_s2=(-2.0 * math.cos(w * t), -2.0 * math.sin(w * t), 0.5 * math.sin(t)),
            jerk_ned_m_s3=(2.0 * w * math.sin(w * t), -2.0 * w * math.cos(w * t), 0.5 * math.cos(t)),
            snap_ned_m_s4=(2.0 * w * w * math.cos(w * t), 2.0 * w * w * math.sin(w * t), -0.5 * math.sin(t)),
            yaw_rad=0.4 * t + 0.1 * t * t, yaw_rate_rad_s=0.4 + 0.2 * t, yaw_acc_rad_s2=0.2)

    def at(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c.update(st, setpoint(t), 0.002)
        return rd_matrix(c), np.array(c.last_omega_d), np.array(c.last_omega_d_dot)

    h = 1e-5
    for t in (0.0, 0.9, 2.3):
        rd, om, om_dot = at(t)
        rp, omp, _ = at(t + h)
        rm, omm, _ = at(t - h)
        skew = rd.T @ (rp - rm) / (2 * h)
        vee = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
        assert np.allclose(om, vee, atol=1e-6)
        assert np.allclose(om_dot, (omp - omm) / (2 * h), atol=1e-5)
        assert np.linalg.norm(om) > 0.1


def test_thrust_is_never_negative_upside_down() -> None:
    c = controller()
    st = VehicleState(0.0, (0.0, 0.0, -5.0), (0.0, 0.0, 0.0), q_ned_frd=(0.0, 1.0, 0.0, 0.0))   # inverted
    w = c.update(st, TrajectoryPoint(pos_ned_m=(0.0, 0.0, -5.0)), 0.002)
    assert w.thrust_n == 0.0
    assert all(math.isfinite(t) for t in w.torque_frd_nm)
