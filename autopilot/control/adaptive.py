"""The paper's adaptive inverse-dynamics controller (section IV, eqs. 17-22), with projection and freezing.

Control law (eq. 17): ``u = M_hat v + g_hat``, the feedback-linearized law of
:mod:`autopilot.control.feedback_linearization` (same gains FL_*, same NED conversion, same exact
Euler-to-body-torque map) evaluated with the estimate ``alpha_hat = [m, I_roll, I_pitch, I_yaw, m r]``
(eq. 7) instead of the fixed nominal model.

Parametric model (eq. 6, extended to the exact attitude map). The plant's generalised forces are linear
in alpha: ``u = Y(q, q_d, q_dd) alpha`` with, for q = (h up, phi, theta, psi) and body rates (p, q, r),
body angular acceleration (wx, wy, wz):

    row F:     [ (g + h_dd)/(c_phi c_theta),  0,    0,    0,    0           ]      (eq. 6, row 1)
    row tau_x: [ 0,                           wx,  -q r,  q r, -g sin(phi)  ]      (eq. 6 row 2 + gyroscopic)
    row tau_y: [ 0,                           r p,  wy,  -r p, -g sin(theta)]
    row tau_z: [ 0,                          -p q,  p q,  wz,   0           ]

and ``M(alpha) = diag(m / (c_phi c_theta), J E(eta))`` (eq. 8 with the exact kinematics), so
``M_hat^-1 = diag(c_phi c_theta / m_hat, E^-1 J_hat^-1)``; ``E^-1`` is the body-rate-to-Euler-rate matrix.

Error dynamics and the sign of the adaptation law (eqs. 18-22). With ``alpha_tilde = alpha_hat - alpha``,
``x = (e, e_d)``, ``e = q - q_des``: applying u to the plant, ``M(alpha) q_dd + n(alpha) = M_hat v + n_hat``,
so ``M_hat (q_dd - v) = Y alpha_tilde`` and, with v of eq. 11 (sign-fixed),

    x_d = A x + B phi alpha_tilde,    A = [[0, I], [-Kp, -Kd]] (eq. 20),  B = [0; I] (eq. 22),
    phi = M_hat^-1 Y                                                        (eq. 19)

Take ``V = x^T P x + alpha_tilde^T Gamma alpha_tilde`` with ``A^T P + P A = -Q`` (eq. 21; P from
``scipy.linalg.solve_continuous_lyapunov(A^T, -Q)``, Q > 0 diagonal, see "Tuning" below). Then

    V_d = -x^T Q x + 2 alpha_tilde^T (phi^T B^T P x + Gamma alpha_hat_d)

and the law ``alpha_hat_d = -Gamma^-1 phi^T B^T P x`` makes ``V_d = -x^T Q x <= 0``. The paper's eq. 18 has a
plus sign: the same law written with ``e = q_des - q``. (True alpha is constant, so alpha_tilde_d = alpha_hat_d.)
Check of the direction: a too-small m_hat leaves the vehicle low, e_h < 0, the z-row of ``B^T P x`` < 0,
phi_z1 = (g + h_dd)/m_hat > 0, hence m_hat_d > 0.

Measured acceleration (Y needs q_dd): h_dd from the accelerometer (``state.specific_force_frd_m_s2``
rotated to NED, plus gravity, up positive); the body angular acceleration from a finite difference of the
gyro rates, both low-passed at ADP_ACC_LPF (first order). The paper's law is kept rather than a filtered
regressor form because the accelerometer measures h_dd directly (the row that matters: the mass) and
the attitude rows only carry small inertia corrections.

Option ADP_Y_MEAS = 0 avoids q_dd altogether: Y is evaluated at the law's commanded accelerations (what
q_dd equals once alpha_hat is right); the error this makes in the error equation is second order in
alpha_tilde. In the rigid-body tests both behave alike.

Tuning and what the adaptation can and cannot do (rigid-body model with the 30 ms motor lag, 500 Hz):
  - Q (ADP_Q_AUTO = 1): the rate weights are chosen per axis as q_pos (Kd^2 - Kp) / Kp^2
    (:func:`step_neutral_rate_weights`), for which a step error (a change of setpoint, an initial offset)
    integrates to no net change of alpha_hat to first order. The adaptation cannot tell an initial error
    from a parameter error; with Q = I a 1 m altitude step with the true model drags m_hat down to its lower
    bound, with these weights it stays within 15 % and is back within 3 s;
  - mass (Gamma 1): from the paper's m = 0.05 the z error of FL with that model (1.0 m at FL_KP_Z = 25)
    is gone within ~5 s; m_hat settles at the true 0.18;
  - inertias and m r (Gamma 1e5, 1e6: slow on purpose): the attitude rows do not identify the inertias.
    Their error x also contains what the motor lag and the cascade cause (the feedback part of the
    desired roll/pitch from the x/y loop has no derivative feed-forward), which the law reads as "more
    inertia" and raises I_hat until the projection or an equilibrium; as in the paper's Fig. 8, the
    estimates settle at values unlike the true ones. With the true mass the tracking barely depends on them.

Keeping alpha_hat physical: after each Euler step alpha_hat is clamped into the box [ADP_M_MIN, ADP_M_MAX],
[ADP_I_MIN, ADP_I_MAX] (x3), [-ADP_MR_MAX, ADP_MR_MAX]. For a diagonal Gamma this is the projection in the
Gamma metric, which keeps V_d <= 0 when the true alpha is inside the box. Adaptation freezes while the
mixer reports any saturation (the error dynamics above assume u was applied) and while
``set_adaptation_enabled(False)`` (e.g. on the ground).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from autopilot.control.base import ControllerError, NominalModel, check_dt, check_force
from autopilot.control.feedback_linearization import FLGains, LawTerms, inverse_dynamics_law
from autopilot.model.frames import GRAVITY_M_S2, Vec3
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import NO_SATURATION, Saturation, TrajectoryPoint, VehicleState, Wrench

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("ADP_GAM_M", 1.0, 1e-3, 1e12, "-", "Adaptation Gamma for the mass (eq. 18; rate ~ 1/Gamma)"),
    ParamSpec("ADP_GAM_IXX", 1.0e5, 1e-3, 1e15, "-", "Adaptation Gamma for I_roll"),
    ParamSpec("ADP_GAM_IYY", 1.0e5, 1e-3, 1e15, "-", "Adaptation Gamma for I_pitch"),
    ParamSpec("ADP_GAM_IZZ", 1.0e5, 1e-3, 1e15, "-", "Adaptation Gamma for I_yaw"),
    ParamSpec("ADP_GAM_MR", 1.0e6, 1e-3, 1e15, "-", "Adaptation Gamma for m r"),
    ParamSpec("ADP_Q_POS", 1.0, 1e-6, 1e6, "-", "Lyapunov Q weight on the position/angle errors (eq. 21)"),
    ParamSpec("ADP_Q_VEL", 0.2, 1e-6, 1e6, "-", "Lyapunov Q weight on the rate errors (eq. 21), if not auto"),
    ParamSpec("ADP_Q_AUTO", 1.0, 0.0, 1.0, "bool",
              "1: Q's rate weights per axis q_pos (Kd^2 - Kp) / Kp^2 (step-neutral); 0: ADP_Q_VEL"),
    ParamSpec("ADP_M_MIN", 0.02, 0.001, 100.0, "kg", "Projection: least mass estimate"),
    ParamSpec("ADP_M_MAX", 1.0, 0.001, 100.0, "kg", "Projection: largest mass estimate"),
    ParamSpec("ADP_I_MIN", 5.0e-5, 1e-8, 10.0, "kg m^2", "Projection: least moment of inertia estimate"),
    ParamSpec("ADP_I_MAX", 5.0e-3, 1e-8, 10.0, "kg m^2", "Projection: largest moment of inertia estimate"),
    ParamSpec("ADP_MR_MAX", 0.005, 0.0, 1.0, "kg m", "Projection: largest |m r| estimate"),
    ParamSpec("ADP_ACC_LPF", 30.0, 0.1, 250.0, "Hz", "Low-pass cutoff of the measured accelerations in Y"),
    ParamSpec("ADP_Y_MEAS", 1.0, 0.0, 1.0, "bool",
              "Regressor Y from measured accelerations (1, the paper) or from the law's commanded ones (0)"),
)


def closed_loop_matrix(kp4: tuple[float, ...], kd4: tuple[float, ...]) -> np.ndarray:
    """A_cl of eq. 20."""
    a = np.zeros((8, 8))
    a[:4, 4:] = np.eye(4)
    a[4:, :4] = -np.diag(kp4)
    a[4:, 4:] = -np.diag(kd4)
    return a


def step_neutral_rate_weights(kp4: tuple[float, ...], kd4: tuple[float, ...], q_pos: float) -> tuple[float, ...]:
    """Rate weights of Q for which a step error leaves no net first-order drift in alpha_hat.

    Per axis, a step e(0) = e0 decays with e_dd + Kd e_d + Kp e = 0, so int e dt = Kd e0 / Kp and
    int (B^T P x) dt = e0 (P12 Kd / Kp - P22). With P12 = q_pos / (2 Kp), P22 = (q_vel + q_pos / Kp) / (2 Kd)
    this vanishes for q_vel = q_pos (Kd^2 - Kp) / Kp^2 (positive when the damping exceeds 0.5).
    """
    return tuple(max(q_pos * (kd * kd - kp) / (kp * kp), 1e-6 * q_pos) for kp, kd in zip(kp4, kd4, strict=True))


def lyapunov_p(kp4: tuple[float, ...], kd4: tuple[float, ...], q_pos: float,
               q_vel: float | tuple[float, ...]) -> np.ndarray:
    """P of eq. 21: the solution of A^T P + P A = -Q for A of eq. 20 (8x8), Q = diag(q_pos I4, q_vel (I4))."""
    a = closed_loop_matrix(kp4, kd4)
    if np.max(np.linalg.eigvals(a).real) >= 0.0:
        raise ControllerError(f"eq. 20's A_cl must be Hurwitz: need every Kp > 0 and Kd > 0, got Kp={kp4} Kd={kd4}")
    q_v = list(q_vel) if isinstance(q_vel, tuple) else [q_vel] * 4
    q = np.diag([q_pos] * 4 + q_v)
    p = scipy.linalg.solve_continuous_lyapunov(a.T, -q)
    return np.asarray(0.5 * (p + p.T))


class AdaptiveController:
    """Paper IV: u = M_hat v + g_hat, alpha_hat_d = -Gamma^-1 phi^T B^T P x, projected, frozen under saturation.

    ``alpha_hat`` starts at the nominal model NOM_* (the experiments set the paper's wrong values there).
    """

    name = "adaptive"

    def __init__(self, params: ParamStore, model: NominalModel | None = None) -> None:
        self._params = params
        self._fixed_model = model
        self._version = -1
        self._nominal = (model or NominalModel.from_params(params)).alpha
        self._drag = (model or NominalModel.from_params(params)).linear_drag_n_s_m
        self._alpha = self._nominal
        self._dist: Vec3 = (0.0, 0.0, 0.0)
        self._enabled = True
        self.last_terms: LawTerms | None = None
        self._gains = FLGains.from_params(params)
        self._p_e: tuple[float, ...] = (0.0,) * 4
        self._p_v: tuple[float, ...] = (0.0,) * 4
        self._p_matrix = np.zeros((8, 8))
        self._q_diag: tuple[float, ...] = (1.0,) * 8
        self._inv_gamma: tuple[float, ...] = (0.0,) * 5
        self._lo: tuple[float, ...] = (0.0,) * 5
        self._hi: tuple[float, ...] = (0.0,) * 5
        self._lpf_hz = 30.0
        self._measured = True
        self._reset_filters()
        self._sync()

    # ---- configuration ---------------------------------------------------------------------------------
    def _sync(self) -> None:
        p = self._params
        if p.version == self._version:
            return
        self._version = p.version
        self._gains = FLGains.from_params(p)
        q_pos = p.get("ADP_Q_POS")
        q_vel: float | tuple[float, ...] = (
            step_neutral_rate_weights(self._gains.kp4, self._gains.kd4, q_pos) if p.get("ADP_Q_AUTO") >= 0.5
            else p.get("ADP_Q_VEL"))
        self._q_diag = (q_pos,) * 4 + (q_vel if isinstance(q_vel, tuple) else (q_vel,) * 4)
        pm = lyapunov_p(self._gains.kp4, self._gains.kd4, q_pos, q_vel)
        self._p_matrix = pm
        bp = pm[4:, :]                                                            # B^T P (4x8)
        self._p_e = tuple(float(bp[i, i]) for i in range(4))
        self._p_v = tuple(float(bp[i, 4 + i]) for i in range(4))
        block = np.zeros_like(bp)
        for i in range(4):
            block[i, i], block[i, 4 + i] = bp[i, i], bp[i, 4 + i]
        if not np.allclose(bp, block, rtol=0.0, atol=1e-12 * float(np.max(np.abs(bp)))):
            raise ControllerError("P of eq. 21 is not per-axis block diagonal")    # cannot happen for diagonal K, Q
        self._inv_gamma = tuple(1.0 / p.get(n) for n in ("ADP_GAM_M", "ADP_GAM_IXX", "ADP_GAM_IYY",
                                                         "ADP_GAM_IZZ", "ADP_GAM_MR"))
        m_lo, m_hi, i_lo, i_hi = p.get("ADP_M_MIN"), p.get("ADP_M_MAX"), p.get("ADP_I_MIN"), p.get("ADP_I_MAX")
        if m_lo >= m_hi or i_lo >= i_hi:
            raise ControllerError(f"adaptive projection box is empty: ADP_M_MIN={m_lo} ADP_M_MAX={m_hi} "
                                  f"ADP_I_MIN={i_lo} ADP_I_MAX={i_hi}")
        mr = p.get("ADP_MR_MAX")
        self._lo = (m_lo, i_lo, i_lo, i_lo, -mr)
        self._hi = (m_hi, i_hi, i_hi, i_hi, mr)
        self._lpf_hz = p.get("ADP_ACC_LPF")
        self._measured = p.get("ADP_Y_MEAS") >= 0.5
        nominal_model = self._fixed_model or NominalModel.from_params(p)
        self._drag = nominal_model.linear_drag_n_s_m
        nominal = nominal_model.alpha
        if nominal != self._nominal:
            self._nominal = nominal
            self._alpha = nominal
        self._alpha = self._project(self._alpha)

    def _project(self, a: tuple[float, ...]) -> tuple[float, float, float, float, float]:
        lo, hi = self._lo, self._hi
        return (min(hi[0], max(lo[0], a[0])), min(hi[1], max(lo[1], a[1])), min(hi[2], max(lo[2], a[2])),
                min(hi[3], max(lo[3], a[3])), min(hi[4], max(lo[4], a[4])))

    def _reset_filters(self) -> None:
        self._prev_rate: Vec3 | None = None
        self._wdot: Vec3 = (0.0, 0.0, 0.0)
        self._hdd = 0.0

    # ---- public ----------------------------------------------------------------------------------------
    @property
    def alpha_hat(self) -> tuple[float, float, float, float, float]:
        """The current estimate [m, I_roll, I_pitch, I_yaw, m r] (kg, kg m^2 x3, kg m)."""
        return self._alpha

    @property
    def lyapunov_matrix(self) -> np.ndarray:
        """P of eq. 21 (8x8, a copy)."""
        return self._p_matrix.copy()

    @property
    def lyapunov_q(self) -> tuple[float, ...]:
        """The diagonal of Q used for P (8 numbers)."""
        return self._q_diag

    @property
    def gains(self) -> FLGains:
        return self._gains

    def set_adaptation_enabled(self, enabled: bool) -> None:
        """Pause (False) or resume adaptation, e.g. while landed; the control law keeps running."""
        self._enabled = bool(enabled)

    def reset(self) -> None:
        """alpha_hat back to the nominal model; filters and the disturbance force cleared."""
        self._alpha = self._project(self._nominal)
        self._dist = (0.0, 0.0, 0.0)
        self._reset_filters()
        self.last_terms = None

    def set_disturbance_force_ned(self, force_ned_n: Vec3) -> None:
        self._dist = check_force(force_ned_n)

    def update(self, state: VehicleState, setpoint: TrajectoryPoint, dt_s: float,
               saturation: Saturation = NO_SATURATION) -> Wrench:
        check_dt(dt_s)
        self._sync()
        self._filter_accelerations(state, dt_s)
        alpha = self._alpha
        terms = inverse_dynamics_law(state, setpoint, self._gains, alpha, self._dist, self._drag)
        self.last_terms = terms
        if self._enabled and not saturation.any:
            self._adapt(state, terms, alpha, dt_s)
        return Wrench(thrust_n=terms.thrust_n, torque_frd_nm=terms.torque_frd_nm)

    # ---- internals -------------------------------------------------------------------------------------
    def _filter_accelerations(self, state: VehicleState, dt_s: float) -> None:
        """Low-passed measured h_dd (up) and body angular acceleration for the regressor Y."""
        k = 1.0 - math.exp(-2.0 * math.pi * self._lpf_hz * dt_s)
        qw, qx, qy, qz = state.q_ned_frd
        fx, fy, fz = state.specific_force_frd_m_s2
        # third row of R (FRD -> NED): the down component of the specific force; + g gives the acceleration
        down = 2.0 * (qx * qz - qw * qy) * fx + 2.0 * (qy * qz + qw * qx) * fy + (1.0 - 2.0 * (qx * qx + qy * qy)) * fz
        hdd = -(down + GRAVITY_M_S2)                                           # up positive (paper's z)
        self._hdd += k * (hdd - self._hdd)
        rate = state.rate_frd_rad_s
        prev = self._prev_rate
        if prev is not None:
            w0, w1, w2 = self._wdot
            self._wdot = (w0 + k * ((rate[0] - prev[0]) / dt_s - w0), w1 + k * ((rate[1] - prev[1]) / dt_s - w1),
                          w2 + k * ((rate[2] - prev[2]) / dt_s - w2))
        self._prev_rate = rate

    def _adapt(self, state: VehicleState, terms: LawTerms, alpha: tuple[float, ...], dt_s: float) -> None:
        g = GRAVITY_M_S2
        m, ixx, iyy, izz, _ = alpha
        _, phi, theta, _ = terms.q
        p, q, r = state.rate_frd_rad_s
        if self._measured:
            hdd, (wx, wy, wz) = self._hdd, self._wdot
        else:
            hdd, wx, wy, wz = terms.accel_cmd
        sphi, cphi = math.sin(phi), math.cos(phi)
        sth, cth = math.sin(theta), math.cos(theta)
        cth = cth if abs(cth) > 1e-6 else math.copysign(1e-6, cth)
        # s = B^T P x (4). Kp, Kd and Q diagonal make P per-axis 2x2 blocks: s_i = P[4+i, i] e_i + P[4+i, 4+i] e_d_i
        x = terms.error
        pe, pv = self._p_e, self._p_v
        s0 = pe[0] * x[0] + pv[0] * x[4]
        s1 = pe[1] * x[1] + pv[1] * x[5]
        s2 = pe[2] * x[2] + pv[2] * x[6]
        s3 = pe[3] * x[3] + pv[3] * x[7]
        # phi = M_hat^-1 Y (eq. 19). Row z: (c c / m_hat) (g + h_dd)/(c c) = (g + h_dd)/m_hat (column m only).
        phi_z = (g + hdd) / m
        # attitude rows: E^-1 J_hat^-1 Y_att, Y_att columns (Ixx, Iyy, Izz, mr) per body axis:
        # tau_x: (wx, -q r, q r, -g s_phi); tau_y: (r p, wy, -r p, -g s_theta); tau_z: (-p q, p q, wz, 0)
        yx = (wx / ixx, -q * r / ixx, q * r / ixx, -g * sphi / ixx)
        yy = (r * p / iyy, wy / iyy, -r * p / iyy, -g * sth / iyy)
        yz = (-p * q / izz, p * q / izz, wz / izz, 0.0)
        # E^-1 rows: (1, s_phi t_theta, c_phi t_theta), (0, c_phi, -s_phi), (0, s_phi/c_theta, c_phi/c_theta)
        tth = sth / cth
        e10, e11, e12 = 1.0, sphi * tth, cphi * tth
        e21, e22 = cphi, -sphi
        e31, e32 = sphi / cth, cphi / cth
        # alpha_hat_d_j = -Gamma_j^-1 sum_i phi_ij s_i ; the attitude contribution is sum_i s_i (E^-1 y)_i,j
        # = (E^-T s) . y ; E^-T s = (s1 e10, s1 e11 + s2 e21 + s3 e31, s1 e12 + s2 e22 + s3 e32)
        u0 = s1 * e10
        u1 = s1 * e11 + s2 * e21 + s3 * e31
        u2 = s1 * e12 + s2 * e22 + s3 * e32
        ig = self._inv_gamma
        a = self._alpha
        new = (a[0] - dt_s * ig[0] * phi_z * s0,
               a[1] - dt_s * ig[1] * (u0 * yx[0] + u1 * yy[0] + u2 * yz[0]),
               a[2] - dt_s * ig[2] * (u0 * yx[1] + u1 * yy[1] + u2 * yz[1]),
               a[3] - dt_s * ig[3] * (u0 * yx[2] + u1 * yy[2] + u2 * yz[2]),
               a[4] - dt_s * ig[4] * (u0 * yx[3] + u1 * yy[3] + u2 * yz[3]))
        self._alpha = self._project(new)
