"""6-DOF quadrotor rigid-body dynamics, motors, drag and ground contact; fixed-step RK4 (pure, plain floats).

Frames and units (see :mod:`autopilot.model.frames`): position and velocity in NED (m, m/s), attitude as the
body(FRD)-to-NED quaternion ``(w, x, y, z)``, body rates in FRD (rad/s), rotor speeds in rad/s.

The body state is a flat 13-tuple of floats, :data:`BodyState`::

    (pn, pe, pd, vn, ve, vd, qw, qx, qy, qz, p, q, r)

Model. The paper's section II (eq. 1) is the controller's design model: thrust ``F`` along the body
axis, torques ``tau_phi, tau_theta, tau_psi`` on diagonal inertia, gravity. The plant is the full rigid
body it approximates, with what a real vehicle adds (section VII's lesson included: rotors cannot push
backwards and have a top speed):

- Rotor ``i`` at ``r_i`` (FRD) spinning at ``w_i``: thrust ``k_f w_i^2`` along -z FRD, drag torque
  ``yaw_sign_i k_m w_i^2`` about +z FRD (``yaw_sign`` = +1 for a CCW rotor, see :mod:`autopilot.model.vehicle`),
  thrust torque ``r_i x F_i``; rotor drag (H-force) ``-k_d w_i v_i_perp`` in the rotor plane, applied at
  ``r_i`` (Martin & Salaun 2010), with ``v_i = v_a + w x r_i`` the hub's air velocity: the body's, and
  the hub's own from body rotation. The ``w x r_i`` part is the main yaw damping a quadrotor has,
  ``-k_d sum(w_i |r_i|^2) r`` for planar hubs (a time constant of about 2.4 s for the paper's vehicle at
  hover; issue 14), and damps roll and pitch when the hubs sit off the centre-of-mass plane.
- Body drag ``-0.5 rho |v_a| CdA_j v_a_j`` per FRD axis ``j``; ``v_a = v - wind`` in FRD.
- Gravity ``m g`` along +down.
- Euler's equation with the full inertia tensor and the rotors' angular momentum
  ``h_r = -J sum(yaw_sign_i w_i) z_FRD`` (a CCW rotor spins about -z FRD)::

      I dw/dt = tau - w x (I w + h_r) - dh_r/dt

  where ``- dh_r/dt = J sum(yaw_sign_i dw_i/dt) z_FRD`` is the spin-up reaction torque.
- Quaternion kinematics ``dq/dt = 0.5 q (x) (0, w)``; renormalised after every step.
- Motors: first-order lag ``dw_i/dt = (c_i - w_i) / tau_m`` toward the commanded speed
  ``c_i = command_i * w_max`` (clamped to [0, w_max], so never negative thrust). The lag is integrated
  *exactly* (``w(t) = c + (w0 - c) exp(-t / tau_m)`` for the held command): the rotor speeds, their
  rates and thus all rotor forces are exact functions of time within a step, and RK4 evaluates them
  at its stage times (t, t + h/2, t + h). Since ``w0`` and ``c`` lie in [0, w_max], so does ``w(t)``.
  Over a held command every rotor load is a polynomial of degree <= 2 in ``e = exp(-t / tau_m)``
  (:data:`LoadCoefficients`, computed once per held command), so a stage costs a few multiplications.

Ground contact (the home ground plane, down = 0): see :func:`settle_on_ground` and the plant's use of
it. A resting vehicle is level, keeps its yaw and does not move; it lifts off as soon as the net
vertical force points up; a vehicle that reaches the ground stops there (no sinking, no bounce).

Speed: the hot functions are closures over the parameters (local-variable speed), with inlined
arithmetic on floats; no numpy. See ``benchmarks/bench_plant.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from autopilot.model.frames import GRAVITY_M_S2, Vec3, rotate_frd_to_ned, rotate_ned_to_frd
from autopilot.model.vehicle import Airframe, RotorAero
from sitl.physics.aero import build_aero

BodyState = tuple[float, ...]
"""(pn, pe, pd, vn, ve, vd, qw, qx, qy, qz, p, q, r): NED m, NED m/s, body-to-NED quaternion, FRD rad/s."""
MotorSpeeds = tuple[float, float, float, float]
"""Rotor speeds (rad/s) in motor index order."""
RotorLoads = tuple[float, ...]
"""What the rotors do at one instant, constants folded in: (thrust / m (m/s^2), tau_x (N m),
tau_y (N m), tau_z (N m: rotor drag torques plus the spin-up reaction), rotor angular momentum h_z
(N m s), k_d sum(w) / m (1/s), k_d sum(w x) (N s), k_d sum(w y) (N s), k_d sum(w z) (N s),
k_d sum(w (x^2 + y^2)), k_d sum(w x z), k_d sum(w y z), k_d sum(w z^2) (N m s: the hub-velocity terms))."""
LoadCoefficients = tuple[float, ...]
"""The rotor loads over a held command as polynomials in ``e = exp(-t / tau_m)`` (30 floats)."""
Matrix3 = tuple[Vec3, Vec3, Vec3]

LoadCoefficientsFn = Callable[[MotorSpeeds, MotorSpeeds], LoadCoefficients]
LoadsAtFn = Callable[[LoadCoefficients, float], RotorLoads]
Derivative = Callable[[BodyState, RotorLoads, float, float, float], BodyState]
Rk4Step = Callable[[BodyState, RotorLoads, RotorLoads, RotorLoads, Vec3, float], BodyState]
Accelerations = tuple[float, float, float, float, float, float]
"""(a_n, a_e, a_d, f_x, f_y, f_z): acceleration (NED, m/s^2) and specific force (FRD, m/s^2)."""
AccelerationsFn = Callable[[BodyState, RotorLoads, float, float, float], Accelerations]


def body_state(pos_ned_m: Vec3, vel_ned_m_s: Vec3, q_ned_frd: tuple[float, float, float, float],
               rate_frd_rad_s: Vec3) -> BodyState:
    """Pack the parts of a body state into the flat 13-tuple."""
    return (*pos_ned_m, *vel_ned_m_s, *q_ned_frd, *rate_frd_rad_s)


def invert_3x3(m: Matrix3) -> Matrix3:
    """Inverse of a 3x3 matrix (adjugate / determinant); ValueError when singular."""
    (a, b, c), (d, e, f), (g, h, i) = m
    co00, co01, co02 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co00 + b * co01 + c * co02
    if det == 0.0 or not math.isfinite(det):
        raise ValueError(f"matrix is singular (determinant {det!r}): {m!r}")
    inv = 1.0 / det
    return (
        (co00 * inv, (c * h - b * i) * inv, (b * f - c * e) * inv),
        (co01 * inv, (a * i - c * g) * inv, (c * d - a * f) * inv),
        (co02 * inv, (b * g - a * h) * inv, (a * e - b * d) * inv),
    )


@dataclass(frozen=True, slots=True)
class DynamicsParams:
    """Everything the dynamics need, in SI units. Build with :meth:`from_airframe`; tests may
    ``dataclasses.replace`` fields (e.g. ``gravity_m_s2=0``) to switch forces off."""

    mass_kg: float
    inertia_tensor_kg_m2: Matrix3
    """Full inertia tensor about the centre of mass, FRD axes (symmetric, positive definite)."""
    motor_positions_frd_m: tuple[Vec3, Vec3, Vec3, Vec3]
    """Rotor hub positions, motor index order."""
    motor_yaw_signs: tuple[float, float, float, float]
    """+1 for a CCW rotor (drag torque along +z FRD), -1 for CW."""
    thrust_coefficient_n_per_rad2_s2: float
    torque_coefficient_nm_per_rad2_s2: float
    rotor_inertia_kg_m2: float
    motor_time_constant_s: float
    motor_speed_max_rad_s: float
    drag_area_frd_m2: Vec3
    rotor_drag_coefficient_n_s_per_rad_m: float
    air_density_kg_m3: float = 1.225
    gravity_m_s2: float = GRAVITY_M_S2
    rotor_aero: RotorAero = RotorAero.unavailable()
    """Ground effect, inflow, flapping and their switches; any on selects the aero path (:mod:`sitl.physics.aero`)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0.0):
            raise ValueError(f"mass_kg must be > 0, got {self.mass_kg!r}")
        t = self.inertia_tensor_kg_m2
        if any(abs(t[i][j] - t[j][i]) > 1e-15 for i in range(3) for j in range(3)):
            raise ValueError(f"inertia_tensor_kg_m2 must be symmetric, got {t!r}")
        # Sylvester's criterion: positive definite.
        m1 = t[0][0]
        m2 = t[0][0] * t[1][1] - t[0][1] * t[1][0]
        (a, b, c), (d, e, f), (g, h, i) = t
        m3 = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
        if not (m1 > 0.0 and m2 > 0.0 and m3 > 0.0):
            raise ValueError(f"inertia_tensor_kg_m2 must be positive definite, got {t!r}")
        if len(self.motor_positions_frd_m) != 4 or len(self.motor_yaw_signs) != 4:
            raise ValueError(f"exactly 4 motors expected, got {len(self.motor_positions_frd_m)} positions and "
                             f"{len(self.motor_yaw_signs)} yaw signs")
        if not (self.motor_time_constant_s > 0.0):
            raise ValueError(f"motor_time_constant_s must be > 0, got {self.motor_time_constant_s!r}")
        if not (self.motor_speed_max_rad_s > 0.0):
            raise ValueError(f"motor_speed_max_rad_s must be > 0, got {self.motor_speed_max_rad_s!r}")
        if not (self.air_density_kg_m3 >= 0.0):
            raise ValueError(f"air_density_kg_m3 must be >= 0, got {self.air_density_kg_m3!r}")

    @classmethod
    def from_airframe(cls, airframe: Airframe, air_density_kg_m3: float = 1.225,
                      gravity_m_s2: float = GRAVITY_M_S2, rotor_aero: RotorAero | None = None) -> DynamicsParams:
        """The airframe's parameters; ``rotor_aero`` replaces its aero effects (their switches) when given."""
        m = airframe.motors
        return cls(
            mass_kg=airframe.mass_kg,
            inertia_tensor_kg_m2=airframe.inertia_tensor_kg_m2,
            motor_positions_frd_m=(m[0].position_frd_m, m[1].position_frd_m, m[2].position_frd_m,
                                   m[3].position_frd_m),
            motor_yaw_signs=(m[0].yaw_sign, m[1].yaw_sign, m[2].yaw_sign, m[3].yaw_sign),
            thrust_coefficient_n_per_rad2_s2=airframe.thrust_coefficient_n_per_rad2_s2,
            torque_coefficient_nm_per_rad2_s2=airframe.torque_coefficient_nm_per_rad2_s2,
            rotor_inertia_kg_m2=airframe.rotor_inertia_kg_m2,
            motor_time_constant_s=airframe.motor_time_constant_s,
            motor_speed_max_rad_s=airframe.motor_speed_max_rad_s,
            drag_area_frd_m2=airframe.drag_area_frd_m2,
            rotor_drag_coefficient_n_s_per_rad_m=airframe.rotor_drag_coefficient_n_s_per_rad_m,
            air_density_kg_m3=air_density_kg_m3,
            gravity_m_s2=gravity_m_s2,
            rotor_aero=airframe.rotor_aero if rotor_aero is None else rotor_aero,
        )

    @property
    def inertia_inverse_kg_m2(self) -> Matrix3:
        return invert_3x3(self.inertia_tensor_kg_m2)


