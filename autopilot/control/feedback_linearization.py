"""The paper's feedback-linearized controller (section III, eqs. 9-15), carried into NED/FRD.

Generalised coordinates (paper II): ``q = (z, phi, theta, psi)``. The paper's z points **up**; here it is
the altitude ``h = -down`` (NED), converted once in :func:`inverse_dynamics_law` where the state is read.
``phi, theta, psi`` are the NED/FRD ZYX Euler angles of :mod:`autopilot.model.frames`.

Model (eqs. 1-5, with the gravity row divided by cos(phi)cos(theta) as in the parametric eq. 6; eq. 1
prints it undivided, which is not what the Lagrangian gives):

    F     = m (g + h_dd) / (cos phi cos theta)                 (vertical; thrust along -z FRD)
    tau   = J (E(eta) eta_dd + E_dot(eta, eta_d) eta_d) + omega x J omega - m r g (sin phi, sin theta, 0)

The attitude rows depart from the paper's near-hover ``I_phi phi_dd = tau_phi``: the Euler-angle
accelerations are mapped to body torques through the exact ZYX kinematics ``omega = E(eta) eta_d``
(with its derivative) and the gyroscopic term ``omega x J omega``. Both cost a few multiplications; with
them ``q_dd = v`` holds exactly on the rigid body at any attitude and yaw rate (the helix flies with yaw
rates where the simplification leaves a coupling), and at hover they reduce to the paper's rows. The
pendulum term ``-m r g sin`` (eq. 4; ``m r`` = NOM_MR, 0 for our airframe) is kept as the paper has it.

Control law (eq. 9) ``u = M(q) v + g(q)`` with the PD law of eq. 11. Sign convention: the paper writes
``Kp (q - q_des)`` with positive gains, which is unstable as printed; here

    v = q_dd_des - Kp (q - q_des) - Kd (q_d - q_d_des)         (so that e_dd + Kd e_d + Kp e = 0)

Desired roll and pitch (eqs. 12-15): the x/y PD gives the horizontal acceleration demand
``a = a_des - Kp_xy (p - p_des) - Kd_xy (v - v_des)`` (eqs. 14-15 with the same sign fix), and the
tilt follows from the thrust direction. In NED/FRD with ``a_fwd = cos(psi) a_n + sin(psi) a_e``,
``a_right = -sin(psi) a_n + cos(psi) a_e`` and ``w = g + v_h`` (the upward specific force demanded):

    theta_des = atan2(-a_fwd, w)         phi_des = atan2(a_right, sqrt(a_fwd^2 + w^2))

which at hover is the paper's ``atan(. / g)`` with both signs flipped (NED: nose down accelerates
forward; roll right accelerates right) and ``g`` replaced by the demanded vertical specific force,
making the inversion exact. The tilt is limited to FL_TILT_MAX. Feed-forward: the desired Euler rates and
accelerations are the exact derivatives of this map applied to the setpoint's acceleration, jerk and
snap (zero when the trajectory has none), yaw from the setpoint.

Gains (defaults, per unit inertia or mass). The attitude rows see the 30 ms motor lag: with the PD their
characteristic polynomial is s^2 (tau s + 1) + Kd s + Kp; Kp = 120, Kd = 18 put a pair at 19 rad/s with
damping 0.57 and a real pole at 11 rad/s (the 500 Hz zero-order hold included); a stiffer Kp lowers the
damping (300/30: 0.35). The x/y loop (6, 4.2: 2.4 rad/s, damping 0.86) stays well inside it; the altitude
loop (25, 9) and yaw (40, 12) act on the thrust and the drag torques directly.

Disturbance force ``d`` (NED, N; :mod:`autopilot.control.base`): the thrust must supply
``m a - m g e3 - d``, i.e. ``a_n -= d_n / m``, ``a_e -= d_e / m`` and ``w += d_down / m``. Beyond the paper,
the nominal drag ``-NOM_DRAG_XY * v_des`` (horizontal) is added to d as a feed-forward: the plant's rotor
drag otherwise leaves a tracking lag of about drag * v / (m Kp_xy) (1 cm at 0.5 m/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from autopilot.control.base import NominalModel, check_dt, check_force
from autopilot.model.frames import GRAVITY_M_S2, Quat, Vec3
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import NO_SATURATION, Saturation, TrajectoryPoint, VehicleState, Wrench

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("FL_KP_XY", 6.0, 0.0, 100.0, "1/s^2", "FL horizontal position gain (eqs. 14-15 Kp_x, Kp_y)"),
    ParamSpec("FL_KD_XY", 4.2, 0.0, 50.0, "1/s", "FL horizontal velocity gain (eqs. 14-15 Kd_x, Kd_y)"),
    ParamSpec("FL_KP_Z", 25.0, 0.0, 400.0, "1/s^2", "FL altitude gain (eq. 11 Kp_z)"),
    ParamSpec("FL_KD_Z", 9.0, 0.0, 100.0, "1/s", "FL vertical velocity gain (eq. 11 Kd_z)"),
    ParamSpec("FL_KP_RP", 120.0, 0.0, 5000.0, "1/s^2", "FL roll/pitch angle gain (eq. 11 Kp_phi, Kp_theta)"),
    ParamSpec("FL_KD_RP", 18.0, 0.0, 500.0, "1/s", "FL roll/pitch rate gain (eq. 11 Kd_phi, Kd_theta)"),
    ParamSpec("FL_KP_YAW", 40.0, 0.0, 2000.0, "1/s^2", "FL yaw angle gain (eq. 11 Kp_psi)"),
    ParamSpec("FL_KD_YAW", 12.0, 0.0, 200.0, "1/s", "FL yaw rate gain (eq. 11 Kd_psi)"),
    ParamSpec("FL_TILT_MAX", 0.6, 0.05, 1.3, "rad", "Largest tilt the FL/adaptive position loop asks for"),
)

_MIN_UP_ACCEL_M_S2 = 0.1 * GRAVITY_M_S2
"""Least upward specific force the position loop demands (never asks to be pulled down: no inverted flight)."""
_MIN_COS_TILT = 0.2
"""cos(phi) cos(theta) is clamped here in F = m w / (cos phi cos theta): the thrust stays finite near 78 deg."""


@dataclass(frozen=True, slots=True)
class FLGains:
    """The PD gains of eqs. 11 and 14-15 (all per unit mass or inertia) and the tilt limit."""

    kp_xy: float
    kd_xy: float
    kp_z: float
    kd_z: float
    kp_rp: float
    kd_rp: float
    kp_yaw: float
    kd_yaw: float
    tilt_max_rad: float

    @classmethod
    def from_params(cls, params: ParamStore) -> FLGains:
        return cls(kp_xy=params.get("FL_KP_XY"), kd_xy=params.get("FL_KD_XY"), kp_z=params.get("FL_KP_Z"),
                   kd_z=params.get("FL_KD_Z"), kp_rp=params.get("FL_KP_RP"), kd_rp=params.get("FL_KD_RP"),
                   kp_yaw=params.get("FL_KP_YAW"), kd_yaw=params.get("FL_KD_YAW"),
                   tilt_max_rad=params.get("FL_TILT_MAX"))

    @property
    def kp4(self) -> tuple[float, float, float, float]:
        """diag(Kp) over q = (h, phi, theta, psi)."""
        return (self.kp_z, self.kp_rp, self.kp_rp, self.kp_yaw)

    @property
    def kd4(self) -> tuple[float, float, float, float]:
        return (self.kd_z, self.kd_rp, self.kd_rp, self.kd_yaw)


class LawTerms(NamedTuple):
    """What one evaluation of the inverse-dynamics law saw and asked for (for adaptation and logging).

    A NamedTuple rather than a frozen dataclass: it is built 500 times a second and this is 3x cheaper.

    ``q = (h, phi, theta, psi)`` with h = altitude (up, m), angles in rad; ``error`` is
    ``(q - q_des, q_d - q_d_des)`` (8 numbers, yaw wrapped), ``euler_rates`` = (phi_d, theta_d, psi_d).
    """

    q: tuple[float, float, float, float]
    q_des: tuple[float, float, float, float]
    error: tuple[float, float, float, float, float, float, float, float]
    euler_rates: Vec3
    thrust_n: float
    torque_frd_nm: Vec3
    accel_cmd: tuple[float, float, float, float]
    """What the law makes the model do: (h_dd = v_h, body angular acceleration for eta_dd = v)."""


def _atan2_derivs(y: float, yd: float, ydd: float, x: float, xd: float, xdd: float) -> tuple[float, float, float]:
    """atan2(y, x) and its first two time derivatives."""
    r2 = x * x + y * y
    num = yd * x - y * xd
    ang_d = num / r2
    ang_dd = ((ydd * x - y * xdd) * r2 - num * 2.0 * (x * xd + y * yd)) / (r2 * r2)
    return math.atan2(y, x), ang_d, ang_dd


def tilt_feedforward(acc_ned: Vec3, jerk_ned: Vec3, snap_ned: Vec3, yaw: float, yaw_rate: float, yaw_acc: float,
                     ) -> tuple[float, float, float, float, float, float]:
    """Roll, pitch and their first two derivatives that fly a (feed-forward) acceleration exactly.

    ``acc_ned`` is the acceleration the thrust must produce (gravity not included: hover = (0, 0, 0)).
    Returns (phi, phi_d, phi_dd, theta, theta_d, theta_dd), the exact derivatives of the tilt map of
    the module docstring along the trajectory (jerk, snap and the yaw motion).
    """
    an, ae, ad = acc_ned
    jn, je, jd = jerk_ned
    sn, se, sd = snap_ned
    c, s = math.cos(yaw), math.sin(yaw)
    tf = c * an + s * ae
    tr = -s * an + c * ae
    jf = c * jn + s * je
    jr = -s * jn + c * je
    sf = c * sn + s * se
    sr = -s * sn + c * se
    tfd = jf + yaw_rate * tr
    trd = jr - yaw_rate * tf
    tfdd = sf + 2.0 * yaw_rate * jr + yaw_acc * tr - yaw_rate * yaw_rate * tf
    trdd = sr - 2.0 * yaw_rate * jf - yaw_acc * tf - yaw_rate * yaw_rate * tr
    w = max(GRAVITY_M_S2 - ad, _MIN_UP_ACCEL_M_S2)
    wd = -jd
    wdd = -sd
    theta, theta_d, theta_dd = _atan2_derivs(-tf, -tfd, -tfdd, w, wd, wdd)
    n = math.sqrt(tf * tf + w * w)
    nd = (tf * tfd + w * wd) / n
    ndd = (tfd * tfd + tf * tfdd + wd * wd + w * wdd - nd * nd) / n
    phi, phi_d, phi_dd = _atan2_derivs(tr, trd, trdd, n, nd, ndd)
    return phi, phi_d, phi_dd, theta, theta_d, theta_dd


def _euler_with_rates(q_ned_frd: Quat, p: float, q: float, r: float) -> tuple[float, float, float, float, float,
                                                                           float, float, float, float, float]:
    """ZYX Euler angles and their rates from the attitude and body rates (frames.euler_from_quat and
    frames.euler_rates_from_body_rates, inlined for the 500 Hz loop): phi, theta, psi, sin/cos phi, sin/cos theta,
    phi_d, theta_d, psi_d."""
    sin, cos, atan2 = math.sin, math.cos, math.atan2
    qw, qx, qy, qz = q_ned_frd
    phi = atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s_th = 2.0 * (qw * qy - qz * qx)
    theta = math.copysign(math.pi / 2.0, s_th) if abs(s_th) >= 1.0 else math.asin(s_th)
    psi = atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    sphi, cphi = sin(phi), cos(phi)
    sth, cth = sin(theta), cos(theta)
    cth_safe = cth if abs(cth) > 1e-6 else math.copysign(1e-6, cth)
    tth = sth / cth_safe
    phi_d = p + (q * sphi + r * cphi) * tth
    theta_d = q * cphi - r * sphi
    psi_d = (q * sphi + r * cphi) / cth_safe
    return phi, theta, psi, sphi, cphi, sth, cth, phi_d, theta_d, psi_d


def _desired_tilt(state: VehicleState, sp: TrajectoryPoint, gains: FLGains, m: float, w_up: float, psi: float,
                  dist: Vec3, drag_n_s_m: float) -> tuple[float, float, float, float, float, float]:
    """The horizontal PD (eqs. 14-15, NED) as a desired roll and pitch (eqs. 12-13) with their feed-forward
    derivatives: phi_des, theta_des, phi_d_des, phi_dd_des, theta_d_des, theta_dd_des."""
    sin, cos, atan2 = math.sin, math.cos, math.atan2
    pn, pe, _ = state.pos_ned_m
    vn, ve, _ = state.vel_ned_m_s
    pdn, pde, _ = sp.pos_ned_m
    vdn, vde, _ = sp.vel_ned_m_s
    adn, ade, add = sp.acc_ned_m_s2
    kp_xy, kd_xy = gains.kp_xy, gains.kd_xy
    dn, de, dd = dist
    # ---- horizontal PD, eqs. 14-15, in NED ---------------------------------------------------------
    a_n = adn - kp_xy * (pn - pdn) - kd_xy * (vn - vdn) - dn / m
    a_e = ade - kp_xy * (pe - pde) - kd_xy * (ve - vde) - de / m
    cpsi, spsi = cos(psi), sin(psi)
    a_f = cpsi * a_n + spsi * a_e
    a_r = -spsi * a_n + cpsi * a_e
    a_h = math.sqrt(a_f * a_f + a_r * a_r)
    a_h_max = w_up * math.tan(gains.tilt_max_rad)
    if a_h > a_h_max:                                               # tilt limit: keep direction, cut size
        a_f *= a_h_max / a_h
        a_r *= a_h_max / a_h
    # desired roll/pitch, eqs. 12-13 in NED/FRD (exact inversion of the thrust direction)
    theta_des = atan2(-a_f, w_up)
    phi_des = atan2(a_r, math.sqrt(a_f * a_f + w_up * w_up))
    # feed-forward derivatives of the tilt from the trajectory's jerk and snap (and the disturbance)
    ff_acc = (adn - dn / m, ade - de / m, add - dd / m)
    jerk, snap = sp.jerk_ned_m_s3, sp.snap_ned_m_s4
    if drag_n_s_m:
        kdm = drag_n_s_m / m
        jerk = (jerk[0] + kdm * adn, jerk[1] + kdm * ade, jerk[2])
        snap = (snap[0] + kdm * sp.jerk_ned_m_s3[0], snap[1] + kdm * sp.jerk_ned_m_s3[1], snap[2])
    _, phi_d_des, phi_dd_des, _, theta_d_des, theta_dd_des = tilt_feedforward(
        ff_acc, jerk, snap, psi, sp.yaw_rate_rad_s, sp.yaw_acc_rad_s2)
    return phi_des, theta_des, phi_d_des, phi_dd_des, theta_d_des, theta_dd_des



def inverse_dynamics_law(state: VehicleState, sp: TrajectoryPoint, gains: FLGains,
                         alpha: tuple[float, float, float, float, float], dist_ned_n: Vec3,
                         drag_n_s_m: float = 0.0) -> LawTerms:
    """Eqs. 9-15 with the model ``alpha = [m, I_roll, I_pitch, I_yaw, m r]`` (eq. 7): u = M(q) v + g(q).

    ``dist_ned_n`` is the external force to cancel; ``drag_n_s_m`` adds the nominal drag at the setpoint
    velocity, ``-drag * v_des`` (horizontal), to it (and its derivatives to the tilt feed-forward).
    """
    m, ixx, iyy, izz, mr = alpha
    g = GRAVITY_M_S2
    pd = state.pos_ned_m[2]
    vd = state.vel_ned_m_s[2]
    p, q, r = state.rate_frd_rad_s
    # The setpoint and gains unpacked once (local variables: the 500 Hz path).
    pdd = sp.pos_ned_m[2]
    vdn, vde, vdd = sp.vel_ned_m_s
    add = sp.acc_ned_m_s2[2]
    yaw_des, yaw_rate_des, yaw_acc_des = sp.yaw_rad, sp.yaw_rate_rad_s, sp.yaw_acc_rad_s2
    kp_rp, kd_rp = gains.kp_rp, gains.kd_rp
    phi, theta, psi, sphi, cphi, sth, cth, phi_d, theta_d, psi_d = _euler_with_rates(state.q_ned_frd, p, q, r)
    dn, de, dd = dist_ned_n[0] - drag_n_s_m * vdn, dist_ned_n[1] - drag_n_s_m * vde, dist_ned_n[2]

    # ---- the paper's z is up: altitude h = -down, converted here, once -------------------------------
    h, h_d = -pd, -vd
    h_des, h_d_des, h_dd_des = -pdd, -vdd, -add
    e_h, e_hd = h - h_des, h_d - h_d_des
    v_h = h_dd_des - gains.kp_z * e_h - gains.kd_z * e_hd                        # eq. 11, row z
    w_up = g + v_h + dd / m                       # upward specific force the thrust must give (+ disturbance)
    w_up = max(w_up, _MIN_UP_ACCEL_M_S2)

    phi_des, theta_des, phi_d_des, phi_dd_des, theta_d_des, theta_dd_des = _desired_tilt(
        state, sp, gains, m, w_up, psi, (dn, de, dd), drag_n_s_m)

    # ---- attitude PD, eq. 11 rows phi, theta, psi ------------------------------------------------------
    e_phi, e_phid = phi - phi_des, phi_d - phi_d_des
    e_th, e_thd = theta - theta_des, theta_d - theta_d_des
    e_psi = (psi - yaw_des + math.pi) % (2.0 * math.pi) - math.pi
    e_psid = psi_d - yaw_rate_des
    v_phi = phi_dd_des - kp_rp * e_phi - kd_rp * e_phid
    v_th = theta_dd_des - kp_rp * e_th - kd_rp * e_thd
    v_psi = yaw_acc_des - gains.kp_yaw * e_psi - gains.kd_yaw * e_psid

    # ---- u = M(q) v + g(q), eq. 9 ----------------------------------------------------------------------
    cc = max(cphi * cth, _MIN_COS_TILT)
    thrust = m * w_up / cc                                      # F = m (g + h_dd) / (cos phi cos theta), eq. 1
    # body angular acceleration for eta_dd = v: omega_d = E(eta) v + E_dot(eta, eta_d) eta_d (ZYX kinematics)
    wdx = v_phi - v_psi * sth - psi_d * theta_d * cth
    wdy = (v_th * cphi + v_psi * sphi * cth - theta_d * phi_d * sphi + psi_d * phi_d * cphi * cth
           - psi_d * theta_d * sphi * sth)
    wdz = (-v_th * sphi + v_psi * cphi * cth - theta_d * phi_d * cphi - psi_d * phi_d * sphi * cth
           - psi_d * theta_d * cphi * sth)
    # tau = J omega_d + omega x J omega - m r g (sin phi, sin theta, 0)   (eq. 4's pendulum terms)
    tx = ixx * wdx + (izz - iyy) * q * r - mr * g * sphi
    ty = iyy * wdy + (ixx - izz) * r * p - mr * g * sth
    tz = izz * wdz + (iyy - ixx) * p * q
    return LawTerms((h, phi, theta, psi), (h_des, phi_des, theta_des, yaw_des),
                    (e_h, e_phi, e_th, e_psi, e_hd, e_phid, e_thd, e_psid),
                    (phi_d, theta_d, psi_d), thrust, (tx, ty, tz),
                    (w_up - g - dd / m, wdx, wdy, wdz))


class FeedbackLinearizationController:
    """Paper III: u = M(q) v + g(q) with the nominal model NOM_* and the gains FL_*.

    Gains and the model are re-read when ``params.version`` changes. ``last_terms`` holds the last
    evaluation (errors, desired attitude) for logging.
    """

    name = "fl"

    def __init__(self, params: ParamStore, model: NominalModel | None = None) -> None:
        self._params = params
        self._fixed_model = model
        self._version = -1
        self._gains = FLGains.from_params(params)
        self._model = model or NominalModel.from_params(params)
        self._alpha = self._model.alpha
        self._dist: Vec3 = (0.0, 0.0, 0.0)
        self.last_terms: LawTerms | None = None
        self._sync()

    def _sync(self) -> None:
        if self._params.version != self._version:
            self._version = self._params.version
            self._gains = FLGains.from_params(self._params)
            self._model = self._fixed_model or NominalModel.from_params(self._params)
            self._alpha = self._model.alpha

    @property
    def model(self) -> NominalModel:
        return self._model

    @property
    def gains(self) -> FLGains:
        return self._gains

    def reset(self) -> None:
        self._dist = (0.0, 0.0, 0.0)
        self.last_terms = None

    def set_disturbance_force_ned(self, force_ned_n: Vec3) -> None:
        self._dist = check_force(force_ned_n)

    def update(self, state: VehicleState, setpoint: TrajectoryPoint, dt_s: float,
               saturation: Saturation = NO_SATURATION) -> Wrench:
        check_dt(dt_s)
        if self._params.version != self._version:
            self._sync()
        terms = inverse_dynamics_law(state, setpoint, self._gains, self._alpha, self._dist,
                                     self._model.linear_drag_n_s_m)
        self.last_terms = terms
        return Wrench(terms.thrust_n, terms.torque_frd_nm)
