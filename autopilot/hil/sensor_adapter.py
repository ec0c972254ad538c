"""The sensor adapter: a simulator frame in HIL wire units -> an SI :class:`SensorFrame` (issue 8, item 1).

This is the only place on the autopilot side that knows the HIL wire units (degE7, mm, cm/s, hPa, gauss as
sent, cm for GPS accuracy); everything downstream (estimation, flight) reads SI records. The conversions:

- IMU: HIL_SENSOR x/y/zacc (m/s^2, FRD specific force) and x/y/zgyro (rad/s, FRD), as the frame carries them;
- baro: abs_pressure hPa -> Pa, pressure_alt m AMSL, temperature degC; present when ``fields_updated`` has a
  baro bit (None otherwise);
- mag: x/y/zmag gauss FRD as sent; present when ``fields_updated`` has the mag bits;
- GPS (HIL_GPS, only in frames with a new fix): lat/lon degE7 -> deg, alt mm -> m, vn/ve/vd cm/s -> m/s,
  eph/epv cm -> m (65535 = unknown -> inf);
- truth (HIL_STATE_QUATERNION): lat/lon degE7 -> deg, alt mm -> m, vx/vy/vz cm/s -> m/s, the FRD-to-NED
  quaternion (w, x, y, z) and body rates as sent (float32 on the wire; not renormalised here). It is the
  simulator's ground truth, labelled as such: the flight stack reads it only through the truth estimator
  (:class:`autopilot.estimation.base.TruthEstimator`), tests and logs.

The arithmetic is the same as before the adapter existed (``lat * 1e-7`` etc.), so flights are bit-identical.

Pure: no I/O, no clocks. Imports only :mod:`autopilot.model` and :mod:`autopilot.hil.records`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.hil.records import FIELDS_BARO, FIELDS_MAG, HilGps, HilStateQuaternion, SimFrame
from autopilot.model.types import fast_init
from autopilot.model.units import DEG_PER_DEG_E7, M_PER_CM, M_PER_MM, M_S_PER_CM_S, PA_PER_HPA

Vec3 = tuple[float, float, float]

GPS_ACCURACY_UNKNOWN = 65535
"""HIL_GPS eph/epv value meaning "unknown" (-> ``inf`` m)."""


@fast_init
@dataclass(frozen=True, slots=True)
class ImuSample:
    time_usec: int
    accel_frd_m_s2: Vec3
    """Specific force, FRD."""
    gyro_frd_rad_s: Vec3
    """Body rates, FRD."""


@fast_init
@dataclass(frozen=True, slots=True)
class BaroSample:
    time_usec: int
    pressure_pa: float
    alt_amsl_m: float
    """Pressure altitude as the sim reports it (HIL_SENSOR.pressure_alt)."""
    temperature_degc: float


@fast_init
@dataclass(frozen=True, slots=True)
class MagSample:
    time_usec: int
    field_frd_gauss: Vec3


@fast_init
@dataclass(frozen=True, slots=True)
class GpsSample:
    """From HIL_GPS: present only in frames that carry a new fix."""

    time_usec: int
    fix_type: int
    """0-1 no fix, 2 2D, 3 3D (MAVLink GPS_FIX_TYPE)."""
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    vel_ned_m_s: Vec3
    eph_m: float
    """Horizontal accuracy (HIL_GPS eph is cm); inf when unknown."""
    epv_m: float
    satellites_visible: int


@fast_init
@dataclass(frozen=True, slots=True)
class TruthState:
    """THE SIMULATOR'S GROUND TRUTH: for scoring, logs, tests and EST_SOURCE=0 only."""

    time_usec: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    vel_ned_m_s: Vec3
    q_frd_to_ned: tuple[float, float, float, float]
    """(w, x, y, z), as sent (float32 on the wire, not renormalised)."""
    rate_frd_rad_s: Vec3


@fast_init
@dataclass(frozen=True, slots=True)
class SensorFrame:
    time_usec: int
    reset: bool
    """The simulator was reset (time went backwards or FIELDS_RESET)."""
    imu: ImuSample
    baro: BaroSample | None
    """None when fields_updated says it was not updated."""
    mag: MagSample | None
    gps: GpsSample | None
    truth: TruthState
    """Labelled truth; the flight stack reads it only through the truth estimator."""


def _accuracy_m(value_cm: int) -> float:
    return math.inf if value_cm >= GPS_ACCURACY_UNKNOWN else value_cm * M_PER_CM


def gps_sample_from_hil(gps: HilGps) -> GpsSample:
    """A HIL_GPS in SI units."""
    return GpsSample(gps.time_usec, gps.fix_type, gps.lat * DEG_PER_DEG_E7, gps.lon * DEG_PER_DEG_E7,
                     gps.alt * M_PER_MM, (gps.vn * M_S_PER_CM_S, gps.ve * M_S_PER_CM_S, gps.vd * M_S_PER_CM_S),
                     _accuracy_m(gps.eph), _accuracy_m(gps.epv), gps.satellites_visible)


def truth_from_hil(s: HilStateQuaternion) -> TruthState:
    """A HIL_STATE_QUATERNION (ground truth) in SI units."""
    return TruthState(s.time_usec, s.lat * DEG_PER_DEG_E7, s.lon * DEG_PER_DEG_E7, s.alt * M_PER_MM,
                      (s.vx * M_S_PER_CM_S, s.vy * M_S_PER_CM_S, s.vz * M_S_PER_CM_S), s.attitude_quaternion,
                      (s.rollspeed, s.pitchspeed, s.yawspeed))


def sensor_frame_from_sim(frame: SimFrame, reset: bool) -> SensorFrame:
    """The SI :class:`SensorFrame` of one simulator frame; ``reset`` as the caller detected it."""
    imu = frame.sensor
    t = imu.time_usec
    updated = imu.fields_updated
    baro = (BaroSample(t, imu.abs_pressure * PA_PER_HPA, imu.pressure_alt, imu.temperature)
            if updated & FIELDS_BARO else None)
    mag = MagSample(t, (imu.xmag, imu.ymag, imu.zmag)) if updated & FIELDS_MAG else None
    gps = frame.gps
    return SensorFrame(t, reset, ImuSample(t, (imu.xacc, imu.yacc, imu.zacc), (imu.xgyro, imu.ygyro, imu.zgyro)),
                       baro, mag, None if gps is None else gps_sample_from_hil(gps), truth_from_hil(frame.state))


__all__ = [
    "BaroSample",
    "GpsSample",
    "ImuSample",
    "MagSample",
    "SensorFrame",
    "TruthState",
    "Vec3",
    "gps_sample_from_hil",
    "sensor_frame_from_sim",
    "truth_from_hil",
]
