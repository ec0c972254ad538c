"""Geometric tracking control on SE(3) (T. Lee, M. Leok, N. H. McClamroch, CDC 2010), beyond the paper.

Lee et al. already write the inertial frame with e3 pointing **down** and the thrust along -b3, so their
equations are NED/FRD as printed. With ``ex = x - x_d``, ``ev = v - v_d`` and the disturbance force d:

    F_des = -kx ex - kv ev - m g e3 + m a_d - d        (the force the rotors must make, NED; hover: -m g e3)
    f     = -F_des . R e3                                                      (collective thrust >= 0)
    b3d   = -F_des / |F_des|,   b2d = b3d x b1c / |b3d x b1c|,   b1d = b2d x b3d,   Rd = [b1d b2d b3d]
    e_R   = 1/2 vee(Rd^T R - R^T Rd),     e_Om = Om - R^T Rd Om_d
    tau   = -kR e_R - kOm e_Om + Om x J Om - J (hat(Om) R^T Rd Om_d - R^T Rd Om_d_dot)

with ``b1c = (cos yaw_d, sin yaw_d, 0)``. (Lee's f is ``-(-kx ex - kv ev - m g e3 + m a_d) . R e3``; the
brief's "-(kx ex + kv ev + m g e3 - m a_d) . R e3" is the same expression with the inner sign pulled out
once too often; the thrust is positive at hover here.) Departures, each for a stated reason:
  - the position gains are per unit mass (kx = m GEO_KX, kv = m GEO_KV) and the attitude gains per unit
    inertia, axis by axis (kR = J GEO_KR_*, kOm = J GEO_KW_*), so a mass or inertia change keeps the
    tuning; Lee's proof holds for positive diagonal gains with the same conditions per axis;
  - the tilt of b3d from vertical is limited to GEO_TILT_MAX by shortening the horizontal part of F_des,
    and the upward part of F_des is kept >= 0.1 m g (no commanded free fall or inversion);
  - the nominal drag ``-NOM_DRAG_XY * v_des`` (horizontal) is fed forward as part of d (as in the FL law);
  - Om_d and Om_d_dot are the exact derivatives of Rd along the *feed-forward* (setpoint jerk, snap, yaw
    rate and acceleration; the feedback terms' derivatives are left out, as is usual): zero without them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.base import NominalModel, check_dt, check_force
from autopilot.model.frames import GRAVITY_M_S2, Vec3
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import NO_SATURATION, Saturation, TrajectoryPoint, VehicleState, Wrench

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("GEO_KX", 6.0, 0.0, 100.0, "1/s^2", "Geometric position gain per unit mass (Lee kx / m)"),
    ParamSpec("GEO_KV", 4.2, 0.0, 50.0, "1/s", "Geometric velocity gain per unit mass (Lee kv / m)"),
    ParamSpec("GEO_KR_RP", 120.0, 0.0, 5000.0, "1/s^2", "Geometric roll/pitch attitude gain per unit inertia"),
    ParamSpec("GEO_KW_RP", 18.0, 0.0, 500.0, "1/s", "Geometric roll/pitch rate gain per unit inertia"),
    ParamSpec("GEO_KR_YAW", 40.0, 0.0, 2000.0, "1/s^2", "Geometric yaw attitude gain per unit inertia"),
    ParamSpec("GEO_KW_YAW", 12.0, 0.0, 200.0, "1/s", "Geometric yaw rate gain per unit inertia"),
    ParamSpec("GEO_TILT_MAX", 0.6, 0.05, 1.3, "rad", "Largest tilt of the desired thrust direction"),
)

_MIN_UP_FRACTION = 0.1
"""The upward part of F_des is kept >= this fraction of m g."""


@dataclass(frozen=True, slots=True)
class GeometricGains:
    kx: float
    kv: float
    kr_rp: float
    kw_rp: float
    kr_yaw: float
    kw_yaw: float
    tilt_max_rad: float

    @classmethod
    def from_params(cls, params: ParamStore) -> GeometricGains:
        return cls(kx=params.get("GEO_KX"), kv=params.get("GEO_KV"), kr_rp=params.get("GEO_KR_RP"),
                   kw_rp=params.get("GEO_KW_RP"), kr_yaw=params.get("GEO_KR_YAW"), kw_yaw=params.get("GEO_KW_YAW"),
                   tilt_max_rad=params.get("GEO_TILT_MAX"))


def _cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class GeometricController:
    """Lee-Leok-McClamroch SE(3) tracking with the nominal model NOM_* and the gains GEO_*."""

    name = "geometric"

    def __init__(self, params: ParamStore, model: NominalModel | None = None) -> None:
        self._params = params
        self._fixed_model = model
        self._version = -1
        self._gains = GeometricGains.from_params(params)
        self._model = model or NominalModel.from_params(params)
        self._dist: Vec3 = (0.0, 0.0, 0.0)
        self.last_rd: tuple[Vec3, Vec3, Vec3] | None = None
        """Columns (b1d, b2d, b3d) of the last desired attitude, NED."""
        self.last_omega_d: Vec3 = (0.0, 0.0, 0.0)
        """Last desired angular velocity (rad/s) in the desired body frame (hat(Om_d) = Rd^T Rd_dot)."""
        self.last_omega_d_dot: Vec3 = (0.0, 0.0, 0.0)
        self._sync()

    def _sync(self) -> None:
        if self._params.version != self._version:
            self._version = self._params.version
            self._gains = GeometricGains.from_params(self._params)
            self._model = self._fixed_model or NominalModel.from_params(self._params)

    @property
    def model(self) -> NominalModel:
        return self._model

    def reset(self) -> None:
        self._dist = (0.0, 0.0, 0.0)
        self.last_rd = None

    def set_disturbance_force_ned(self, force_ned_n: Vec3) -> None:
        self._dist = check_force(force_ned_n)

    def update(self, state: VehicleState, setpoint: TrajectoryPoint, dt_s: float,
               saturation: Saturation = NO_SATURATION) -> Wrench:
        check_dt(dt_s)
        self._sync()
        fn, fe, fd, fnorm = self._desired_force(state, setpoint)
        b3d: Vec3 = (-fn / fnorm, -fe / fnorm, -fd / fnorm)

        # ---- attitude of the vehicle --------------------------------------------------------------------
        qw, qx, qy, qz = state.q_ned_frd
        r00, r01, r02 = 1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)
        r10, r11, r12 = 2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)
        r20, r21, r22 = 2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)
        thrust = max(0.0, -(fn * r02 + fe * r12 + fd * r22))                          # f = -F_des . R e3

        # ---- desired attitude Rd = [b1d b2d b3d] ------------------------------------------------------
        cy, sy = math.cos(setpoint.yaw_rad), math.sin(setpoint.yaw_rad)
        b1c: Vec3 = (cy, sy, 0.0)
        c = _cross(b3d, b1c)
        cn = math.sqrt(_dot(c, c))
        if cn < 1e-6:                    # b3d along b1c (a 90 deg tilt): keep the heading from the vehicle
            b1c = (r00, r10, r20)
            c = _cross(b3d, b1c)
            cn = max(math.sqrt(_dot(c, c)), 1e-9)
        b2d: Vec3 = (c[0] / cn, c[1] / cn, c[2] / cn)
        b1d = _cross(b2d, b3d)
        self.last_rd = (b1d, b2d, b3d)
        self.last_omega_d, self.last_omega_d_dot = self._feed_forward(setpoint, fnorm, (b1d, b2d, b3d), b1c, c, cn,
                                                                      cy, sy)
        rot = ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22))
        return Wrench(thrust_n=thrust, torque_frd_nm=self._torque(state, rot, (b1d, b2d, b3d)))

    def _desired_force(self, state: VehicleState, sp: TrajectoryPoint) -> tuple[float, float, float, float]:
        """F_des (NED, N), tilt-limited and never pointing down, and its norm."""
        gn = self._gains
        m = self._model.mass_kg
        g = GRAVITY_M_S2
        x, v = state.pos_ned_m, state.vel_ned_m_s
        drag = self._model.linear_drag_n_s_m                  # nominal drag at v_des, fed forward with d
        dn, de, dd = (self._dist[0] - drag * sp.vel_ned_m_s[0], self._dist[1] - drag * sp.vel_ned_m_s[1],
                      self._dist[2])

        # ---- translational: F_des (NED, N) --------------------------------------------------------------
        fn = m * (-gn.kx * (x[0] - sp.pos_ned_m[0]) - gn.kv * (v[0] - sp.vel_ned_m_s[0]) + sp.acc_ned_m_s2[0]) - dn
        fe = m * (-gn.kx * (x[1] - sp.pos_ned_m[1]) - gn.kv * (v[1] - sp.vel_ned_m_s[1]) + sp.acc_ned_m_s2[1]) - de
        fd = m * (-gn.kx * (x[2] - sp.pos_ned_m[2]) - gn.kv * (v[2] - sp.vel_ned_m_s[2]) + sp.acc_ned_m_s2[2] - g) - dd
        up = max(-fd, _MIN_UP_FRACTION * m * g)
        fd = -up
        fh = math.sqrt(fn * fn + fe * fe)
        fh_max = up * math.tan(gn.tilt_max_rad)
        if fh > fh_max:
            fn *= fh_max / fh
            fe *= fh_max / fh
        fnorm = math.sqrt(fn * fn + fe * fe + fd * fd)
        return fn, fe, fd, fnorm

    def _feed_forward(self, sp: TrajectoryPoint, f_ff: float, rd: tuple[Vec3, Vec3, Vec3], b1c: Vec3, c: Vec3,
                      cn: float, cy: float, sy: float) -> tuple[Vec3, Vec3]:
        """Feed-forward Om_d, Om_d_dot (desired body frame) from jerk, snap and yaw derivatives."""
        b1d, b2d, b3d = rd
        m = self._model.mass_kg
        drag = self._model.linear_drag_n_s_m
        j, s = sp.jerk_ned_m_s3, sp.snap_ned_m_s4
        if drag:
            kdm = drag / m
            j = (j[0] + kdm * sp.acc_ned_m_s2[0], j[1] + kdm * sp.acc_ned_m_s2[1], j[2])
            s = (s[0] + kdm * sp.jerk_ned_m_s3[0], s[1] + kdm * sp.jerk_ned_m_s3[1], s[2])
        j3 = _dot(j, b3d)
        k1 = m / f_ff
        b3_d: Vec3 = (-k1 * (j[0] - j3 * b3d[0]), -k1 * (j[1] - j3 * b3d[1]), -k1 * (j[2] - j3 * b3d[2]))
        f_d = -m * j3
        f_dd = -m * _dot(s, b3d) + f_ff * _dot(b3_d, b3_d)
        b3_dd: Vec3 = ((-m * s[0] - f_dd * b3d[0] - 2.0 * f_d * b3_d[0]) / f_ff,
                       (-m * s[1] - f_dd * b3d[1] - 2.0 * f_d * b3_d[1]) / f_ff,
                       (-m * s[2] - f_dd * b3d[2] - 2.0 * f_d * b3_d[2]) / f_ff)
        yr, ya = sp.yaw_rate_rad_s, sp.yaw_acc_rad_s2
        b1c_d: Vec3 = (-yr * sy, yr * cy, 0.0)
        b1c_dd: Vec3 = (-ya * sy - yr * yr * cy, ya * cy - yr * yr * sy, 0.0)
        c_d = _cross(b3_d, b1c)
        c_d2 = _cross(b3d, b1c_d)
        c_d = (c_d[0] + c_d2[0], c_d[1] + c_d2[1], c_d[2] + c_d2[2])
        wdx = -_dot(b2d, b3_d)
        wdy = _dot(b1d, b3_d)
        wdz = -_dot(b1d, c_d) / cn
        c_dd_a = _cross(b3_dd, b1c)
        c_dd_b = _cross(b3_d, b1c_d)
        c_dd_c = _cross(b3d, b1c_dd)
        c_dd = (c_dd_a[0] + 2.0 * c_dd_b[0] + c_dd_c[0], c_dd_a[1] + 2.0 * c_dd_b[1] + c_dd_c[1],
                c_dd_a[2] + 2.0 * c_dd_b[2] + c_dd_c[2])
        b1d_d = (wdz * b2d[0] - wdy * b3d[0], wdz * b2d[1] - wdy * b3d[1], wdz * b2d[2] - wdy * b3d[2])
        b1_c_d = _dot(b1d, c_d)
        wddz = -(_dot(b1d_d, c_d) + _dot(b1d, c_dd)) / cn + b1_c_d * _dot(c, c_d) / (cn * cn * cn)
        wddx = -(_dot(b2d, b3_dd) - wdz * wdy)
        wddy = _dot(b1d, b3_dd) - wdz * wdx
        return (wdx, wdy, wdz), (wddx, wddy, wddz)

    def _torque(self, state: VehicleState, rot: tuple[Vec3, Vec3, Vec3], rd: tuple[Vec3, Vec3, Vec3]) -> Vec3:
        """The body torque from the attitude and rate errors and the feed-forward (the last Om_d, Om_d_dot)."""
        gn = self._gains
        jx, jy, jz = self._model.inertia_kg_m2
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = rot
        b1d, b2d, b3d = rd
        wdx, wdy, wdz = self.last_omega_d
        wddx, wddy, wddz = self.last_omega_d_dot
        # ---- errors: e_R = 1/2 vee(Rd^T R - R^T Rd), e_Om = Om - R^T Rd Om_d ---------------------------
        # M = Rd^T R: M_ij = bid . (column j of R)
        col0: Vec3 = (r00, r10, r20)
        col1: Vec3 = (r01, r11, r21)
        col2: Vec3 = (r02, r12, r22)
        m01, m02 = _dot(b1d, col1), _dot(b1d, col2)
        m10, m12 = _dot(b2d, col0), _dot(b2d, col2)
        m20, m21 = _dot(b3d, col0), _dot(b3d, col1)
        # vee of (M - M^T)/2
        erx = 0.5 * (m21 - m12)
        ery = 0.5 * (m02 - m20)
        erz = 0.5 * (m10 - m01)
        # R^T Rd v = R^T (Rd v): Rd v = v_x b1d + v_y b2d + v_z b3d
        wn = wdx * b1d[0] + wdy * b2d[0] + wdz * b3d[0]
        we = wdx * b1d[1] + wdy * b2d[1] + wdz * b3d[1]
        wd = wdx * b1d[2] + wdy * b2d[2] + wdz * b3d[2]
        od = (r00 * wn + r10 * we + r20 * wd, r01 * wn + r11 * we + r21 * wd, r02 * wn + r12 * we + r22 * wd)
        an = wddx * b1d[0] + wddy * b2d[0] + wddz * b3d[0]
        ae = wddx * b1d[1] + wddy * b2d[1] + wddz * b3d[1]
        ad = wddx * b1d[2] + wddy * b2d[2] + wddz * b3d[2]
        odd = (r00 * an + r10 * ae + r20 * ad, r01 * an + r11 * ae + r21 * ad, r02 * an + r12 * ae + r22 * ad)
        p, q, r = state.rate_frd_rad_s
        ewx, ewy, ewz = p - od[0], q - od[1], r - od[2]
        # hat(Om) R^T Rd Om_d = Om x od
        hx = q * od[2] - r * od[1]
        hy = r * od[0] - p * od[2]
        hz = p * od[1] - q * od[0]
        tx = jx * (-gn.kr_rp * erx - gn.kw_rp * ewx) + (jz - jy) * q * r - jx * (hx - odd[0])
        ty = jy * (-gn.kr_rp * ery - gn.kw_rp * ewy) + (jx - jz) * r * p - jy * (hy - odd[1])
        tz = jz * (-gn.kr_yaw * erz - gn.kw_yaw * ewz) + (jy - jx) * p * q - jz * (hz - odd[2])
        return (tx, ty, tz)
