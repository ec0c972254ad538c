"""Plant state and sensor readings (SI) to one lockstep frame (MAVLink units): the only place of that conversion.

:func:`build_frame` makes the :class:`~autopilot.hil.records.SimFrame` the simulator sends each frame:

- ``HIL_SENSOR`` from the sensor readings: specific force (m/s^2, FRD), rates (rad/s, FRD), magnetic
  field (gauss, FRD), static pressure (hPa), pressure altitude (m AMSL), temperature (degC);
  ``diff_pressure`` 0 (no airspeed sensor); ``fields_updated`` = accel | gyro | mag | baro as PX4's
  ``SensorSource`` masks, plus bit 31 (:data:`~autopilot.hil.records.FIELDS_RESET`) on the first frame after a reset.
- ``HIL_STATE_QUATERNION`` from the true state (ground truth): quaternion FRD -> NED, body rates,
  position in degE7 / mm AMSL (tangent plane at ``home``), velocity NED in cm/s, air speed
  ``|v - wind|`` in cm/s (indicated = true: no pressure-altitude correction at these heights), specific
  force FRD in mG (milli standard-g, :data:`~autopilot.model.frames.GRAVITY_M_S2`).
- ``HIL_GPS`` when the readings carry a new fix: degE7, mm AMSL, ``eph``/``epv`` in cm (PX4 reads them
  as cm) from the noise model's sigmas, ground speed and NED velocity in cm/s, course over ground in
  cdeg (0..35999; 65535 when the ground speed rounds to 0), ``time_usec`` = the time the fix was
  measured (the frame time minus the receiver latency), ``yaw`` 0 (not available).

Rounding: integers are rounded to nearest (``round``: half to even) and clamped to their field's range;
floats are rounded to float32 here, as on the wire, so a frame flown in-process is exactly the frame the
autopilot decodes from UDP. A NaN in an integer field raises :class:`ValueError` naming the field.
"""

from __future__ import annotations

import math
import struct
from typing import TYPE_CHECKING

from autopilot.hil.lockstep import SensorValues, StateValues
from autopilot.hil.records import (
    FIELDS_ACCEL,
    FIELDS_BARO,
    FIELDS_GYRO,
    FIELDS_MAG,
    FIELDS_RESET,
    HilGps,
    HilSensor,
    HilStateQuaternion,
    SimFrame,
)
from autopilot.model.frames import EARTH_RADIUS_M, GRAVITY_M_S2, GeoPoint

if TYPE_CHECKING:
    from sitl.physics.plant import PlantState
    from sitl.physics.sensors import GpsReading, SensorReadings

FIELDS_UPDATED = FIELDS_ACCEL | FIELDS_GYRO | FIELDS_MAG | FIELDS_BARO
"""What every frame's HIL_SENSOR carries (PX4 SimulatorMavlink's SensorSource masks)."""

UINT16_UNKNOWN = 65535
"""MAVLink's "unknown" for ``HIL_GPS.vel``, ``eph``, ``epv`` and ``cog``."""

_INT16 = (-32768, 32767)
_UINT16_KNOWN = (0, 65534)
_INT32 = (-2147483648, 2147483647)
_MG_PER_M_S2 = 1000.0 / GRAVITY_M_S2
_F32_SENSOR = struct.Struct("<13f")
_F32_STATE = struct.Struct("<7f")


def _to_int(x: float, limits: tuple[int, int], field: str) -> int:
    """Round to nearest, clamped to ``limits``; NaN raises naming the field."""
    lo, hi = limits
    if not lo <= x <= hi:
        if x != x:
            raise ValueError(f"{field} is NaN")
        return lo if x < lo else hi
    return round(x)


def degE7(deg: float, field: str) -> int:
    """Degrees to degE7 (int32)."""
    return _to_int(deg * 1e7, _INT32, field)


def mm(m: float, field: str) -> int:
    """Metres to millimetres (int32)."""
    return _to_int(m * 1000.0, _INT32, field)


def cm_s(m_s: float, field: str) -> int:
    """m/s to cm/s (int16)."""
    return _to_int(m_s * 100.0, _INT16, field)


def sensor_values(readings: SensorReadings, reset: bool) -> SensorValues:
    """HIL_SENSOR field values (HilSensor's field order, which is the wire order), floats not yet float32."""
    ax, ay, az = readings.accel_frd_m_s2
    gx, gy, gz = readings.gyro_frd_rad_s
    mx, my, mz = readings.mag_frd_gauss
    return (readings.time_usec, ax, ay, az, gx, gy, gz, mx, my, mz, readings.pressure_hpa, 0.0,
            readings.pressure_alt_m, readings.temperature_c,
            (FIELDS_UPDATED | FIELDS_RESET) if reset else FIELDS_UPDATED, 0)


def sensor_message(readings: SensorReadings, reset: bool) -> HilSensor:
    """HIL_SENSOR from the readings of one frame (floats rounded to float32)."""
    v = sensor_values(readings, reset)
    f = _F32_SENSOR.unpack(_F32_SENSOR.pack(*v[1:14]))
    return HilSensor(v[0], f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9], f[10], f[11], f[12], v[14],
                     v[15])