def motor_speeds_after(speeds_rad_s: MotorSpeeds, targets_rad_s: MotorSpeeds, decay: float) -> MotorSpeeds:
    """Exact first-order lag: ``c + (w - c) * decay`` per motor, ``decay = exp(-t / tau_m)``."""
    w0, w1, w2, w3 = speeds_rad_s
    c0, c1, c2, c3 = targets_rad_s
    return (c0 + (w0 - c0) * decay, c1 + (w1 - c1) * decay, c2 + (w2 - c2) * decay, c3 + (w3 - c3) * decay)


def yaw_rad_of(q: tuple[float, float, float, float]) -> float:
    """ZYX yaw (rad) of a body-to-NED quaternion."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def settle_on_ground(state: BodyState) -> BodyState:
    """The vehicle resting on the ground plane (down = 0): level, same yaw, same north/east, at rest.

    Touchdown ends all motion at once (vertical velocity stops; ground friction holds the rest), so
    there is no sinking and no bounce.
    """
    yaw = yaw_rad_of((state[6], state[7], state[8], state[9]))
    half = 0.5 * yaw
    return (state[0], state[1], 0.0, 0.0, 0.0, 0.0, math.cos(half), 0.0, 0.0, math.sin(half), 0.0, 0.0, 0.0)


def rotational_energy_j(params: DynamicsParams, rate_frd_rad_s: Vec3) -> float:
    """Rotational kinetic energy 0.5 w.I w of the body (J), rotors excluded."""
    (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = params.inertia_tensor_kg_m2
    p, q, r = rate_frd_rad_s
    return 0.5 * (p * (i00 * p + i01 * q + i02 * r) + q * (i10 * p + i11 * q + i12 * r)
                  + r * (i20 * p + i21 * q + i22 * r))


class QuadDynamics:
    """The dynamics of one airframe, as closures over its parameters (built once), for the 1 kHz loop.

    - ``load_coefficients(speeds, targets) -> LoadCoefficients``: the rotor loads over a held
      command, from the rotor speeds at its start and the commanded speeds (rad/s);
    - ``loads_at(coefficients, e) -> RotorLoads``: the loads when ``e = exp(-t / tau_m)``, t after
      the start (``e = 1`` at the start; :meth:`motor_decays` gives the per-step factors);
    - ``derivative(state, loads, wn, we, wd) -> d(state)/dt`` with the wind (NED, m/s);
    - ``rk4_step(state, loads_t, loads_half, loads_end, wind_ned, dt_s) -> state``: one RK4 step with
      the loads at its stage times t, t + h/2, t + h; the quaternion renormalised;
    - ``accelerations(state, loads, wn, we, wd) -> (a_n, a_e, a_d, f_x, f_y, f_z)``: the translational part
      of ``derivative`` only (acceleration NED, specific force FRD), for the plant's outputs.

    With any aero effect of ``params.rotor_aero`` on, the same five come from :mod:`sitl.physics.aero`
    (per-rotor thrust from the state; the loads are then the rotor speeds, :data:`aero.SpeedLoads`).
    """

    def __init__(self, params: DynamicsParams) -> None:
        self.params = params
        self.aero_path = bool(params.rotor_aero.enabled)
        """True: the per-rotor aero path integrates (some effect is on); False: the fast path."""
        (self.load_coefficients, self.loads_at, self.derivative, self.rk4_step,
         self.accelerations) = _build_aero(params) if self.aero_path else _build(params)
        self._decays: dict[float, tuple[float, float]] = {}

    def rotor_loads(self, speeds_rad_s: MotorSpeeds, targets_rad_s: MotorSpeeds) -> RotorLoads:
        """The rotor loads now, at ``speeds_rad_s``, with the motors heading for ``targets_rad_s``."""
        return self.loads_at(self.load_coefficients(speeds_rad_s, targets_rad_s), 1.0)

    def motor_decays(self, dt_s: float) -> tuple[float, float]:
        """(exp(-dt/2 tau), exp(-dt/tau)): the exact lag factors over half a step and a whole step."""
        d = self._decays.get(dt_s)
        if d is None:
            tau = self.params.motor_time_constant_s
            d = (math.exp(-0.5 * dt_s / tau), math.exp(-dt_s / tau))
            self._decays[dt_s] = d
        return d

    def angular_momentum_ned(self, state: BodyState, speeds_rad_s: MotorSpeeds) -> Vec3:
        """Total angular momentum (body + rotors) about the centre of mass, in NED (N m s)."""
        p = self.params
        (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = p.inertia_tensor_kg_m2
        wx, wy, wz = state[10], state[11], state[12]
        s = p.motor_yaw_signs
        hz = -p.rotor_inertia_kg_m2 * sum(s[k] * speeds_rad_s[k] for k in range(4))
        lb = (i00 * wx + i01 * wy + i02 * wz, i10 * wx + i11 * wy + i12 * wz, i20 * wx + i21 * wy + i22 * wz + hz)
        return rotate_frd_to_ned((state[6], state[7], state[8], state[9]), lb)


def _build_aero(p: DynamicsParams) -> tuple[LoadCoefficientsFn, LoadsAtFn, Derivative, Rk4Step, AccelerationsFn]:
    """The aero path: loads are the rotor speeds (w_i, d_i e); accelerations from the derivative."""
    derivative, rk4_step = build_aero(p)
    g = p.gravity_m_s2

    def load_coefficients(speeds_rad_s: MotorSpeeds, targets_rad_s: MotorSpeeds) -> LoadCoefficients:
        c0, c1, c2, c3 = targets_rad_s
        return (c0, c1, c2, c3, speeds_rad_s[0] - c0, speeds_rad_s[1] - c1, speeds_rad_s[2] - c2,
                speeds_rad_s[3] - c3)

    def loads_at(cf: LoadCoefficients, e: float) -> RotorLoads:
        c0, c1, c2, c3, d0, d1, d2, d3 = cf
        return (c0 + d0 * e, c1 + d1 * e, c2 + d2 * e, c3 + d3 * e, d0 * e, d1 * e, d2 * e, d3 * e)

    def accelerations(s: BodyState, ld: RotorLoads, wn: float, we: float, wd: float) -> Accelerations:
        d = derivative(s, ld, wn, we, wd)
        f = rotate_ned_to_frd((s[6], s[7], s[8], s[9]), (d[3], d[4], d[5] - g))
        return (d[3], d[4], d[5], f[0], f[1], f[2])

    return load_coefficients, loads_at, derivative, rk4_step, accelerations


def _build(p: DynamicsParams) -> tuple[LoadCoefficientsFn, LoadsAtFn, Derivative, Rk4Step, AccelerationsFn]:
    minv = 1.0 / p.mass_kg
    kf = p.thrust_coefficient_n_per_rad2_s2
    km = p.torque_coefficient_nm_per_rad2_s2
    jr = p.rotor_inertia_kg_m2
    kd = p.rotor_drag_coefficient_n_s_per_rad_m
    inv_tau = 1.0 / p.motor_time_constant_s
    (x0, y0, z0), (x1, y1, z1), (x2, y2, z2), (x3, y3, z3) = p.motor_positions_frd_m
    s0, s1, s2, s3 = p.motor_yaw_signs
    # Per-motor coefficients of w^2: thrust / m (t*), tau_x (x*), tau_y (y*), drag torque (z*);
    # of w: h_z (h*), rotor drag force / m (k*), rotor drag torque lever arms (ax*, ay*, az*);
    # of (w - c) for the spin-up reaction (u*).
    t0 = t1 = t2 = t3 = kf * minv
    xq0, xq1, xq2, xq3 = -kf * y0, -kf * y1, -kf * y2, -kf * y3
    yq0, yq1, yq2, yq3 = kf * x0, kf * x1, kf * x2, kf * x3
    zq0, zq1, zq2, zq3 = km * s0, km * s1, km * s2, km * s3
    h0, h1, h2, h3 = -jr * s0, -jr * s1, -jr * s2, -jr * s3
    k0 = k1 = k2 = k3 = kd * minv
    ax0, ax1, ax2, ax3 = kd * x0, kd * x1, kd * x2, kd * x3
    ay0, ay1, ay2, ay3 = kd * y0, kd * y1, kd * y2, kd * y3
    az0, az1, az2, az3 = kd * z0, kd * z1, kd * z2, kd * z3
    # of w, the hub-velocity (w x r_i) part of the rotor drag: kd (x^2 + y^2), kd x z, kd y z, kd z^2
    rr0, rr1, rr2, rr3 = (kd * (x * x + y * y) for x, y in ((x0, y0), (x1, y1), (x2, y2), (x3, y3)))
    xz0, xz1, xz2, xz3 = kd * x0 * z0, kd * x1 * z1, kd * x2 * z2, kd * x3 * z3
    yz0, yz1, yz2, yz3 = kd * y0 * z0, kd * y1 * z1, kd * y2 * z2, kd * y3 * z3
    zz0, zz1, zz2, zz3 = kd * z0 * z0, kd * z1 * z1, kd * z2 * z2, kd * z3 * z3
    u0, u1, u2, u3 = jr * inv_tau * s0, jr * inv_tau * s1, jr * inv_tau * s2, jr * inv_tau * s3
    g = p.gravity_m_s2
    # body drag per unit mass and axis, negated once here (-(b sp + k) a == (-b sp - k) a, bit for bit)
    nbx, nby, nbz = (-0.5 * p.air_density_kg_m3 * minv * c for c in p.drag_area_frd_m2)
    (i00, i01, i02), (i10, i11, i12), (i20, i21, i22) = p.inertia_tensor_kg_m2
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = invert_3x3(p.inertia_tensor_kg_m2)
    full_inertia = any(v != 0.0 for v in (i01, i02, i10, i12, i20, i21))
    cyz, czx, cxy = i11 - i22, i22 - i00, i00 - i11
    sqrt = math.sqrt

    def load_coefficients(speeds_rad_s: MotorSpeeds, targets_rad_s: MotorSpeeds) -> LoadCoefficients:
        # w_i(t) = c_i + d_i e with e = exp(-t / tau): w_i^2 = c_i^2 + 2 c_i d_i e + d_i^2 e^2, so each w^2
        # load is A + B e + C e^2 and each w load A + B e. The spin-up reaction
        # J sum(s_i dw_i/dt) = -(J / tau) e sum(s_i d_i) is linear in e: it goes into tau_z's B.
        c0, c1, c2, c3 = targets_rad_s
        d0, d1, d2, d3 = speeds_rad_s[0] - c0, speeds_rad_s[1] - c1, speeds_rad_s[2] - c2, speeds_rad_s[3] - c3
        a0, a1, a2, a3 = c0 * c0, c1 * c1, c2 * c2, c3 * c3
        b0, b1, b2, b3 = 2.0 * c0 * d0, 2.0 * c1 * d1, 2.0 * c2 * d2, 2.0 * c3 * d3
        e0, e1, e2, e3 = d0 * d0, d1 * d1, d2 * d2, d3 * d3
        return (
            t0 * a0 + t1 * a1 + t2 * a2 + t3 * a3, t0 * b0 + t1 * b1 + t2 * b2 + t3 * b3,
            t0 * e0 + t1 * e1 + t2 * e2 + t3 * e3,
            xq0 * a0 + xq1 * a1 + xq2 * a2 + xq3 * a3, xq0 * b0 + xq1 * b1 + xq2 * b2 + xq3 * b3,
            xq0 * e0 + xq1 * e1 + xq2 * e2 + xq3 * e3,
            yq0 * a0 + yq1 * a1 + yq2 * a2 + yq3 * a3, yq0 * b0 + yq1 * b1 + yq2 * b2 + yq3 * b3,
            yq0 * e0 + yq1 * e1 + yq2 * e2 + yq3 * e3,
            zq0 * a0 + zq1 * a1 + zq2 * a2 + zq3 * a3,
            zq0 * b0 + zq1 * b1 + zq2 * b2 + zq3 * b3 - (u0 * d0 + u1 * d1 + u2 * d2 + u3 * d3),
            zq0 * e0 + zq1 * e1 + zq2 * e2 + zq3 * e3,
            h0 * c0 + h1 * c1 + h2 * c2 + h3 * c3, h0 * d0 + h1 * d1 + h2 * d2 + h3 * d3,
            k0 * c0 + k1 * c1 + k2 * c2 + k3 * c3, k0 * d0 + k1 * d1 + k2 * d2 + k3 * d3,
            ax0 * c0 + ax1 * c1 + ax2 * c2 + ax3 * c3, ax0 * d0 + ax1 * d1 + ax2 * d2 + ax3 * d3,
            ay0 * c0 + ay1 * c1 + ay2 * c2 + ay3 * c3, ay0 * d0 + ay1 * d1 + ay2 * d2 + ay3 * d3,
            az0 * c0 + az1 * c1 + az2 * c2 + az3 * c3, az0 * d0 + az1 * d1 + az2 * d2 + az3 * d3,
            rr0 * c0 + rr1 * c1 + rr2 * c2 + rr3 * c3, rr0 * d0 + rr1 * d1 + rr2 * d2 + rr3 * d3,
            xz0 * c0 + xz1 * c1 + xz2 * c2 + xz3 * c3, xz0 * d0 + xz1 * d1 + xz2 * d2 + xz3 * d3,
            yz0 * c0 + yz1 * c1 + yz2 * c2 + yz3 * c3, yz0 * d0 + yz1 * d1 + yz2 * d2 + yz3 * d3,
            zz0 * c0 + zz1 * c1 + zz2 * c2 + zz3 * c3, zz0 * d0 + zz1 * d1 + zz2 * d2 + zz3 * d3,
        )

    def loads_at(cf: LoadCoefficients, e: float) -> RotorLoads:
        (ta, tb, tc, xa, xb, xc, ya, yb, yc, za, zb, zc,
         ha, hb, ka, kb, sxa, sxb, sya, syb, sza, szb, rra, rrb, xza, xzb, yza, yzb, zza, zzb) = cf
        return (ta + e * (tb + e * tc), xa + e * (xb + e * xc), ya + e * (yb + e * yc), za + e * (zb + e * zc),
                ha + e * hb, ka + e * kb, sxa + e * sxb, sya + e * syb, sza + e * szb,
                rra + e * rrb, xza + e * xzb, yza + e * yzb, zza + e * zzb)

    def derivative(s: BodyState, ld: RotorLoads, wn: float, we: float, wd: float) -> BodyState:
        _, _, _, vn, ve, vd, qw, qx, qy, qz, wx, wy, wz = s
        thrust, tx, ty, tz, hz, kr, dsx, dsy, dsz, srr, sxz, syz, szz = ld
        # Rotation body -> NED, rows (r00, r01, r02), (r10, ...), (r20, ...).
        x2, y2, z2 = qx + qx, qy + qy, qz + qz
        xx, yy, zz = qx * x2, qy * y2, qz * z2
        xy, xz, yz = qx * y2, qx * z2, qy * z2
        wxq, wyq, wzq = qw * x2, qw * y2, qw * z2
        r00, r01, r02 = 1.0 - yy - zz, xy - wzq, xz + wyq
        r10, r11, r12 = xy + wzq, 1.0 - xx - zz, yz - wxq
        r20, r21, r22 = xz - wyq, yz + wxq, 1.0 - xx - yy
        # Air-relative velocity in FRD.
        an, ae, ad = vn - wn, ve - we, vd - wd
        ax = r00 * an + r10 * ae + r20 * ad
        ay = r01 * an + r11 * ae + r21 * ad
        az = r02 * an + r12 * ae + r22 * ad
        # Forces per unit mass in FRD: body drag per axis, rotor drag in the rotor plane, thrust along -z.
        sp = sqrt(ax * ax + ay * ay + az * az)
        fx = (nbx * sp - kr) * ax - minv * (wy * dsz - wz * dsy)
        fy = (nby * sp - kr) * ay - minv * (wz * dsx - wx * dsz)
        fz = nbz * sp * az - thrust
        # Torques: thrust r x F, rotor drag torque and spin-up (in the loads), r x (rotor drag force).
        mx = tx + dsz * ay + wz * sxz - wx * szz
        my = ty - dsz * ax + wz * syz - wy * szz
        mz = tz - ay * dsx + ax * dsy + wx * sxz + wy * syz - wz * srr
        # Euler: I dw/dt = tau - w x (I w + h_r), h_r = (0, 0, hz).
        if full_inertia:
            lx = i00 * wx + i01 * wy + i02 * wz
            ly = i10 * wx + i11 * wy + i12 * wz
            lz = i20 * wx + i21 * wy + i22 * wz + hz
            mx -= wy * lz - wz * ly
            my -= wz * lx - wx * lz
            mz -= wx * ly - wy * lx
            dp = j00 * mx + j01 * my + j02 * mz
            dq = j10 * mx + j11 * my + j12 * mz
            dr = j20 * mx + j21 * my + j22 * mz
        else:  # the same for a diagonal tensor, expanded
            dp = (mx + cyz * wy * wz - wy * hz) * j00
            dq = (my + czx * wz * wx + wx * hz) * j11
            dr = (mz + cxy * wx * wy) * j22
        hp, hq, hr = 0.5 * wx, 0.5 * wy, 0.5 * wz
        return (
            vn, ve, vd,
            r00 * fx + r01 * fy + r02 * fz,
            r10 * fx + r11 * fy + r12 * fz,
            r20 * fx + r21 * fy + r22 * fz + g,
            -(qx * hp + qy * hq + qz * hr),
            qw * hp + qy * hr - qz * hq,
            qw * hq - qx * hr + qz * hp,
            qw * hr + qx * hq - qy * hp,
            dp, dq, dr,
        )

    def accelerations(s: BodyState, ld: RotorLoads, wn: float, we: float, wd: float) -> Accelerations:
        # The translational half of derivative(), for the plant's state output once per frame: the
        # acceleration (NED) and the specific force, which is the force per unit mass f in FRD itself
        # (a - g = R f, so R^T (a - g) = f: no rotation back needed).
        _, _, _, vn, ve, vd, qw, qx, qy, qz, wx, wy, wz = s
        thrust, kr, dsx, dsy, dsz = ld[0], ld[5], ld[6], ld[7], ld[8]
        x2, y2, z2 = qx + qx, qy + qy, qz + qz
        xx, yy, zz = qx * x2, qy * y2, qz * z2
        xy, xz, yz = qx * y2, qx * z2, qy * z2
        wxq, wyq, wzq = qw * x2, qw * y2, qw * z2
        r00, r01, r02 = 1.0 - yy - zz, xy - wzq, xz + wyq
        r10, r11, r12 = xy + wzq, 1.0 - xx - zz, yz - wxq
        r20, r21, r22 = xz - wyq, yz + wxq, 1.0 - xx - yy
        an, ae, ad = vn - wn, ve - we, vd - wd
        ax = r00 * an + r10 * ae + r20 * ad
        ay = r01 * an + r11 * ae + r21 * ad
        az = r02 * an + r12 * ae + r22 * ad
        sp = sqrt(ax * ax + ay * ay + az * az)
        fx = (nbx * sp - kr) * ax - minv * (wy * dsz - wz * dsy)
        fy = (nby * sp - kr) * ay - minv * (wz * dsx - wx * dsz)
        fz = nbz * sp * az - thrust
        return (r00 * fx + r01 * fy + r02 * fz, r10 * fx + r11 * fy + r12 * fz, r20 * fx + r21 * fy + r22 * fz + g,
                fx, fy, fz)

    def rk4_step(s: BodyState, l0: RotorLoads, l1: RotorLoads, l2: RotorLoads, wind: Vec3, h: float) -> BodyState:
        # Classic RK4 over the body state. The four evaluations of :func:`derivative` are written out
        # inline (the same arithmetic, term for term; tests/unit/test_dynamics.py holds them equal to
        # RK4 over derivative()): calls and tuple packing would cost a third of the step.
        # Positions do not enter the derivative, so the stages carry only v, q, w. The stages carry twice
        # dq/dt (q (x) w, without the 1/2; its w part negated) and fold the 1/2 into the step sizes h/4, h/2,
        # h/12: multiplying by a power of two is exact, so this is bit for bit the textbook arithmetic with
        # seven fewer operations per stage (like the pre-negated drag coefficients nbx, nby, nbz).
        wn, we, wd = wind
        hh = 0.5 * h
        h4 = 0.25 * h
        pn, pe, pd, vn0, ve0, vd0, qw0, qx0, qy0, qz0, p0, q0, r0 = s
        thrust0, tx0, ty0, tz0, hz0, kr0, dsx0, dsy0, dsz0, srr0, sxz0, syz0, szz0 = l0
        thrust1, tx1, ty1, tz1, hz1, kr1, dsx1, dsy1, dsz1, srr1, sxz1, syz1, szz1 = l1
        thrust2, tx2, ty2, tz2, hz2, kr2, dsx2, dsy2, dsz2, srr2, sxz2, syz2, szz2 = l2
        # stage 1: derivative at (t)
        x2, y2, z2 = qx0 + qx0, qy0 + qy0, qz0 + qz0
        xx, yy, zz = qx0 * x2, qy0 * y2, qz0 * z2
        xy, xz, yz = qx0 * y2, qx0 * z2, qy0 * z2
        wxq, wyq, wzq = qw0 * x2, qw0 * y2, qw0 * z2
        r00, r01, r02 = 1.0 - yy - zz, xy - wzq, xz + wyq
        r10, r11, r12 = xy + wzq, 1.0 - xx - zz, yz - wxq
        r20, r21, r22 = xz - wyq, yz + wxq, 1.0 - xx - yy
        an, ae, ad = vn0 - wn, ve0 - we, vd0 - wd
        ax = r00 * an + r10 * ae + r20 * ad
        ay = r01 * an + r11 * ae + r21 * ad
        az = r02 * an + r12 * ae + r22 * ad
        sp = sqrt(ax * ax + ay * ay + az * az)
        fx = (nbx * sp - kr0) * ax - minv * (q0 * dsz0 - r0 * dsy0)
        fy = (nby * sp - kr0) * ay - minv * (r0 * dsx0 - p0 * dsz0)
        fz = nbz * sp * az - thrust0
        dvn0 = r00 * fx + r01 * fy + r02 * fz
        dve0 = r10 * fx + r11 * fy + r12 * fz
        dvd0 = r20 * fx + r21 * fy + r22 * fz + g
        mx = tx0 + dsz0 * ay + r0 * sxz0 - p0 * szz0
        my = ty0 - dsz0 * ax + r0 * syz0 - q0 * szz0
        mz = tz0 - ay * dsx0 + ax * dsy0 + p0 * sxz0 + q0 * syz0 - r0 * srr0
        if full_inertia:
            lx = i00 * p0 + i01 * q0 + i02 * r0
            ly = i10 * p0 + i11 * q0 + i12 * r0
            lz = i20 * p0 + i21 * q0 + i22 * r0 + hz0
            mx -= q0 * lz - r0 * ly
            my -= r0 * lx - p0 * lz
            mz -= p0 * ly - q0 * lx
            dp0 = j00 * mx + j01 * my + j02 * mz
            dq0 = j10 * mx + j11 * my + j12 * mz
            dr0 = j20 * mx + j21 * my + j22 * mz
        else:
            dp0 = (mx + cyz * q0 * r0 - q0 * hz0) * j00
            dq0 = (my + czx * r0 * p0 + p0 * hz0) * j11
            dr0 = (mz + cxy * p0 * q0) * j22
        nqw0 = qx0 * p0 + qy0 * q0 + qz0 * r0
        dqx0 = qw0 * p0 + qy0 * r0 - qz0 * q0
        dqy0 = qw0 * q0 - qx0 * r0 + qz0 * p0
        dqz0 = qw0 * r0 + qx0 * q0 - qy0 * p0
        vn1, ve1 = vn0 + hh * dvn0, ve0 + hh * dve0
        vd1, qw1 = vd0 + hh * dvd0, qw0 - h4 * nqw0
        qx1, qy1 = qx0 + h4 * dqx0, qy0 + h4 * dqy0
        qz1, p1 = qz0 + h4 * dqz0, p0 + hh * dp0
        q1, r1 = q0 + hh * dq0, r0 + hh * dr0
        # stage 2: derivative at (t + h/2, from stage 1)
        x2, y2, z2 = qx1 + qx1, qy1 + qy1, qz1 + qz1
        xx, yy, zz = qx1 * x2, qy1 * y2, qz1 * z2
        xy, xz, yz = qx1 * y2, qx1 * z2, qy1 * z2
        wxq, wyq, wzq = qw1 * x2, qw1 * y2, qw1 * z2
        r00, r01, r02 = 1.0 - yy - zz, xy - wzq, xz + wyq
        r10, r11, r12 = xy + wzq, 1.0 - xx - zz, yz - wxq
        r20, r21, r22 = xz - wyq, yz + wxq, 1.0 - xx - yy
        an, ae, ad = vn1 - wn, ve1 - we, vd1 - wd
        ax = r00 * an + r10 * ae + r20 * ad
        ay = r01 * an + r11 * ae + r21 * ad
        az = r02 * an + r12 * ae + r22 * ad
        sp = sqrt(ax * ax + ay * ay + az * az)
        fx = (nbx * sp - kr1) * ax - minv * (q1 * dsz1 - r1 * dsy1)
        fy = (nby * sp - kr1) * ay - minv * (r1 * dsx1 - p1 * dsz1)
        fz = nbz * sp * az - thrust1
        dvn1 = r00 * fx + r01 * fy + r02 * fz
        dve1 = r10 * fx + r11 * fy + r12 * fz
        dvd1 = r20 * fx + r21 * fy + r22 * fz + g
        mx = tx1 + dsz1 * ay + r1 * sxz1 - p1 * szz1
        my = ty1 - dsz1 * ax + r1 * syz1 - q1 * szz1
        mz = tz1 - ay * dsx1 + ax * dsy1 + p1 * sxz1 + q1 * syz1 - r1 * srr1
        if full_inertia:
            lx = i00 * p1 + i01 * q1 + i02 * r1
            ly = i10 * p1 + i11 * q1 + i12 * r1
            lz = i20 * p1 + i21 * q1 + i22 * r1 + hz1
            mx -= q1 * lz - r1 * ly
            my -= r1 * lx - p1 * lz
            mz -= p1 * ly - q1 * lx
            dp1 = j00 * mx + j01 * my + j02 * mz
            dq1 = j10 * mx + j11 * my + j12 * mz
            dr1 = j20 * mx + j21 * my + j22 * mz
        else:
            dp1 = (mx + cyz * q1 * r1 - q1 * hz1) * j00
            dq1 = (my + czx * r1 * p1 + p1 * hz1) * j11
            dr1 = (mz + cxy * p1 * q1) * j22
        nqw1 = qx1 * p1 + qy1 * q1 + qz1 * r1
        dqx1 = qw1 * p1 + qy1 * r1 - qz1 * q1
        dqy1 = qw1 * q1 - qx1 * r1 + qz1 * p1
        dqz1 = qw1 * r1 + qx1 * q1 - qy1 * p1
        vn2, ve2 = vn0 + hh * dvn1, ve0 + hh * dve1
        vd2, qw2 = vd0 + hh * dvd1, qw0 - h4 * nqw1
        qx2, qy2 = qx0 + h4 * dqx1, qy0 + h4 * dqy1
        qz2, p2 = qz0 + h4 * dqz1, p0 + hh * dp1
        q2, r2 = q0 + hh * dq1, r0 + hh * dr1
        # stage 3: derivative at (t + h/2, from stage 2)
        x2, y2, z2 = qx2 + qx2, qy2 + qy2, qz2 + qz2
        xx, yy, zz = qx2 * x2, qy2 * y2, qz2 * z2
        xy, xz, yz = qx2 * y2, qx2 * z2, qy2 * z2
        wxq, wyq, wzq = qw2 * x2, qw2 * y2, qw2 * z2
        r00, r01, r02 = 1.0 - yy - zz, xy - wzq, xz + wyq
        r10, r11, r12 = xy + wzq, 1.0 - xx - zz, yz - wxq
        r20, r21, r22 = xz - wyq, yz + wxq, 1.0 - xx - yy
        an, ae, ad = vn2 - wn, ve2 - we, vd2 - wd
        ax = r00 * an + r10 * ae + r20 * ad
        ay = r01 * an + r11 * ae + r21 * ad
        az = r02 * an + r12 * ae + r22 * ad
        sp = sqrt(ax * ax + ay * ay + az * az)
        fx = (nbx * sp - kr1) * ax - minv * (q2 * dsz1 - r2 * dsy1)
        fy = (nby * sp - kr1) * ay - minv * (r2 * dsx1 - p2 * dsz1)
        fz = nbz * sp * az - thrust1
        dvn2 = r00 * fx + r01 * fy + r02 * fz
        dve2 = r10 * fx + r11 * fy + r12 * fz
        dvd2 = r20 * fx + r21 * fy + r22 * fz + g
        mx = tx1 + dsz1 * ay + r2 * sxz1 - p2 * szz1
        my = ty1 - dsz1 * ax + r2 * syz1 - q2 * szz1
        mz = tz1 - ay * dsx1 + ax * dsy1 + p2 * sxz1 + q2 * syz1 - r2 * srr1
        if full_inertia:
            lx = i00 * p2 + i01 * q2 + i02 * r2
            ly = i10 * p2 + i11 * q2 + i12 * r2
            lz = i20 * p2 + i21 * q2 + i22 * r2 + hz1
            mx -= q2 * lz - r2 * ly
            my -= r2 * lx - p2 * lz
            mz -= p2 * ly - q2 * lx
            dp2 = j00 * mx + j01 * my + j02 * mz
            dq2 = j10 * mx + j11 * my + j12 * mz
            dr2 = j20 * mx + j21 * my + j22 * mz
        else:
            dp2 = (mx + cyz * q2 * r2 - q2 * hz1) * j00
            dq2 = (my + czx * r2 * p2 + p2 * hz1) * j11
            dr2 = (mz + cxy * p2 * q2) * j22
        nqw2 = qx2 * p2 + qy2 * q2 + qz2 * r2
        dqx2 = qw2 * p2 + qy2 * r2 - qz2 * q2
        dqy2 = qw2 * q2 - qx2 * r2 + qz2 * p2
        dqz2 = qw2 * r2 + qx2 * q2 - qy2 * p2
        vn3, ve3 = vn0 + h * dvn2, ve0 + h * dve2
        vd3, qw3 = vd0 + h * dvd2, qw0 - hh * nqw2
        qx3, qy3 = qx0 + hh * dqx2, qy0 + hh * dqy2
        qz3, p3 = qz0 + hh * dqz2, p0 + h * dp2
        q3, r3 = q0 + h * dq2, r0 + h * dr2
        # stage 4: derivative at (t + h, from stage 3)
        x2, y2, z2 = qx3 + qx3, qy3 + qy3, qz3 + qz3
        xx, yy, zz = qx3 * x2, qy3 * y2, qz3 * z2
        xy, xz, yz = qx3 * y2, qx3 * z2, qy3 * z2
        wxq, wyq, wzq = qw3 * x2, qw3 * y2, qw3 * z2
        r00, r01, r02 = 1.0 - yy - zz, xy - wzq, xz + wyq
        r10, r11, r12 = xy + wzq, 1.0 - xx - zz, yz - wxq
        r20, r21, r22 = xz - wyq, yz + wxq, 1.0 - xx - yy
        an, ae, ad = vn3 - wn, ve3 - we, vd3 - wd
        ax = r00 * an + r10 * ae + r20 * ad
        ay = r01 * an + r11 * ae + r21 * ad
        az = r02 * an + r12 * ae + r22 * ad
        sp = sqrt(ax * ax + ay * ay + az * az)
        fx = (nbx * sp - kr2) * ax - minv * (q3 * dsz2 - r3 * dsy2)
        fy = (nby * sp - kr2) * ay - minv * (r3 * dsx2 - p3 * dsz2)
        fz = nbz * sp * az - thrust2
        dvn3 = r00 * fx + r01 * fy + r02 * fz
        dve3 = r10 * fx + r11 * fy + r12 * fz
        dvd3 = r20 * fx + r21 * fy + r22 * fz + g
        mx = tx2 + dsz2 * ay + r3 * sxz2 - p3 * szz2
        my = ty2 - dsz2 * ax + r3 * syz2 - q3 * szz2
        mz = tz2 - ay * dsx2 + ax * dsy2 + p3 * sxz2 + q3 * syz2 - r3 * srr2
        if full_inertia:
            lx = i00 * p3 + i01 * q3 + i02 * r3
            ly = i10 * p3 + i11 * q3 + i12 * r3
            lz = i20 * p3 + i21 * q3 + i22 * r3 + hz2
            mx -= q3 * lz - r3 * ly
            my -= r3 * lx - p3 * lz
            mz -= p3 * ly - q3 * lx
            dp3 = j00 * mx + j01 * my + j02 * mz
            dq3 = j10 * mx + j11 * my + j12 * mz
            dr3 = j20 * mx + j21 * my + j22 * mz
        else:
            dp3 = (mx + cyz * q3 * r3 - q3 * hz2) * j00
            dq3 = (my + czx * r3 * p3 + p3 * hz2) * j11
            dr3 = (mz + cxy * p3 * q3) * j22
        nqw3 = qx3 * p3 + qy3 * q3 + qz3 * r3
        dqx3 = qw3 * p3 + qy3 * r3 - qz3 * q3
        dqy3 = qw3 * q3 - qx3 * r3 + qz3 * p3
        dqz3 = qw3 * r3 + qx3 * q3 - qy3 * p3

        h6 = h / 6.0
        h12 = h / 12.0
        qw = qw0 - h12 * (nqw0 + 2.0 * (nqw1 + nqw2) + nqw3)
        qx = qx0 + h12 * (dqx0 + 2.0 * (dqx1 + dqx2) + dqx3)
        qy = qy0 + h12 * (dqy0 + 2.0 * (dqy1 + dqy2) + dqy3)
        qz = qz0 + h12 * (dqz0 + 2.0 * (dqz1 + dqz2) + dqz3)
        n = 1.0 / sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        return (
            pn + h6 * (vn0 + 2.0 * (vn1 + vn2) + vn3),
            pe + h6 * (ve0 + 2.0 * (ve1 + ve2) + ve3),
            pd + h6 * (vd0 + 2.0 * (vd1 + vd2) + vd3),
            vn0 + h6 * (dvn0 + 2.0 * (dvn1 + dvn2) + dvn3),
            ve0 + h6 * (dve0 + 2.0 * (dve1 + dve2) + dve3),
            vd0 + h6 * (dvd0 + 2.0 * (dvd1 + dvd2) + dvd3),
            qw * n, qx * n, qy * n, qz * n,
            p0 + h6 * (dp0 + 2.0 * (dp1 + dp2) + dp3),
            q0 + h6 * (dq0 + 2.0 * (dq1 + dq2) + dq3),
            r0 + h6 * (dr0 + 2.0 * (dr1 + dr2) + dr3),
        )

    return load_coefficients, loads_at, derivative, rk4_step, accelerations
