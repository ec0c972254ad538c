"""The plant's equations held to an independent formulation, so a neglected term cannot hide (issue 14).

- :func:`reference_derivative`: Newton-Euler written here with numpy, rotor by rotor (hub air velocity
  ``v_i = R^T (v - wind) + w x r_i``, forces at the hubs, ``r_i x F_i``), from the formulas of
  :class:`autopilot.model.vehicle.RotorAero`; both integration paths of :mod:`sitl.physics.dynamics`
  (the fast one, all effects off; the per-rotor aero one) must give its derivative.
- The yaw step against its closed form (the hub-velocity rotor drag is the yaw damping).
- Each effect's formula, evaluated here, against the plant's derivative and the plant's behaviour.
The momentum and energy checks are in ``tests/unit/test_dynamics.py``.
"""

from __future__ import annotations

import dataclasses
import math
from itertools import combinations

import numpy as np
import pytest

from autopilot.model.frames import GRAVITY_M_S2, quat_from_euler
from autopilot.model.vehicle import AERO_EFFECTS, Airframe, RotorAero, load_airframe
from sitl.physics.aero import (
    flapping_force_n,
    flapping_moment_nm,
    ground_effect_ratio,
    h_force_coefficient,
    rotor_thrust_n,
)
from sitl.physics.dynamics import DynamicsParams, QuadDynamics
from sitl.physics.plant import Plant, PlantConfig

ALL_EFFECT_SETS = [c for n in range(len(AERO_EFFECTS) + 1) for c in combinations(AERO_EFFECTS, n)]
FRAME_USEC = 2000


@pytest.fixture(scope="module")
def airframe() -> Airframe:
    """The paper's airframe with a nonzero flapping moment, so every term of the model is exercised."""
    af = load_airframe()
    return dataclasses.replace(af, rotor_aero=dataclasses.replace(
        af.rotor_aero, flapping_moment_coefficient_nm_s_per_rad_m=2.0e-8))


def params_with(airframe: Airframe, effects: tuple[str, ...], **changes: object) -> DynamicsParams:
    p = DynamicsParams.from_airframe(airframe, rotor_aero=airframe.rotor_aero.with_effects(effects))
    return dataclasses.replace(p, **changes)  # type: ignore[arg-type]


# ---- the independent formulation --------------------------------------------------------------------

