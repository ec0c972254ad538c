"""Rotor aerodynamics per rotor: ground effect, induced inflow and translational lift, blade flapping (pure).

The effects and their sources are described once, in :class:`autopilot.model.vehicle.RotorAero`; the formulas
are here, as plain functions (:func:`ground_effect_ratio`, :func:`rotor_thrust_n`, :func:`flapping_force_n`,
:func:`flapping_moment_nm`) that the dynamics and the tests both use.

When any effect is switched on, :class:`sitl.physics.dynamics.QuadDynamics` integrates with :func:`build_aero`
instead of its fast path: the thrust then depends on the state (height, hub airspeeds), so it is no longer a
polynomial in the motor lag alone. The loads of this path are the rotor speeds themselves (see
:data:`SpeedLoads`); each stage evaluates every rotor at its hub. With every effect off the two paths are
the same model (``tests/unit/test_plant_physics.py`` holds them equal).

Per rotor ``i`` at hub ``r_i`` (FRD) turning at ``w_i``, with the hub's air velocity ``v_i = v_air + w x r_i``
(FRD; ``v_i,z`` > 0 moving down through the air, i.e. a descent):

- thrust along -z FRD: ``T_i = g_i (k_f w_i^2 + k_z w_i v_i,z + k_h (v_i,x^2 + v_i,y^2))``, not below 0;
  ``g_i`` the ground-effect ratio at the hub's height (1 when off), ``k_z``, ``k_h`` 0 when inflow is off;
- in-plane force ``-k_d w_i (v_i,x, v_i,y)`` (the identified, lumped rotor drag) with flapping off; with it on,
  the H-force ``-(k_d - k_f a_flap / R) w_i v_perp`` plus the tilted disc's ``-T'_i a_flap v_perp / (w_i R)``,
  ``T'_i = g_i max(0, k_f w_i^2 + k_z w_i v_i,z)`` (the rotor's own thrust; translational lift, second order in
  mu, left out): at ``T'_i = k_f w_i^2`` the same total, so the identified drag is kept, and the tilt part
  follows the thrust (ground effect, climb and descent) as a tilted thrust vector does;
- moments: ``r_i x F_i``, the drag torque ``yaw_sign_i k_m w_i^2`` about +z, the flapping hub moment
  ``k_flap w_i (-v_i,y, v_i,x, 0)``; the spin-up reaction and the gyroscopic terms as in the fast path.

Ground effect height: the hub height above the ground plane (down = 0) is
``h_i = h_landed - down - (R r_i)_down + z_i``, so ``h_landed`` when the vehicle rests level; a tilted vehicle
sees more thrust on its low side.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from autopilot.model.frames import Vec3
from autopilot.model.vehicle import RotorAero

if TYPE_CHECKING:  # the dynamics import this module
    from sitl.physics.dynamics import DynamicsParams

SpeedLoads = tuple[float, ...]
"""The loads of the aero path: (w_0..w_3 (rad/s), d_0 e..d_3 e (rad/s)) with ``w_i = c_i + d_i e``: the rotor
speeds and their distance from the commanded speeds (``dw_i/dt = -d_i e / tau_m``)."""
State = tuple[float, ...]
AeroFns = tuple[Callable[[State, SpeedLoads, float, float, float], State],
                Callable[[State, SpeedLoads, SpeedLoads, SpeedLoads, Vec3, float], State]]


def ground_effect_ratio(height_m: float, rotor_radius_m: float, ratio_max: float) -> float:
    """Cheeseman & Bennett (1955): ``T / T_inf = 1 / (1 - (R / 4 z)^2)``, at most ``ratio_max``.

    The formula grows without bound as ``z -> R / 4``; below the height where it reaches ``ratio_max``
    (and at or below the ground) the ratio is held there, so it is continuous in ``z``.
    """
    c = (0.25 * rotor_radius_m) ** 2
    h_min = math.sqrt(c / (1.0 - 1.0 / ratio_max)) if ratio_max > 1.0 else math.inf
    if height_m <= h_min:
        return ratio_max
    return 1.0 / (1.0 - c / (height_m * height_m))


def rotor_thrust_n(k_f: float, speed_rad_s: float, hub_air_vel_frd_m_s: Vec3, aero: RotorAero,
                   height_m: float) -> float:
    """One rotor's thrust (N, along -z FRD) with the effects of ``aero`` that are switched on."""
    vx, vy, vz = hub_air_vel_frd_m_s
    w = speed_rad_s
    t = k_f * w * w
    if aero.inflow:
        t += aero.inflow_coefficient_n_s_per_rad_m * w * vz + aero.translational_lift_coefficient_n_s2_per_m2 * (
            vx * vx + vy * vy)
    if aero.ground_effect:
        t *= ground_effect_ratio(height_m, aero.rotor_radius_m, aero.ground_effect_ratio_max)
    return max(0.0, t)


