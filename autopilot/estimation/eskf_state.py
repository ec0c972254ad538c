"""The error-state EKF's nominal state, its IMU propagation and the error injection (scalar floats).

Nominal state (Sola sec. 5.3, gravity known): position and velocity NED (m, m/s, around the origin),
attitude quaternion FRD -> NED ``(w, x, y, z)``, accelerometer and gyro biases (FRD), barometer height
offset (m: the baro reads ``origin_alt - down + offset``).

:meth:`NominalState.propagate` runs on every IMU sample in plain Python floats (Sola eq. 260, first-order
quaternion increment ``q <- q (x) [1, w dt / 2]`` renormalised; velocity from the specific force rotated into
NED plus gravity; position by the trapezoid) and accumulates the bias-corrected delta angle and delta velocity
for the covariance prediction (EKF2's ``imu_down_sampler``). :meth:`NominalState.inject` adds an error state
(Sola sec. 6.2: ``q <- q (x) q{dtheta}``).

Pure.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.model.frames import GRAVITY_M_S2, Quat, Vec3, quat_to_rotation_matrix

_G = GRAVITY_M_S2


class NominalState:
    """The nominal state and the delta-angle / delta-velocity accumulators (see the module docstring)."""

    __slots__ = ("pos", "vel", "q", "accel_bias", "gyro_bias", "baro_offset", "d_angle", "d_vel", "d_t",
                 "rate", "specific_force")

    def __init__(self, pos: Vec3, vel: Vec3, q: Quat, baro_offset: float) -> None:
        self.pos = pos
        self.vel = vel
        self.q = q
        self.accel_bias: Vec3 = (0.0, 0.0, 0.0)
        self.gyro_bias: Vec3 = (0.0, 0.0, 0.0)
        self.baro_offset = baro_offset
        self.rate: Vec3 = (0.0, 0.0, 0.0)
        """The last bias-corrected body rate (rad/s FRD)."""
        self.specific_force: Vec3 = (0.0, 0.0, -_G)
        """The last bias-corrected specific force (m/s^2 FRD)."""
        self.clear_deltas()

    def clear_deltas(self) -> None:
        self.d_angle: Vec3 = (0.0, 0.0, 0.0)
        self.d_vel: Vec3 = (0.0, 0.0, 0.0)
        self.d_t = 0.0

    def propagate(self, accel: Vec3, gyro: Vec3, dt: float) -> None:
        """One IMU sample held over ``dt`` seconds."""
        bx, by, bz = self.gyro_bias
        wx, wy, wz = gyro[0] - bx, gyro[1] - by, gyro[2] - bz
        bx, by, bz = self.accel_bias
        fx, fy, fz = accel[0] - bx, accel[1] - by, accel[2] - bz
        self.rate = (wx, wy, wz)
        self.specific_force = (fx, fy, fz)
        ax, ay, az = wx * dt, wy * dt, wz * dt
        dvx, dvy, dvz = fx * dt, fy * dt, fz * dt
        a0, a1, a2 = self.d_angle
        self.d_angle = (a0 + ax, a1 + ay, a2 + az)
        v0, v1, v2 = self.d_vel
        self.d_vel = (v0 + dvx, v1 + dvy, v2 + dvz)
        self.d_t += dt
        # q <- q (x) (1, a/2), renormalised
        w, x, y, z = self.q
        hx, hy, hz = 0.5 * ax, 0.5 * ay, 0.5 * az
        nw = w - x * hx - y * hy - z * hz
        nx = x + w * hx + y * hz - z * hy
        ny = y - x * hz + w * hy + z * hx
        nz = z + x * hy - y * hx + w * hz
        n = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        w, x, y, z = nw * n, nx * n, ny * n, nz * n
        self.q = (w, x, y, z)
        # the delta velocity in NED: rotate_frd_to_ned(q, dv) inlined, plus gravity
        tx = 2.0 * (y * dvz - z * dvy)
        ty = 2.0 * (z * dvx - x * dvz)
        tz = 2.0 * (x * dvy - y * dvx)
        en = dvx + w * tx + (y * tz - z * ty)
        ee = dvy + w * ty + (z * tx - x * tz)
        ed = dvz + w * tz + (x * ty - y * tx) + _G * dt
        vn, ve, vd = self.vel
        pn, pe, pd = self.pos
        self.pos = (pn + (vn + 0.5 * en) * dt, pe + (ve + 0.5 * ee) * dt, pd + (vd + 0.5 * ed) * dt)
        self.vel = (vn + en, ve + ee, vd + ed)

    def rotation(self) -> np.ndarray:
        """R (FRD -> NED) as a 3x3 array."""
        return np.array(quat_to_rotation_matrix(self.q))

    def inject(self, dx: np.ndarray) -> None:
        """Add the error state ``dx`` (see :mod:`autopilot.estimation.eskf_math`) to the nominal state."""
        d = dx.tolist()
        p, v, ab, gb = self.pos, self.vel, self.accel_bias, self.gyro_bias
        self.pos = (p[0] + d[0], p[1] + d[1], p[2] + d[2])
        self.vel = (v[0] + d[3], v[1] + d[4], v[2] + d[5])
        self.q = quat_times_rotvec(self.q, d[6], d[7], d[8])
        self.accel_bias = (ab[0] + d[9], ab[1] + d[10], ab[2] + d[11])
        self.gyro_bias = (gb[0] + d[12], gb[1] + d[13], gb[2] + d[14])
        self.baro_offset += d[15]


def quat_times_rotvec(q: Quat, x: float, y: float, z: float) -> Quat:
    """``q (x) q{theta}`` for the rotation vector ``theta = (x, y, z)`` (Sola eq. 101), renormalised."""
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        dw, dx, dy, dz = 1.0, 0.5 * x, 0.5 * y, 0.5 * z
    else:
        s = math.sin(0.5 * angle) / angle
        dw, dx, dy, dz = math.cos(0.5 * angle), x * s, y * s, z * s
    w, a, b, c = q
    rw = w * dw - a * dx - b * dy - c * dz
    ra = w * dx + a * dw + b * dz - c * dy
    rb = w * dy - a * dz + b * dw + c * dx
    rc = w * dz + a * dy - b * dx + c * dw
    n = math.sqrt(rw * rw + ra * ra + rb * rb + rc * rc)
    if rw < 0.0:
        n = -n
    return (rw / n, ra / n, rb / n, rc / n)


def euler_of(q: Quat) -> Vec3:
    """(roll, pitch, yaw) ZYX of a FRD -> NED quaternion."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def wrap_pi(a: float) -> float:
    """An angle in [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