def rotation_frd_to_ned(q: tuple[float, ...]) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def reference_derivative(p: DynamicsParams, s: tuple[float, ...], speeds: np.ndarray, speed_rates: np.ndarray,
                         wind_ned: np.ndarray) -> np.ndarray:
    """d(state)/dt by Newton-Euler, rotor by rotor, every vector explicit."""
    aero: RotorAero = p.rotor_aero
    rot = rotation_frd_to_ned(s[6:10])
    omega = np.array(s[10:13])
    v_air = rot.T @ (np.array(s[3:6]) - wind_ned)
    ez = np.array([0.0, 0.0, 1.0])
    force = -0.5 * p.air_density_kg_m3 * np.linalg.norm(v_air) * np.array(p.drag_area_frd_m2) * v_air
    moment = np.zeros(3)
    h_rotors = np.zeros(3)
    for r_i, sign, w, w_dot in zip(np.array(p.motor_positions_frd_m), p.motor_yaw_signs, speeds, speed_rates,
                                   strict=True):
        v_i = v_air + np.cross(omega, r_i)
        v_perp = v_i - v_i[2] * ez
        own = p.thrust_coefficient_n_per_rad2_s2 * w**2  # the rotor's own thrust, T'
        if aero.inflow:
            own += aero.inflow_coefficient_n_s_per_rad_m * w * v_i[2]
        lift = aero.translational_lift_coefficient_n_s2_per_m2 * float(v_perp @ v_perp) if aero.inflow else 0.0
        ratio = 1.0
        if aero.ground_effect:
            hub_height = aero.rotor_height_landed_m - (s[2] + (rot @ r_i)[2]) + r_i[2]
            z_min = aero.rotor_radius_m / 4.0 / math.sqrt(1.0 - 1.0 / aero.ground_effect_ratio_max)
            ratio = (aero.ground_effect_ratio_max if hub_height <= z_min
                     else 1.0 / (1.0 - (aero.rotor_radius_m / (4.0 * hub_height)) ** 2))
        k_d = p.rotor_drag_coefficient_n_s_per_rad_m
        if aero.flapping:  # the tilted disc's share of the identified rotor drag
            k_d -= p.thrust_coefficient_n_per_rad2_s2 * aero.flapping_tilt_per_advance_ratio / aero.rotor_radius_m
        f_i = -max(ratio * (own + lift), 0.0) * ez - k_d * w * v_perp
        m_i = sign * p.torque_coefficient_nm_per_rad2_s2 * w**2 * ez
        if aero.flapping:
            speed = float(np.linalg.norm(v_perp))
            tilt = aero.flapping_tilt_per_advance_ratio * speed / (w * aero.rotor_radius_m)  # a_flap mu
            f_i += max(ratio * own, 0.0) * tilt * -v_perp / max(speed, 1e-300)
            m_i += aero.flapping_moment_coefficient_nm_s_per_rad_m * w * np.cross(ez, v_perp)
        force += f_i
        moment += np.cross(r_i, f_i) + m_i
        h_rotors += -p.rotor_inertia_kg_m2 * sign * w * ez
        moment += p.rotor_inertia_kg_m2 * sign * w_dot * ez  # -d(h_rotor)/dt
    inertia = np.array(p.inertia_tensor_kg_m2)
    omega_dot = np.linalg.solve(inertia, moment - np.cross(omega, inertia @ omega + h_rotors))
    accel = rot @ force / p.mass_kg + np.array([0.0, 0.0, p.gravity_m_s2])
    qw, qx, qy, qz = s[6:10]
    px, py, pz = omega
    q_dot = 0.5 * np.array([-qx * px - qy * py - qz * pz, qw * px + qy * pz - qz * py,
                            qw * py - qx * pz + qz * px, qw * pz + qx * py - qy * px])
    return np.concatenate([s[3:6], accel, q_dot, omega_dot])


def random_case(rng: np.random.Generator, airframe: Airframe) -> tuple[tuple[float, ...], tuple[float, ...],
                                                                         tuple[float, ...], np.ndarray]:
    q = quat_from_euler(*rng.uniform(-0.8, 0.8, 3).tolist())
    down = float(rng.choice([-0.05, -0.01, -0.3, -5.0]))  # near the ground too (ground effect, its guard)
    s = (*rng.normal(0, 3, 2).tolist(), down, *rng.normal(0, 4, 3).tolist(), *q, *rng.normal(0, 3, 3).tolist())
    w0 = tuple(rng.uniform(300, 2500, 4).tolist())
    c = tuple(rng.uniform(0, 2500, 4).tolist())
    return s, w0, c, rng.normal(0, 3, 3)


