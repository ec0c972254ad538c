"""Frame and unit conventions: the only place they are defined.

- World frame: NED (north, east, down), origin at the home point, metres.
- Body frame: FRD (forward, right, down).
- Quaternions: scalar-first ``(w, x, y, z)``, rotating FRD vectors into NED
  (``v_ned = q * v_frd * q^-1``).
- Euler angles: ZYX (yaw, pitch, roll) aerospace sequence, radians; yaw clockwise seen from above
  (north to east), pitch nose up, roll right wing down.
- Geodetic positions: WGS-84 latitude/longitude in degrees, altitude in metres above mean sea level.
  The local NED frame is a tangent plane at the home point (equirectangular projection), good to
  centimetres within a few kilometres, which is the whole flight envelope of this vehicle.

Plain floats and tuples on purpose: this code runs in the 1 kHz physics and 500 Hz control loops,
where tuple math is 5-15x faster than numpy on 3-vectors (see benchmarks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]

GRAVITY_M_S2 = 9.80665
"""Standard gravity; acts along +down in NED."""

EARTH_RADIUS_M = 6378137.0
"""WGS-84 equatorial radius, used by the local tangent-plane projection."""

QUAT_IDENTITY: Quat = (1.0, 0.0, 0.0, 0.0)


def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product a*b (scalar first)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_conjugate(q: Quat) -> Quat:
    return (q[0], -q[1], -q[2], -q[3])


def quat_normalize(q: Quat) -> Quat:
    w, x, y, z = q
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n == 0.0:
        raise ValueError("cannot normalize a zero quaternion")
    return (w / n, x / n, y / n, z / n)


def rotate_frd_to_ned(q: Quat, v: Vec3) -> Vec3:
    """Rotate a body (FRD) vector into NED with the body-to-NED quaternion ``q``."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 * cross(q_vec, v); v' = v + w t + cross(q_vec, t)
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def rotate_ned_to_frd(q: Quat, v: Vec3) -> Vec3:
    """Rotate a NED vector into the body (FRD) frame."""
    return rotate_frd_to_ned(quat_conjugate(q), v)


def quat_to_rotation_matrix(q: Quat) -> tuple[Vec3, Vec3, Vec3]:
    """Rows of R such that v_ned = R @ v_frd."""
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def rotation_matrix_to_quat(r: tuple[Vec3, Vec3, Vec3]) -> Quat:
    """Inverse of :func:`quat_to_rotation_matrix` (Shepperd's method), w >= 0."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2.0
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2.0
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2.0
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    if q[0] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return quat_normalize(q)


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Quat:
    """Body-to-NED quaternion from ZYX Euler angles."""
    cr, sr = math.cos(roll_rad * 0.5), math.sin(roll_rad * 0.5)
    cp, sp = math.cos(pitch_rad * 0.5), math.sin(pitch_rad * 0.5)
    cy, sy = math.cos(yaw_rad * 0.5), math.sin(yaw_rad * 0.5)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q: Quat) -> Vec3:
    """(roll, pitch, yaw) in radians from a body-to-NED quaternion (ZYX)."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.copysign(math.pi / 2.0, s) if abs(s) >= 1.0 else math.asin(s)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def euler_rates_from_body_rates(roll_rad: float, pitch_rad: float, rate_frd_rad_s: Vec3) -> Vec3:
    """(roll_dot, pitch_dot, yaw_dot) from body rates (p, q, r) for ZYX Euler angles."""
    p, q, r = rate_frd_rad_s
    sr, cr = math.sin(roll_rad), math.cos(roll_rad)
    cp = math.cos(pitch_rad)
    tp = math.tan(pitch_rad)
    return (p + (q * sr + r * cr) * tp, q * cr - r * sr, (q * sr + r * cr) / cp)


def wrap_pi(angle_rad: float) -> float:
    """Wrap an angle into [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a: Vec3, b: Vec3) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a: Vec3) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@dataclass(frozen=True, slots=True)
class GeoPoint:
    """A WGS-84 position: latitude and longitude in degrees, altitude in metres AMSL."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat_deg) and -90.0 <= self.lat_deg <= 90.0):
            raise ValueError(f"latitude must be within [-90, 90] degrees, got {self.lat_deg!r}")
        if not (math.isfinite(self.lon_deg) and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"longitude must be within [-180, 180] degrees, got {self.lon_deg!r}")
        if not math.isfinite(self.alt_m):
            raise ValueError(f"altitude must be finite, got {self.alt_m!r}")


DEFAULT_HOME = GeoPoint(47.397742, 8.545594, 488.0)
"""PX4 SITL's default home (Zurich), used when ``--home`` is not given."""


def ned_from_geodetic(home: GeoPoint, lat_deg: float, lon_deg: float, alt_m: float) -> Vec3:
    """Local NED position (m) of a geodetic point relative to ``home`` (tangent plane)."""
    d_lat = math.radians(lat_deg - home.lat_deg)
    d_lon = math.radians(lon_deg - home.lon_deg)
    north = d_lat * EARTH_RADIUS_M
    east = d_lon * EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))
    return (north, east, home.alt_m - alt_m)


def geodetic_from_ned(home: GeoPoint, pos_ned_m: Vec3) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_m AMSL) of a local NED position; inverse of :func:`ned_from_geodetic`."""
    north, east, down = pos_ned_m
    lat = home.lat_deg + math.degrees(north / EARTH_RADIUS_M)
    lon = home.lon_deg + math.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))))
    return (lat, lon, home.alt_m - down)