_STATE_INT_FIELDS: tuple[tuple[str, tuple[int, int]], ...] = (
    ("lat", _INT32), ("lon", _INT32), ("alt", _INT32), ("vx", _INT16), ("vy", _INT16), ("vz", _INT16),
    ("airspeed", _UINT16_KNOWN), ("xacc", _INT16), ("yacc", _INT16), ("zacc", _INT16))


def _round_all(raw: tuple[float, ...]) -> tuple[int, ...]:
    """:func:`_to_int` over the HIL_STATE_QUATERNION integer fields (:data:`_STATE_INT_FIELDS`), with a fast
    path (plain ``round`` and one chained range check) when every value is finite and in range."""
    try:
        out = tuple(map(round, raw))
    except (ValueError, OverflowError):  # NaN or infinity: the named, clamping path below
        pass
    else:
        lat, lon, alt, vx, vy, vz, air, ax, ay, az = out
        # the limits of _STATE_INT_FIELDS, spelled out: a chained comparison is 4x cheaper than a loop
        if (-2147483648 <= lat <= 2147483647 and -2147483648 <= lon <= 2147483647
                and -2147483648 <= alt <= 2147483647 and -32768 <= vx <= 32767 and -32768 <= vy <= 32767
                and -32768 <= vz <= 32767 and 0 <= air <= 65534 and -32768 <= ax <= 32767
                and -32768 <= ay <= 32767 and -32768 <= az <= 32767):
            return out
    return tuple(_to_int(x, lim, name) for x, (name, lim) in zip(raw, _STATE_INT_FIELDS, strict=True))


def state_values(state: PlantState, time_usec: int, home: GeoPoint) -> StateValues:
    """HIL_STATE_QUATERNION field values (HilStateQuaternion's order = the wire order, the quaternion as one
    4-tuple); integers rounded and clamped, floats not yet float32."""
    # geodetic_from_ned(home, state.pos_ned_m), inlined (the same arithmetic; this runs every frame)
    north, east, down = state.pos_ned_m
    lat = home.lat_deg + math.degrees(north / EARTH_RADIUS_M)
    lon = home.lon_deg + math.degrees(east / (EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))))
    alt = home.alt_m - down
    vn, ve, vd = state.vel_ned_m_s
    wn, we, wd = state.wind_ned_m_s
    sx, sy, sz = state.specific_force_frd_m_s2
    p, q, r = state.rate_frd_rad_s
    air_cm_s = 100.0 * math.sqrt((vn - wn) ** 2 + (ve - we) ** 2 + (vd - wd) ** 2)
    i = _round_all((lat * 1e7, lon * 1e7, alt * 1000.0, vn * 100.0, ve * 100.0, vd * 100.0, air_cm_s,
                    sx * _MG_PER_M_S2, sy * _MG_PER_M_S2, sz * _MG_PER_M_S2))
    return (time_usec, state.q_ned_frd, p, q, r, i[0], i[1], i[2], i[3], i[4], i[5], i[6], i[6], i[7], i[8], i[9])


def state_message(state: PlantState, time_usec: int, home: GeoPoint) -> HilStateQuaternion:
    """HIL_STATE_QUATERNION (ground truth) from the plant state (floats rounded to float32)."""
    v = state_values(state, time_usec, home)
    qw, qx, qy, qz = v[1]
    f = _F32_STATE.unpack(_F32_STATE.pack(qw, qx, qy, qz, v[2], v[3], v[4]))
    return HilStateQuaternion(v[0], (f[0], f[1], f[2], f[3]), f[4], f[5], f[6], v[5], v[6], v[7], v[8], v[9], v[10],
                              v[11], v[12], v[13], v[14], v[15])


def gps_message(gps: GpsReading) -> HilGps:
    """HIL_GPS from one GPS fix."""
    vn, ve, vd = gps.vel_ned_m_s
    vel = _to_int(100.0 * math.hypot(vn, ve), _UINT16_KNOWN, "gps.vel")
    cog = UINT16_UNKNOWN if vel == 0 else round(math.degrees(math.atan2(ve, vn)) * 100.0) % 36000
    return HilGps(
        gps.time_usec, gps.fix_type, degE7(gps.lat_deg, "gps.lat"), degE7(gps.lon_deg, "gps.lon"),
        mm(gps.alt_m, "gps.alt"),
        _to_int(gps.eph_m * 100.0, _UINT16_KNOWN, "gps.eph"), _to_int(gps.epv_m * 100.0, _UINT16_KNOWN, "gps.epv"),
        vel, cm_s(vn, "gps.vn"), cm_s(ve, "gps.ve"), cm_s(vd, "gps.vd"), cog,
        max(0, min(255, gps.satellites)), 0, 0,
    )


def build_frame(plant_state: PlantState, readings: SensorReadings, home: GeoPoint, reset: bool) -> SimFrame:
    """The lockstep frame at ``readings.time_usec``: sensors, ground truth and (when due) GPS.

    ``reset`` sets FIELDS_RESET (bit 31) in ``fields_updated``: pass True on the first frame after the
    plant was reset (time started again).
    """
    gps = readings.gps
    return SimFrame(
        sensor_message(readings, reset),
        state_message(plant_state, readings.time_usec, home),
        gps_message(gps) if gps is not None else None,
    )