@pytest.mark.parametrize("effects", ALL_EFFECT_SETS, ids=lambda e: "+".join(e) or "none")
@pytest.mark.parametrize("offset_hubs", [False, True])
def test_derivative_equals_the_rotor_by_rotor_newton_euler_reference(airframe: Airframe, effects: tuple[str, ...],
                                                                     offset_hubs: bool) -> None:
    # GIVEN random states (near the ground too), rotor speeds heading for random targets, random wind;
    # hubs in the centre-of-mass plane (the paper's vehicle) or above it with a full inertia tensor
    changes: dict[str, object] = {}
    if offset_hubs:
        changes = dict(motor_positions_frd_m=((0.06, 0.06, -0.02), (-0.06, -0.06, -0.02), (0.06, -0.06, -0.02),
                                              (-0.06, 0.06, -0.02)),
                       inertia_tensor_kg_m2=((2.5e-4, 1e-5, -2e-5), (1e-5, 2.6e-4, 3e-6), (-2e-5, 3e-6, 3.7e-4)))
    p = params_with(airframe, effects, **changes)
    dyn = QuadDynamics(p)
    assert dyn.aero_path == bool(effects)
    rng = np.random.default_rng(14)
    tau = p.motor_time_constant_s
    for _ in range(40):
        s, w0, c, wind = random_case(rng, airframe)
        e = 0.9
        loads = dyn.loads_at(dyn.load_coefficients(w0, c), e)  # type: ignore[arg-type]
        speeds = np.array(c) + (np.array(w0) - np.array(c)) * e
        rates = -(np.array(w0) - np.array(c)) * e / tau
        # WHEN the plant's derivative and the reference are evaluated
        got = np.array(dyn.derivative(s, loads, *wind.tolist()))
        want = reference_derivative(p, s, speeds, rates, wind)
        # THEN they agree to rounding, every component
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)


def test_fast_path_and_aero_path_integrate_the_same_model(airframe: Airframe) -> None:
    # GIVEN the aero path with every effect's coefficient zero (but switched on), and the fast path
    off = params_with(airframe, ())
    zero = dataclasses.replace(airframe.rotor_aero.with_effects(AERO_EFFECTS), rotor_height_landed_m=1e6,
                               inflow_coefficient_n_s_per_rad_m=0.0, translational_lift_coefficient_n_s2_per_m2=0.0,
                               flapping_tilt_per_advance_ratio=0.0, flapping_moment_coefficient_nm_s_per_rad_m=0.0)
    fast, slow = QuadDynamics(off), QuadDynamics(dataclasses.replace(off, rotor_aero=zero))
    assert slow.aero_path and not fast.aero_path
    s = (0.0, 0.0, -20.0, 2.0, -1.0, 0.5, *quat_from_euler(0.2, -0.3, 1.0), 1.5, -2.0, 3.0)
    # WHEN both fly 0.5 s of a held uneven command in wind
    out = []
    for dyn in (fast, slow):
        coefs = dyn.load_coefficients((1500.0, 1800.0, 1600.0, 1700.0), (2000.0, 1200.0, 1900.0, 1400.0))
        dh, df = dyn.motor_decays(0.001)
        st, e = s, 1.0
        for _ in range(500):
            l0, l1 = dyn.loads_at(coefs, e), dyn.loads_at(coefs, e * dh)
            e *= df
            st = dyn.rk4_step(st, l0, l1, dyn.loads_at(coefs, e), (1.0, 2.0, 0.0), 0.001)
        out.append(st)
    # THEN the states agree to rounding (1e-6 of the 1e-6 ground-effect ratio left at 1e6 m aside)
    np.testing.assert_allclose(out[0], out[1], rtol=1e-9, atol=1e-9)


# ---- yaw damping: the closed form -------------------------------------------------------------------