def h_force_coefficient(k_d: float, k_f: float, aero: RotorAero) -> float:
    """The H-force part of the identified rotor drag ``k_d``: all of it with flapping off, else
    ``k_d - k_f a_flap / R`` (the rest is the tilted disc's, :func:`flapping_force_n`)."""
    return k_d - k_f * aero.flapping_tilt_per_advance_ratio / aero.rotor_radius_m if aero.flapping else k_d


def flapping_force_n(k_f: float, speed_rad_s: float, hub_air_vel_frd_m_s: Vec3, aero: RotorAero,
                     height_m: float) -> Vec3:
    """The in-plane part of the thrust ``T'`` of a disc tilted by ``a_flap mu`` away from the in-plane airspeed:
    ``-T' (a_flap mu) v_perp / |v_perp|`` with ``mu = |v_perp| / (w R)``, i.e. ``-(T' / w) (a_flap / R) v_perp``
    (N, FRD), ``T' = g max(0, k_f w^2 + k_z w v_z)`` (ground effect and inflow as switched); zero when flapping
    is off or the rotor stands still."""
    w = speed_rad_s
    if not aero.flapping or w <= 0.0:
        return (0.0, 0.0, 0.0)
    per_w = k_f * w + (aero.inflow_coefficient_n_s_per_rad_m * hub_air_vel_frd_m_s[2] if aero.inflow else 0.0)
    if aero.ground_effect:
        per_w *= ground_effect_ratio(height_m, aero.rotor_radius_m, aero.ground_effect_ratio_max)
    k = max(0.0, per_w) * aero.flapping_tilt_per_advance_ratio / aero.rotor_radius_m
    return (-k * hub_air_vel_frd_m_s[0], -k * hub_air_vel_frd_m_s[1], 0.0)


def flapping_moment_nm(speed_rad_s: float, hub_air_vel_frd_m_s: Vec3, aero: RotorAero) -> Vec3:
    """The stiff hub's flapping moment ``k_flap w (z_FRD x v_perp)`` (N m, FRD); zero when flapping is off."""
    if not aero.flapping:
        return (0.0, 0.0, 0.0)
    k = aero.flapping_moment_coefficient_nm_s_per_rad_m * speed_rad_s
    return (-k * hub_air_vel_frd_m_s[1], k * hub_air_vel_frd_m_s[0], 0.0)


