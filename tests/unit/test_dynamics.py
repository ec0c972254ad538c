"""Rigid-body dynamics: RK4 stages, conservation laws, torque signs, motor lag, drag (sitl.physics.dynamics)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.model.frames import quat_from_euler
from autopilot.model.vehicle import Airframe, load_airframe
from sitl.physics.dynamics import (
    BodyState,
    DynamicsParams,
    MotorSpeeds,
    QuadDynamics,
    RotorLoads,
    invert_3x3,
    motor_speeds_after,
    rotational_energy_j,
    settle_on_ground,
)


@pytest.fixture(scope="module")
def airframe() -> Airframe:
    """The paper's airframe with the rotor aero effects off: these tests hold the rigid body and its fast path
    (the effects: tests/unit/test_plant_physics.py)."""
    af = load_airframe()
    return dataclasses.replace(af, rotor_aero=af.rotor_aero.with_effects(()))


DT_S = 0.001
NO_WIND = (0.0, 0.0, 0.0)


def level_state(down_m: float = -10.0, vel_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> BodyState:
    return (0.0, 0.0, down_m, *vel_ned_m_s, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def reference_rk4(dyn: QuadDynamics, s: BodyState, l0: RotorLoads, l1: RotorLoads, l2: RotorLoads,
                  wind: tuple[float, float, float], h: float) -> BodyState:
    """Textbook RK4 over derivative(), the reference for the inlined rk4_step."""
    f = dyn.derivative
    k1 = f(s, l0, *wind)
    k2 = f(tuple(a + 0.5 * h * b for a, b in zip(s, k1, strict=True)), l1, *wind)
    k3 = f(tuple(a + 0.5 * h * b for a, b in zip(s, k2, strict=True)), l1, *wind)
    k4 = f(tuple(a + h * b for a, b in zip(s, k3, strict=True)), l2, *wind)
    out = [a + h / 6.0 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4, strict=True)]
    n = math.sqrt(sum(v * v for v in out[6:10]))
    out[6:10] = [v / n for v in out[6:10]]
    return tuple(out)


def integrate(dyn: QuadDynamics, s: BodyState, speeds: MotorSpeeds, targets: MotorSpeeds, steps: int,
              wind: tuple[float, float, float] = NO_WIND, dt_s: float = DT_S) -> tuple[BodyState, MotorSpeeds]:
    """What the plant does in the air: held command, exact motor lag, RK4 (no ground)."""
    coefs = dyn.load_coefficients(speeds, targets)
    dh, df = dyn.motor_decays(dt_s)
    e = 1.0
    loads = dyn.loads_at(coefs, e)
    for _ in range(steps):
        half = dyn.loads_at(coefs, e * dh)
        e *= df
        end = dyn.loads_at(coefs, e)
        s = dyn.rk4_step(s, loads, half, end, wind, dt_s)
        loads = end
    return s, motor_speeds_after(speeds, targets, e)


def torque_free_params(airframe: Airframe, **changes: object) -> DynamicsParams:
    """No gravity, no drag, no thrust or drag torque: only inertia (and rotor momentum if spinning)."""
    p = DynamicsParams.from_airframe(airframe, gravity_m_s2=0.0)
    base: dict[str, object] = dict(drag_area_frd_m2=(0.0, 0.0, 0.0), rotor_drag_coefficient_n_s_per_rad_m=0.0,
                                   thrust_coefficient_n_per_rad2_s2=0.0, torque_coefficient_nm_per_rad2_s2=0.0,
                                   inertia_tensor_kg_m2=((2.5e-4, 1.0e-5, -2.0e-5), (1.0e-5, 3.1e-4, 1.5e-5),
                                                         (-2.0e-5, 1.5e-5, 4.2e-4)))
    base.update(changes)
    return dataclasses.replace(p, **base)  # type: ignore[arg-type]


# ---- the inlined RK4 is RK4 over derivative() -------------------------------------------------------

@pytest.mark.parametrize("full_inertia", [False, True])
def test_inlined_rk4_step_equals_textbook_rk4_over_derivative(airframe: Airframe, full_inertia: bool) -> None:
    # GIVEN random states, rotor speeds heading for random targets, and random wind
    params = DynamicsParams.from_airframe(airframe)
    if full_inertia:
        params = dataclasses.replace(params, inertia_tensor_kg_m2=((2.5e-4, 1e-5, -2e-5), (1e-5, 2.6e-4, 3e-6),
                                                                   (-2e-5, 3e-6, 3.7e-4)),
                                     motor_positions_frd_m=((0.06, 0.06, -0.01), (-0.06, -0.06, -0.01),
                                                            (0.06, -0.06, -0.01), (-0.06, 0.06, -0.01)))
    dyn = QuadDynamics(params)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = quat_from_euler(*rng.uniform(-1.0, 1.0, 3).tolist())
        s = (*rng.normal(0, 5, 3).tolist(), *rng.normal(0, 5, 3).tolist(), *q, *rng.normal(0, 3, 3).tolist())
        w0 = tuple(rng.uniform(0, 2500, 4).tolist())
        c = tuple(rng.uniform(0, 2500, 4).tolist())
        wind = tuple(rng.normal(0, 4, 3).tolist())
        coefs = dyn.load_coefficients(w0, c)  # type: ignore[arg-type]
        l0, l1, l2 = dyn.loads_at(coefs, 1.0), dyn.loads_at(coefs, 0.98), dyn.loads_at(coefs, 0.96)
        # WHEN one step is taken both ways
        fast = dyn.rk4_step(s, l0, l1, l2, wind, DT_S)  # type: ignore[arg-type]
        ref = reference_rk4(dyn, s, l0, l1, l2, wind, DT_S)  # type: ignore[arg-type]
        # THEN they agree to rounding
        for a, b in zip(fast, ref, strict=True):
            assert a == pytest.approx(b, rel=1e-12, abs=1e-13)


def test_diagonal_inertia_shortcut_equals_the_full_tensor_formula(airframe: Airframe) -> None:
    # GIVEN the paper's diagonal tensor, and the same tensor with a negligible product of inertia
    # (which takes the general full-tensor branch)
    diag = DynamicsParams.from_airframe(airframe)
    ixx, iyy, izz = airframe.inertia_kg_m2
    full = dataclasses.replace(diag, inertia_tensor_kg_m2=((ixx, 1e-30, 0.0), (1e-30, iyy, 0.0), (0.0, 0.0, izz)))
    d_diag, d_full = QuadDynamics(diag), QuadDynamics(full)
    s = (0.0, 0.0, -5.0, 1.0, -2.0, 0.5, *quat_from_euler(0.2, -0.1, 0.7), 3.0, -4.0, 2.0)
    loads = d_diag.rotor_loads((1500.0, 1700.0, 1600.0, 1900.0), (2000.0, 1000.0, 1600.0, 2500.0))
    # THEN both give the same derivative, gyroscopic rotor terms included
    assert d_diag.derivative(s, loads, 1.0, 2.0, 0.0) == pytest.approx(d_full.derivative(s, loads, 1.0, 2.0, 0.0),
                                                                       rel=1e-12, abs=1e-12)


def test_loads_polynomial_equals_loads_from_speeds(airframe: Airframe) -> None:
    # GIVEN a held command; the loads at time t from the polynomial in e = exp(-t/tau) ...
    dyn = QuadDynamics(DynamicsParams.from_airframe(airframe))
    w0: MotorSpeeds = (1000.0, 2000.0, 500.0, 2400.0)
    c: MotorSpeeds = (1800.0, 300.0, 2500.0, 0.0)
    e = math.exp(-0.01 / airframe.motor_time_constant_s)
    poly = dyn.loads_at(dyn.load_coefficients(w0, c), e)
    # ... equal the loads computed afresh from the speeds at t (motors still heading for c)
    direct = dyn.rotor_loads(motor_speeds_after(w0, c, e), c)
    assert poly == pytest.approx(direct, rel=1e-12, abs=1e-15)
    # and the thrust is k_f sum(w^2) / m
    w = motor_speeds_after(w0, c, e)
    assert poly[0] == pytest.approx(airframe.thrust_coefficient_n_per_rad2_s2 * sum(v * v for v in w)
                                    / airframe.mass_kg, rel=1e-12)


# ---- conservation laws --------------------------------------------------------------------------

def test_torque_free_tumbling_conserves_angular_momentum_and_energy(airframe: Airframe) -> None:
    # GIVEN an asymmetric full inertia tensor, no forces, motors off, tumbling near the intermediate axis
    params = torque_free_params(airframe)
    dyn = QuadDynamics(params)
    s: BodyState = (0.0, 0.0, -10.0, 0.0, 0.0, 0.0, *quat_from_euler(0.3, -0.2, 1.0), 0.4, 6.0, -1.5)
    off: MotorSpeeds = (0.0, 0.0, 0.0, 0.0)
    l0 = dyn.angular_momentum_ned(s, off)
    e0 = rotational_energy_j(params, (s[10], s[11], s[12]))
    # WHEN it tumbles for 10 s at 1 kHz
    s, _ = integrate(dyn, s, off, off, 10_000)
    # THEN world-frame angular momentum and rotational energy are conserved to RK4's tolerance
    l1 = dyn.angular_momentum_ned(s, off)
    e1 = rotational_energy_j(params, (s[10], s[11], s[12]))
    l_norm = math.sqrt(sum(v * v for v in l0))
    assert all(abs(a - b) < 1e-8 * l_norm for a, b in zip(l0, l1, strict=True)), (l0, l1)
    assert e1 == pytest.approx(e0, rel=1e-8)
    # and it did tumble (the rates changed a lot: not a trivial pass)
    assert abs(s[11] - 6.0) > 1.0


def test_spinning_and_accelerating_rotors_conserve_total_angular_momentum(airframe: Airframe) -> None:
    # GIVEN no forces, no aerodynamic torques, the two CCW rotors spinning up (rotor momentum grows)
    # and the body rotating: gyroscopic coupling and the spin-up reaction both act
    dyn = QuadDynamics(torque_free_params(airframe))
    s = (0.0, 0.0, -10.0, 0.0, 0.0, 0.0, *quat_from_euler(0.1, 0.2, -0.4), 2.0, -3.0, 1.0)
    w0: MotorSpeeds = (500.0, 500.0, 0.0, 0.0)
    c: MotorSpeeds = (2500.0, 2000.0, 0.0, 0.0)
    l0 = dyn.angular_momentum_ned(s, w0)
    # WHEN 0.2 s pass (several motor time constants)
    s1, w1 = integrate(dyn, s, w0, c, 200)
    # THEN body + rotor angular momentum in NED is unchanged, while the body's own share changed
    l1 = dyn.angular_momentum_ned(s1, w1)
    scale = math.sqrt(sum(v * v for v in l0))
    assert all(abs(a - b) < 1e-9 * scale for a, b in zip(l0, l1, strict=True)), (l0, l1)
    body_only0 = dyn.angular_momentum_ned(s, (0.0, 0.0, 0.0, 0.0))
    body_only1 = dyn.angular_momentum_ned(s1, (0.0, 0.0, 0.0, 0.0))
    assert max(abs(a - b) for a, b in zip(body_only0, body_only1, strict=True)) > 0.1 * scale


def test_spin_up_reaction_turns_the_body_against_the_rotor(airframe: Airframe) -> None:
    # GIVEN no drag torque (k_m = 0): only the reaction to spinning a rotor up acts about z
    params = torque_free_params(airframe, inertia_tensor_kg_m2=airframe.inertia_tensor_kg_m2)
    dyn = QuadDynamics(params)
    s = level_state()
    tau = airframe.motor_time_constant_s
    # WHEN the CCW motor 0 spins up from 1000 to 2000 rad/s
    d_up = dyn.derivative(s, dyn.rotor_loads((1000.0, 0.0, 0.0, 0.0), (2000.0, 0.0, 0.0, 0.0)), *NO_WIND)
    # THEN the body yaws clockwise (+z FRD): J dw/dt / I_zz
    expected = airframe.rotor_inertia_kg_m2 * (2000.0 - 1000.0) / tau / airframe.inertia_kg_m2[2]
    assert d_up[12] == pytest.approx(expected, rel=1e-12)
    # and spinning it down turns the body the other way; a CW motor spinning up too
    d_down = dyn.derivative(s, dyn.rotor_loads((2000.0, 0.0, 0.0, 0.0), (1000.0, 0.0, 0.0, 0.0)), *NO_WIND)
    d_cw = dyn.derivative(s, dyn.rotor_loads((0.0, 0.0, 1000.0, 0.0), (0.0, 0.0, 2000.0, 0.0)), *NO_WIND)
    assert d_down[12] == pytest.approx(-expected, rel=1e-12)
    assert d_cw[12] == pytest.approx(-expected, rel=1e-12)


# ---- each motor's torque --------------------------------------------------------------------------

# Motor order and spin from autopilot/model/airframes/quad_x_paper.toml: thrust up at (x, y) gives roll torque
# -y T and pitch torque +x T; a CCW rotor's drag torque is +z (yaw clockwise from above).
EXPECTED_SIGNS = {
    0: (-1, +1, +1),  # front right, CCW
    1: (+1, -1, +1),  # rear left, CCW
    2: (+1, +1, -1),  # front left, CW
    3: (-1, -1, -1),  # rear right, CW
}


@pytest.mark.parametrize("motor", [0, 1, 2, 3])
def test_each_motor_alone_gives_roll_pitch_yaw_of_the_right_sign(airframe: Airframe, motor: int) -> None:
    # GIVEN a level vehicle at rest, all motors steady at hover speed except one, steady 10 % faster
    dyn = QuadDynamics(DynamicsParams.from_airframe(airframe))
    w = [airframe.hover_speed_rad_s] * 4
    w[motor] *= 1.1
    speeds: MotorSpeeds = (w[0], w[1], w[2], w[3])
    # WHEN the accelerations are evaluated
    d = dyn.derivative(level_state(), dyn.rotor_loads(speeds, speeds), *NO_WIND)
    # THEN roll, pitch and yaw accelerations have the signs of the motor's position and spin
    signs = tuple(int(math.copysign(1, v)) for v in d[10:13])
    assert signs == EXPECTED_SIGNS[motor]
    assert min(abs(v) for v in d[10:13]) > 1.0  # rad/s^2: clearly nonzero
    # and the torques are r x F and k_m w^2 exactly
    hover = airframe.hover_speed_rad_s
    dt_n = airframe.thrust_coefficient_n_per_rad2_s2 * (w[motor] ** 2 - hover**2)
    x, y, _ = airframe.motors[motor].position_frd_m
    ixx, iyy, izz = airframe.inertia_kg_m2
    assert d[10] == pytest.approx(-y * dt_n / ixx, rel=1e-9)
    assert d[11] == pytest.approx(x * dt_n / iyy, rel=1e-9)
    dq_nm = airframe.torque_coefficient_nm_per_rad2_s2 * (w[motor] ** 2 - hover**2)
    assert d[12] == pytest.approx(airframe.motors[motor].yaw_sign * dq_nm / izz, rel=1e-9)


def test_equal_motors_at_hover_speed_balance_gravity_exactly(airframe: Airframe) -> None:
    dyn = QuadDynamics(DynamicsParams.from_airframe(airframe))
    w = airframe.hover_speed_rad_s
    d = dyn.derivative(level_state(), dyn.rotor_loads((w, w, w, w), (w, w, w, w)), *NO_WIND)
    assert all(abs(v) < 1e-12 for v in d)


# ---- motors --------------------------------------------------------------------------------------

def test_motor_step_reaches_63_percent_at_the_time_constant(airframe: Airframe) -> None:
    # GIVEN motors at rest, commanded to half speed at t = 0
    dyn = QuadDynamics(DynamicsParams.from_airframe(airframe))
    target = 0.5 * airframe.motor_speed_max_rad_s
    tau = airframe.motor_time_constant_s
    steps = round(tau / DT_S)
    _, w = integrate(dyn, level_state(-100.0), (0.0, 0.0, 0.0, 0.0), (target,) * 4, steps)  # type: ignore[arg-type]
    # THEN after one time constant the speed is 63.2 % of the new speed (within 1 %)
    assert w[0] / target == pytest.approx(1.0 - math.exp(-1.0), rel=0.01)
    # and (exact lag) equal to the analytic value to rounding
    assert w[0] == pytest.approx(target * (1.0 - math.exp(-steps * DT_S / tau)), rel=1e-12)


# ---- drag ------------------------------------------------------------------------------------------

def test_drag_opposes_the_air_relative_velocity(airframe: Airframe) -> None:
    dyn = QuadDynamics(DynamicsParams.from_airframe(airframe))
    w = airframe.hover_speed_rad_s
    loads = dyn.rotor_loads((w, w, w, w), (w, w, w, w))
    # moving north through still air: decelerates north
    d = dyn.derivative(level_state(vel_ned_m_s=(5.0, 0.0, 0.0)), loads, *NO_WIND)
    assert d[3] < 0.0 and abs(d[4]) < 1e-12
    # still, in a 5 m/s east wind: pushed east
    d = dyn.derivative(level_state(), loads, 0.0, 5.0, 0.0)
    assert d[4] > 0.0 and abs(d[3]) < 1e-12
    # moving with the air: no drag at all
    d = dyn.derivative(level_state(vel_ned_m_s=(3.0, -2.0, 0.5)), loads, 3.0, -2.0, 0.5)
    assert all(abs(v) < 1e-12 for v in d[3:6])
    # the magnitude: body drag 0.5 rho v^2 CdA plus rotor drag k_d sum(w) v, both along x
    d = dyn.derivative(level_state(vel_ned_m_s=(5.0, 0.0, 0.0)), loads, *NO_WIND)
    force_n = (0.5 * 1.225 * 25.0 * airframe.drag_area_frd_m2[0]
               + airframe.rotor_drag_coefficient_n_s_per_rad_m * 4 * w * 5.0)
    assert -d[3] * airframe.mass_kg == pytest.approx(force_n, rel=1e-12)


def test_vertical_body_drag_has_no_rotor_drag(airframe: Airframe) -> None:
    # rotor drag acts only in the rotor plane: a vertical climb feels body drag along z only
    dyn = QuadDynamics(DynamicsParams.from_airframe(airframe))
    off = dyn.rotor_loads((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0))
    d = dyn.derivative(level_state(vel_ned_m_s=(0.0, 0.0, 4.0)), off, *NO_WIND)
    drag_n = 0.5 * 1.225 * 16.0 * airframe.drag_area_frd_m2[2]
    assert (d[5] - 9.80665) * airframe.mass_kg == pytest.approx(-drag_n, rel=1e-12)


# ---- helpers --------------------------------------------------------------------------------------

def test_settle_on_ground_keeps_yaw_and_position_and_levels() -> None:
    q = quat_from_euler(0.3, -0.2, 2.0)
    s = (1.0, -2.0, 0.01, 1.0, 2.0, 3.0, *q, 1.0, 2.0, 3.0)
    g = settle_on_ground(s)
    assert g[:3] == (1.0, -2.0, 0.0)
    assert g[3:6] == (0.0, 0.0, 0.0) and g[10:] == (0.0, 0.0, 0.0)
    assert g[7] == 0.0 and g[8] == 0.0
    assert 2.0 * math.atan2(g[9], g[6]) == pytest.approx(math.atan2(2 * (q[0] * q[3] + q[1] * q[2]),
                                                                     1 - 2 * (q[2] ** 2 + q[3] ** 2)))


def test_invert_3x3_and_invalid_parameters(airframe: Airframe) -> None:
    m = ((2.0, 0.1, 0.0), (0.1, 3.0, 0.2), (0.0, 0.2, 4.0))
    inv = invert_3x3(m)
    for i in range(3):
        for j in range(3):
            assert sum(m[i][k] * inv[k][j] for k in range(3)) == pytest.approx(1.0 if i == j else 0.0, abs=1e-15)
    with pytest.raises(ValueError, match="singular"):
        invert_3x3(((1.0, 2.0, 3.0), (2.0, 4.0, 6.0), (0.0, 0.0, 1.0)))
    p = DynamicsParams.from_airframe(airframe)
    with pytest.raises(ValueError, match="positive definite"):
        dataclasses.replace(p, inertia_tensor_kg_m2=((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, 1.0)))
    with pytest.raises(ValueError, match="symmetric"):
        dataclasses.replace(p, inertia_tensor_kg_m2=((1.0, 0.5, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))
    with pytest.raises(ValueError, match="mass_kg"):
        dataclasses.replace(p, mass_kg=0.0)