@pytest.mark.parametrize("effects", [(), AERO_EFFECTS], ids=["no-effects", "all-effects"])
def test_held_yaw_torque_step_levels_off_at_the_closed_form_rate_and_time_constant(
        airframe: Airframe, effects: tuple[str, ...]) -> None:
    """Open loop, level, at rest in still air high above the ground; from t = 0 the CCW rotors turn at
    ``(1 + d) w_h`` and the CW rotors at ``(1 - d) w_h`` (already there: a held torque step, no motor lag).

    Closed form for this model: about z only the rotors' drag torques and the yaw part of the rotor drag act
    (no roll or pitch: the diagonal pairs are equal; the gyroscopic and Euler terms vanish with p = q = 0),
    so ``I_zz dr/dt = tau_z - D r`` with ``tau_z = k_m sum(s_i w_i^2)`` and
    ``D = k_d sum(w_i |r_i|^2)``: the hub of rotor i moves at ``r |r_i|`` tangentially, its rotor drag
    ``k_d w_i r |r_i|`` acts on the arm ``|r_i|``. Hence ``r(t) = (tau_z / D) (1 - exp(-t D / I_zz))``: the
    steady rate ``tau_z / D`` and the time constant ``I_zz / D``. With the effects on the same to first order:
    the flapping tilt's share of ``k_d`` follows the thrust, which is ``k_f w_i^2`` here up to ``k_h (r |r_i|)^2``
    (2e-5 of it) and the slow climb's inflow; ground effect (1 + 6e-7 at 100 m), inflow and translational lift
    change every rotor's thrust alike and leave yaw alone.
    """
    # GIVEN a 1 % differential yaw command held at hover speed (the open-loop cross-check)
    aero = airframe.rotor_aero.with_effects(effects)
    w_h, d = airframe.hover_speed_rad_s, 0.01
    speeds = tuple(w_h * (1.0 + d * m.yaw_sign) for m in airframe.motors)
    cfg = PlantConfig(noise=False, initial_pos_ned_m=(0.0, 0.0, -100.0), initial_motor_speeds_rad_s=speeds,
                      aero_effects=effects)  # type: ignore[arg-type]
    plant = Plant(airframe, cfg, np.random.default_rng(0))
    commands = [airframe.speed_to_command(w) for w in speeds]
    assert aero.enabled == effects
    k_d = airframe.rotor_drag_coefficient_n_s_per_rad_m
    damping = k_d * sum(w * (m.position_frd_m[0] ** 2 + m.position_frd_m[1] ** 2)
                        for w, m in zip(speeds, airframe.motors, strict=True))
    tau_z = airframe.torque_coefficient_nm_per_rad2_s2 * sum(m.yaw_sign * w * w
                                                              for w, m in zip(speeds, airframe.motors, strict=True))
    r_ss, t_c = tau_z / damping, airframe.inertia_kg_m2[2] / damping
    # WHEN it is held for six time constants
    times, rates = [], []
    for _ in range(round(6.0 * t_c / (FRAME_USEC * 1e-6))):
        plant.step(commands, True, FRAME_USEC)
        times.append(plant.time_s)
        rates.append(plant.state.rate_frd_rad_s[2])
    r = np.array(rates)
    t = np.array(times)
    # THEN the rate levels off at tau_z / D (the cross-check model's ~103 deg/s without the effects) ...
    assert r[-1] == pytest.approx(r_ss * (1.0 - math.exp(-6.0)), rel=0.01)
    # ... with the time constant I_zz / D: the time to 1 - 1/e of the steady rate, within 5 %
    t_63 = float(np.interp(1.0 - math.exp(-1.0), r / r_ss, t))
    assert t_63 == pytest.approx(t_c, rel=0.05)
    # and the whole response is the closed form (no other torque about z)
    np.testing.assert_allclose(r, r_ss * (1.0 - np.exp(-t / t_c)), rtol=0.0, atol=1e-3 * r_ss)
    # no roll or pitch appeared
    assert max(abs(v) for v in plant.state.rate_frd_rad_s[:2]) < 1e-9
    if not effects:
        assert math.degrees(r_ss) == pytest.approx(103.0, abs=1.0) and t_c == pytest.approx(2.4, abs=0.1)


# ---- each effect's formula -----------------------------------------------------------------------------