def build_aero(p: DynamicsParams) -> AeroFns:
    """The aero path's ``derivative(state, speed_loads, wn, we, wd)`` and ``rk4_step`` for ``p``."""
    aero = p.rotor_aero
    minv, kf, km = 1.0 / p.mass_kg, p.thrust_coefficient_n_per_rad2_s2, p.torque_coefficient_nm_per_rad2_s2
    kd = h_force_coefficient(p.rotor_drag_coefficient_n_s_per_rad_m, kf, aero)
    tilt = aero.flapping_tilt_per_advance_ratio / aero.rotor_radius_m if aero.flapping else 0.0
    kz = aero.inflow_coefficient_n_s_per_rad_m if aero.inflow else 0.0
    kh = aero.translational_lift_coefficient_n_s2_per_m2 if aero.inflow else 0.0
    kflap = aero.flapping_moment_coefficient_nm_s_per_rad_m if aero.flapping else 0.0
    ge_on, ratio_max, h_landed = aero.ground_effect, aero.ground_effect_ratio_max, aero.rotor_height_landed_m
    # ground_effect_ratio() inlined: (R / 4)^2 and the guard height, once
    ge_c = (0.25 * aero.rotor_radius_m) ** 2
    ge_h_min = math.sqrt(ge_c / (1.0 - 1.0 / ratio_max)) if ratio_max > 1.0 else math.inf
    rotors = tuple((x, y, z, s) for (x, y, z), s in zip(p.motor_positions_frd_m, p.motor_yaw_signs, strict=True))
    jr, g = p.rotor_inertia_kg_m2, p.gravity_m_s2
    jr_tau = jr * (1.0 / p.motor_time_constant_s)
    sqrt = math.sqrt
    cdx, cdy, cdz = (0.5 * p.air_density_kg_m3 * c for c in p.drag_area_frd_m2)
    inertia = p.inertia_tensor_kg_m2
    inv = p.inertia_inverse_kg_m2

    full_inertia = any(inertia[a][b] != 0.0 for a in range(3) for b in range(3) if a != b)
    i00, i11, i22 = inertia[0][0], inertia[1][1], inertia[2][2]
    j00, j11, j22 = inv[0][0], inv[1][1], inv[2][2]

    def derivative(s: State, ld: SpeedLoads, wn: float, we: float, wd: float) -> State:
        qw, qx, qy, qz, wx, wy, wz = s[6], s[7], s[8], s[9], s[10], s[11], s[12]
        r00, r01, r02 = 1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy - qw * qz), 2.0 * (qx * qz + qw * qy)
        r10, r11, r12 = 2.0 * (qx * qy + qw * qz), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz - qw * qx)
        r20, r21, r22 = 2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)
        an, ae, ad = s[3] - wn, s[4] - we, s[5] - wd
        ax, ay, az = (r00 * an + r10 * ae + r20 * ad, r01 * an + r11 * ae + r21 * ad, r02 * an + r12 * ae + r22 * ad)
        sp = sqrt(ax * ax + ay * ay + az * az)
        fx, fy, fz = -cdx * sp * ax, -cdy * sp * ay, -cdz * sp * az  # body drag (N, FRD)
        mx = my = mz = hz = 0.0
        down = s[2]
        for k, (x, y, z, sign) in enumerate(rotors):
            w = ld[k]
            vx, vy, vz = ax + wy * z - wz * y, ay + wz * x - wx * z, az + wx * y - wy * x  # hub air velocity
            per_w = kf * w + kz * vz  # the rotor's own thrust over w (without translational lift)
            t = w * per_w + kh * (vx * vx + vy * vy)
            if ge_on:
                height = h_landed - down - (r20 * x + r21 * y + r22 * z) + z
                ratio = ratio_max if height <= ge_h_min else 1.0 / (1.0 - ge_c / (height * height))
                t *= ratio
                per_w *= ratio
            t = max(0.0, t)
            k_inplane = kd * w + (tilt * per_w if per_w > 0.0 else 0.0)  # H-force and the tilted disc's part
            hx, hy = -k_inplane * vx, -k_inplane * vy
            fx, fy, fz = fx + hx, fy + hy, fz - t
            # r x (hx, hy, -t), flapping moment k_flap w (-vy, vx, 0), drag torque, spin-up reaction
            mx += y * -t - z * hy - kflap * w * vy
            my += z * hx + x * t + kflap * w * vx
            mz += x * hy - y * hx + sign * (km * w * w - jr_tau * ld[4 + k])
            hz -= jr * sign * w
        if full_inertia:
            lx, ly, lz = (inertia[0][0] * wx + inertia[0][1] * wy + inertia[0][2] * wz,
                          inertia[1][0] * wx + inertia[1][1] * wy + inertia[1][2] * wz,
                          inertia[2][0] * wx + inertia[2][1] * wy + inertia[2][2] * wz + hz)
            mx, my, mz = mx - (wy * lz - wz * ly), my - (wz * lx - wx * lz), mz - (wx * ly - wy * lx)
            dp = inv[0][0] * mx + inv[0][1] * my + inv[0][2] * mz
            dq = inv[1][0] * mx + inv[1][1] * my + inv[1][2] * mz
            dr = inv[2][0] * mx + inv[2][1] * my + inv[2][2] * mz
        else:  # the same, diagonal: I w = (i00 wx, i11 wy, i22 wz + hz)
            lx, ly, lz = i00 * wx, i11 * wy, i22 * wz + hz
            dp = (mx - (wy * lz - wz * ly)) * j00
            dq = (my - (wz * lx - wx * lz)) * j11
            dr = (mz - (wx * ly - wy * lx)) * j22
        fx, fy, fz = fx * minv, fy * minv, fz * minv
        return (
            s[3], s[4], s[5],
            r00 * fx + r01 * fy + r02 * fz, r10 * fx + r11 * fy + r12 * fz, r20 * fx + r21 * fy + r22 * fz + g,
            -0.5 * (qx * wx + qy * wy + qz * wz), 0.5 * (qw * wx + qy * wz - qz * wy),
            0.5 * (qw * wy - qx * wz + qz * wx), 0.5 * (qw * wz + qx * wy - qy * wx),
            dp, dq, dr,
        )

    def rk4_step(s: State, l0: SpeedLoads, l1: SpeedLoads, l2: SpeedLoads, wind: Vec3, h: float) -> State:
        wn, we, wd = wind
        k1 = derivative(s, l0, wn, we, wd)
        k2 = derivative(tuple([a + 0.5 * h * b for a, b in zip(s, k1, strict=True)]), l1, wn, we, wd)
        k3 = derivative(tuple([a + 0.5 * h * b for a, b in zip(s, k2, strict=True)]), l1, wn, we, wd)
        k4 = derivative(tuple([a + h * b for a, b in zip(s, k3, strict=True)]), l2, wn, we, wd)
        h6 = h / 6.0
        out = [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4, strict=True)]
        n = 1.0 / math.sqrt(out[6] * out[6] + out[7] * out[7] + out[8] * out[8] + out[9] * out[9])
        out[6] *= n
        out[7] *= n
        out[8] *= n
        out[9] *= n
        return tuple(out)

    return derivative, rk4_step