def test_ground_effect_ratio_is_cheeseman_bennett_with_a_continuous_guard() -> None:
    r = 0.0318
    # the formula: z = R gives 16 / 15, z = R / 2 gives 4 / 3; far away 1
    assert ground_effect_ratio(r, r, 1.4) == pytest.approx(16.0 / 15.0, rel=1e-14)
    assert ground_effect_ratio(r / 2.0, r, 1.5) == pytest.approx(4.0 / 3.0, rel=1e-14)
    assert ground_effect_ratio(100.0, r, 1.4) == pytest.approx(1.0, abs=1e-6)
    # the guard: held at ratio_max below the height where the formula reaches it, continuous there
    z_min = r / 4.0 / math.sqrt(1.0 - 1.0 / 1.4)
    assert ground_effect_ratio(z_min * (1.0 + 1e-9), r, 1.4) == pytest.approx(1.4, rel=1e-7)
    assert ground_effect_ratio(z_min * 0.5, r, 1.4) == 1.4
    assert ground_effect_ratio(r / 4.0, r, 1.4) == 1.4 and ground_effect_ratio(-1.0, r, 1.4) == 1.4
    # and monotonic
    zs = np.linspace(0.0, 0.5, 400)
    assert all(np.diff([ground_effect_ratio(float(z), r, 1.4) for z in zs]) <= 0.0)


def test_ground_effect_raises_the_hover_thrust_by_the_formula(airframe: Airframe) -> None:
    # GIVEN level rotors at hover speed, still air, at rest 5 cm above the landed position
    dyn = QuadDynamics(params_with(airframe, ("ground_effect",)))
    aero = dyn.params.rotor_aero
    w = airframe.hover_speed_rad_s
    loads = dyn.rotor_loads((w, w, w, w), (w, w, w, w))
    for down in (-0.05, -0.5, 0.0):
        s = (0.0, 0.0, down, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        # WHEN the acceleration is evaluated
        a_down = dyn.derivative(s, loads, 0.0, 0.0, 0.0)[5]
        # THEN thrust = weight times 1 / (1 - (R / 4 z)^2) at the hub height z = h_landed - down
        z = aero.rotor_height_landed_m - down
        ratio = 1.0 / (1.0 - (aero.rotor_radius_m / (4.0 * z)) ** 2)
        assert -a_down + GRAVITY_M_S2 == pytest.approx(GRAVITY_M_S2 * ratio, rel=1e-12)
    assert ratio > 1.1  # at the landed height: 11 % more thrust


def test_ground_effect_lifts_off_below_weight_and_cushions_the_landing(airframe: Airframe) -> None:
    # GIVEN on the ground, armed at 95 % of the weight's thrust (out of ground effect)
    c = airframe.thrust_to_command(0.95 * airframe.weight_n / 4)
    heights = {}
    for effects in ((), ("ground_effect",)):
        plant = Plant(airframe, PlantConfig(noise=False, aero_effects=effects), np.random.default_rng(0))
        for _ in range(500):
            plant.step([c] * 4, True, FRAME_USEC)
        heights[effects] = -plant.state.pos_ned_m[2]
    # THEN without ground effect it stays landed; with it (11 % more thrust at the ground) it lifts off and
    # floats where 0.95 / (1 - (R / 4 z)^2) = 1, i.e. z = R / (4 sqrt(0.05)), about 1.3 cm above the landed height
    assert heights[()] == 0.0
    aero = airframe.rotor_aero
    z_eq = aero.rotor_radius_m / (4.0 * math.sqrt(0.05)) - aero.rotor_height_landed_m
    assert 0.0 < heights[("ground_effect",)] < 3.0 * z_eq + 0.01


def test_inflow_formula_climb_descent_and_translational_lift(airframe: Airframe) -> None:
    aero = airframe.rotor_aero.with_effects(("inflow",))
    kf, w = airframe.thrust_coefficient_n_per_rad2_s2, 1800.0
    base = kf * w * w
    # climbing 2 m/s (hub moving up: v_z = -2 FRD): k_z w v less thrust; descending: more
    assert rotor_thrust_n(kf, w, (0.0, 0.0, -2.0), aero, 10.0) == pytest.approx(
        base - aero.inflow_coefficient_n_s_per_rad_m * w * 2.0, rel=1e-14)
    assert rotor_thrust_n(kf, w, (0.0, 0.0, 2.0), aero, 10.0) > base
    # in-plane 3 m/s: k_h v^2 more thrust (translational lift), whatever the direction
    lift = base + aero.translational_lift_coefficient_n_s2_per_m2 * 9.0
    assert rotor_thrust_n(kf, w, (3.0, 0.0, 0.0), aero, 10.0) == pytest.approx(lift, rel=1e-14)
    assert rotor_thrust_n(kf, w, (0.0, -3.0, 0.0), aero, 10.0) == pytest.approx(lift, rel=1e-14)
    # never negative; off: exactly k_f w^2
    assert rotor_thrust_n(kf, 10.0, (0.0, 0.0, -100.0), aero, 10.0) == 0.0
    assert rotor_thrust_n(kf, w, (3.0, 1.0, -2.0), aero.with_effects(()), 10.0) == base


def test_inflow_damps_a_vertical_speed_in_the_plant(airframe: Airframe) -> None:
    # GIVEN hover speed, climbing at 1 m/s through still air
    w = airframe.hover_speed_rad_s
    s = (0.0, 0.0, -10.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    dyn_on, dyn_off = (QuadDynamics(params_with(airframe, e)) for e in (("inflow",), ()))
    d_on = dyn_on.derivative(s, dyn_on.rotor_loads((w,) * 4, (w,) * 4), 0.0, 0.0, 0.0)  # type: ignore[arg-type]
    d_off = dyn_off.derivative(s, dyn_off.rotor_loads((w,) * 4, (w,) * 4), 0.0, 0.0, 0.0)  # type: ignore[arg-type]
    # THEN the climb loses 4 k_z w (1 m/s) of thrust: a downward acceleration of that over m
    k_z = airframe.rotor_aero.inflow_coefficient_n_s_per_rad_m
    assert d_on[5] - d_off[5] == pytest.approx(4 * k_z * w / airframe.mass_kg, rel=1e-12)


def test_flapping_tilts_the_thrust_back_and_pitches_the_nose_up(airframe: Airframe) -> None:
    aero = airframe.rotor_aero.with_effects(("flapping",))
    kf, w, v = airframe.thrust_coefficient_n_per_rad2_s2, 1800.0, (4.0, -1.0, 0.5)
    # the formula: tilt a_flap mu away from v_perp, mu = |v_perp| / (w R); force -T tilt v_perp / |v_perp|
    speed = math.hypot(v[0], v[1])
    tilt = aero.flapping_tilt_per_advance_ratio * speed / (w * aero.rotor_radius_m)
    fx, fy, fz = flapping_force_n(kf, w, v, aero, 10.0)
    assert (fx, fy) == pytest.approx((-kf * w * w * tilt * v[0] / speed, -kf * w * w * tilt * v[1] / speed),
                                     rel=1e-12)
    assert fz == 0.0 and flapping_force_n(kf, 0.0, v, aero, 10.0) == (0.0, 0.0, 0.0)
    # the tilted thrust follows the thrust: in ground effect by its ratio, descending with the inflow's
    ratio = ground_effect_ratio(0.03, aero.rotor_radius_m, aero.ground_effect_ratio_max)
    ge = aero.with_effects(("flapping", "ground_effect"))
    assert flapping_force_n(kf, w, v, ge, 0.03)[0] == pytest.approx(ratio * fx, rel=1e-12)
    both = aero.with_effects(("flapping", "inflow"))
    own = kf * w * w + aero.inflow_coefficient_n_s_per_rad_m * w * v[2]
    assert flapping_force_n(kf, w, v, both, 10.0)[0] == pytest.approx(fx * own / (kf * w * w), rel=1e-12)
    # the split of the identified rotor drag: the H-force keeps k_d - k_f a_flap / R
    k_d = airframe.rotor_drag_coefficient_n_s_per_rad_m
    assert h_force_coefficient(k_d, kf, aero) == pytest.approx(
        k_d - kf * aero.flapping_tilt_per_advance_ratio / aero.rotor_radius_m, rel=1e-14)
    assert h_force_coefficient(k_d, kf, aero.with_effects(())) == k_d
    # the stiff hub's moment k_flap w (z x v_perp)
    mx, my, mz = flapping_moment_nm(w, v, aero)
    k = aero.flapping_moment_coefficient_nm_s_per_rad_m * w
    assert (mx, my, mz) == pytest.approx((-k * v[1], k * v[0], 0.0), rel=1e-14)
    assert flapping_force_n(kf, w, v, aero.with_effects(()), 10.0) == (0.0, 0.0, 0.0)


def test_flapping_in_the_plant_keeps_the_identified_drag_and_pitches_up_flying_forward(airframe: Airframe) -> None:
    # GIVEN level flight north at 5 m/s through still air, rotors at hover speed
    h = airframe.hover_speed_rad_s
    out = {}
    for down in (-10.0, 0.0):
        s = (0.0, 0.0, down, 5.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        for e in (("flapping",), (), ("flapping", "ground_effect"), ("ground_effect",)):
            dyn = QuadDynamics(params_with(airframe, e))
            out[down, e] = dyn.derivative(s, dyn.rotor_loads((h,) * 4, (h,) * 4), 0.0, 0.0, 0.0)  # type: ignore[arg-type]
    # THEN out of ground effect the in-plane drag is the identified k_d's (the tilt is part of it) ...
    assert out[-10.0, ("flapping",)][3] == pytest.approx(out[-10.0, ()][3], rel=1e-12)
    # ... the stiff-hub moment pitches the nose up (+q), none without flapping
    aero = airframe.rotor_aero
    expected_q = 4 * aero.flapping_moment_coefficient_nm_s_per_rad_m * h * 5.0 / airframe.inertia_kg_m2[1]
    assert out[-10.0, ("flapping",)][11] == pytest.approx(expected_q, rel=1e-12) and expected_q > 0.0
    assert out[-10.0, ()][11] == pytest.approx(0.0, abs=1e-12)
    # ... and on the ground plane (11 % more thrust) the tilted thrust decelerates by that much more
    ratio = ground_effect_ratio(aero.rotor_height_landed_m, aero.rotor_radius_m, aero.ground_effect_ratio_max)
    tilt_decel = 4 * airframe.thrust_coefficient_n_per_rad2_s2 * h * aero.flapping_tilt_per_advance_ratio \
        / aero.rotor_radius_m * 5.0 / airframe.mass_kg
    assert out[0.0, ("ground_effect",)][3] - out[0.0, ("flapping", "ground_effect")][3] == pytest.approx(
        (ratio - 1.0) * tilt_decel, rel=1e-9)


def test_plant_config_names_the_effects_and_checks_them(airframe: Airframe) -> None:
    with pytest.raises(ValueError, match="aero_effects"):
        PlantConfig(aero_effects=("ground",))
    with pytest.raises(ValueError, match="aero_effects"):
        PlantConfig(aero_effects="inflow")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="initial_vel_ned_m_s must be zero when starting on the ground"):
        PlantConfig(initial_vel_ned_m_s=(1.0, 0.0, 0.0))
    moving = Plant(airframe, PlantConfig(initial_pos_ned_m=(0.0, 0.0, -5.0), initial_vel_ned_m_s=(1.0, -2.0, 0.5)),
                   np.random.default_rng(0))
    assert moving.state.vel_ned_m_s == (1.0, -2.0, 0.5)
    bare = dataclasses.replace(airframe, rotor_aero=RotorAero.unavailable())
    with pytest.raises(ValueError, match=r"no \[aero_effects\] table"):
        Plant(bare, PlantConfig(aero_effects=("inflow",)), np.random.default_rng(0))
    plant = Plant(airframe, PlantConfig(aero_effects=("inflow", "flapping")), np.random.default_rng(0))
    assert plant.dynamics.params.rotor_aero.enabled == ("inflow", "flapping")
    assert Plant(bare, PlantConfig(), np.random.default_rng(0)).dynamics.aero_path is False
