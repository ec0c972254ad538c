"""Sensors from the true state: IMU, magnetometer, barometer, GPS (pure, seeded).

All noise comes from the ``numpy.random.Generator`` passed in; with ``noise=False`` every value is
exact (no white noise, no bias), and no random numbers are drawn.

- IMU (FRD): accelerometer = specific force (acceleration minus gravity: -g along z when resting
  level) + bias + white noise; gyroscope = body rate + bias + white noise. White noise has the
  standard deviation ``density * sqrt(1 / interval)`` for a sample that represents the interval since
  the previous one (``sigma = density * sqrt(rate)``); each bias is a random walk,
  ``b += bias_random_walk * sqrt(interval) * n``, starting at zero.
- Magnetometer (FRD, gauss): the configured NED field rotated into the body + white noise
  (``mag_noise_gauss`` per sample).
- Barometer: ISA troposphere, ``T = 288.15 K - 0.0065 K/m * h`` and
  ``p = 1013.25 hPa * (T / 288.15 K)^5.255877`` at the altitude AMSL ``h``; white noise
  ``baro_noise_hpa`` on the pressure; ``pressure_alt_m`` is the ISA altitude of the *measured* pressure
  (so it carries the noise, as a real baro altitude does); the temperature is the ISA value, exact.
- GPS: sampled on its own grid (every ``1 / gps_rate_hz``), from the true state at the sample time,
  delivered ``gps_latency_s`` later (a delay buffer); white noise per axis (horizontal, vertical,
  velocity sigmas); ``eph_m``/``epv_m`` report those sigmas (0 without noise). The latency applies with
  or without noise: it is a property of the receiver, not noise.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from autopilot.frames import GeoPoint, Quat, Vec3, geodetic_from_ned, rotate_ned_to_frd
from autopilot.vehicle import SensorSpec

ISA_SEA_LEVEL_PRESSURE_HPA = 1013.25
ISA_SEA_LEVEL_TEMPERATURE_K = 288.15
ISA_LAPSE_RATE_K_M = 0.0065
ISA_EXPONENT = 5.255877
"""g M / (R L) for the ISA troposphere."""
KELVIN_OFFSET = 273.15
_NORMAL_BATCH = 16 * 64


def isa_pressure_hpa(alt_amsl_m: float) -> float:
    """ISA static pressure (hPa) at an altitude AMSL (m), troposphere."""
    return ISA_SEA_LEVEL_PRESSURE_HPA * (isa_temperature_k(alt_amsl_m) / ISA_SEA_LEVEL_TEMPERATURE_K) ** ISA_EXPONENT


def isa_temperature_k(alt_amsl_m: float) -> float:
    """ISA temperature (K) at an altitude AMSL (m), troposphere."""
    return ISA_SEA_LEVEL_TEMPERATURE_K - ISA_LAPSE_RATE_K_M * alt_amsl_m


def isa_altitude_m(pressure_hpa: float) -> float:
    """ISA altitude AMSL (m) of a static pressure (hPa); inverse of :func:`isa_pressure_hpa`."""
    ratio = (pressure_hpa / ISA_SEA_LEVEL_PRESSURE_HPA) ** (1.0 / ISA_EXPONENT)
    return (ISA_SEA_LEVEL_TEMPERATURE_K / ISA_LAPSE_RATE_K_M) * (1.0 - ratio)


@dataclass(frozen=True, slots=True)
class GpsReading:
    """One GPS fix. ``time_usec`` is when the fix was measured (the delivery time minus the latency)."""

    time_usec: int
    lat_deg: float
    lon_deg: float
    alt_m: float
    """Altitude AMSL (m)."""
    vel_ned_m_s: Vec3
    fix_type: int = 3
    satellites: int = 10
    eph_m: float = 0.0
    """Horizontal position standard deviation (m) of the noise model; 0 without noise."""
    epv_m: float = 0.0
    """Vertical position standard deviation (m) of the noise model; 0 without noise."""


@dataclass(frozen=True, slots=True)
class SensorReadings:
    """All sensor values of one frame (SI units; body quantities in FRD)."""

    time_usec: int
    accel_frd_m_s2: Vec3
    """Specific force (m/s^2): reads (0, 0, -g) resting level."""
    gyro_frd_rad_s: Vec3
    mag_frd_gauss: Vec3
    pressure_hpa: float
    pressure_alt_m: float
    """ISA altitude AMSL (m) of the measured pressure."""
    temperature_c: float
    gps: GpsReading | None
    """Present only in frames where a new GPS fix is delivered."""


class SensorModel:
    """Turns true states into :class:`SensorReadings`; holds the IMU biases and the GPS delay buffer.

    Call :meth:`sample` once per frame; each call advances the noise state once.
    """

    def __init__(self, spec: SensorSpec, home: GeoPoint, mag_field_ned_gauss: Vec3, noise: bool,
                 rng: np.random.Generator) -> None:
        if not (math.isfinite(spec.gps_rate_hz) and spec.gps_rate_hz > 0.0):
            raise ValueError(f"sensors.gps_rate_hz must be > 0, got {spec.gps_rate_hz!r}")
        self.spec = spec
        self.home = home
        self.mag_field_ned_gauss = mag_field_ned_gauss
        self.noise = noise
        self._rng = rng
        self._gps_period_usec = max(1, round(1e6 / spec.gps_rate_hz))
        self._gps_latency_usec = max(0, round(spec.gps_latency_s * 1e6))
        self.reset()

    def reset(self) -> None:
        """Biases back to zero, GPS buffer emptied; the Generator is not reseeded."""
        self._accel_bias: Vec3 = (0.0, 0.0, 0.0)
        self._gyro_bias: Vec3 = (0.0, 0.0, 0.0)
        self._next_gps_usec = 0
        self._gps_queue: deque[tuple[int, GpsReading]] = deque()
        self._batch: list[float] = []
        self._ni = 0

    def _normals(self, count: int) -> list[float]:
        """The next ``count`` standard normals of the Generator (drawn in batches: cheaper per frame, and
        the same sequence of calls gives the same numbers)."""
        i = self._ni
        if i + count > len(self._batch):
            self._batch = self._batch[i:] + self._rng.standard_normal(_NORMAL_BATCH).tolist()
            i = 0
        self._ni = i + count
        return self._batch[i:i + count]

    @property
    def accel_bias_frd_m_s2(self) -> Vec3:
        return self._accel_bias

    @property
    def gyro_bias_frd_rad_s(self) -> Vec3:
        return self._gyro_bias

    def sample(self, time_usec: int, interval_s: float, pos_ned_m: Vec3, vel_ned_m_s: Vec3, q_ned_frd: Quat,
               rate_frd_rad_s: Vec3, specific_force_frd_m_s2: Vec3) -> SensorReadings:
        """Sensor readings at ``time_usec`` from the true state.

        ``interval_s`` (> 0) is the time the sample represents (since the previous one): it sets the
        white-noise sigma and the bias random-walk step.
        """
        if not (interval_s > 0.0 and math.isfinite(interval_s)):
            raise ValueError(f"interval_s must be finite and > 0, got {interval_s!r}")
        spec = self.spec
        mag = rotate_ned_to_frd(q_ned_frd, self.mag_field_ned_gauss)
        alt_amsl_m = self.home.alt_m - pos_ned_m[2]
        pressure = isa_pressure_hpa(alt_amsl_m)
        fx, fy, fz = specific_force_frd_m_s2
        gx, gy, gz = rate_frd_rad_s
        mx, my, mz = mag
        if self.noise:
            n = self._normals(16)
            rw_a = spec.accel_bias_random_walk_m_s3_sqrt_hz * math.sqrt(interval_s)
            rw_g = spec.gyro_bias_random_walk_rad_s2_sqrt_hz * math.sqrt(interval_s)
            ba = self._accel_bias
            bg = self._gyro_bias
            ba = (ba[0] + rw_a * n[0], ba[1] + rw_a * n[1], ba[2] + rw_a * n[2])
            bg = (bg[0] + rw_g * n[3], bg[1] + rw_g * n[4], bg[2] + rw_g * n[5])
            self._accel_bias, self._gyro_bias = ba, bg
            sa = spec.accel_noise_density_m_s2_sqrt_hz / math.sqrt(interval_s)
            sg = spec.gyro_noise_density_rad_s_sqrt_hz / math.sqrt(interval_s)
            fx, fy, fz = fx + ba[0] + sa * n[6], fy + ba[1] + sa * n[7], fz + ba[2] + sa * n[8]
            gx, gy, gz = gx + bg[0] + sg * n[9], gy + bg[1] + sg * n[10], gz + bg[2] + sg * n[11]
            sm = spec.mag_noise_gauss
            mx, my, mz = mx + sm * n[12], my + sm * n[13], mz + sm * n[14]
            pressure += spec.baro_noise_hpa * n[15]
        return SensorReadings(
            time_usec=time_usec,
            accel_frd_m_s2=(fx, fy, fz),
            gyro_frd_rad_s=(gx, gy, gz),
            mag_frd_gauss=(mx, my, mz),
            pressure_hpa=pressure,
            pressure_alt_m=isa_altitude_m(pressure),
            temperature_c=isa_temperature_k(alt_amsl_m) - KELVIN_OFFSET,
            gps=self._gps(time_usec, pos_ned_m, vel_ned_m_s),
        )

    def _gps(self, time_usec: int, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> GpsReading | None:
        if time_usec >= self._next_gps_usec:
            self._gps_queue.append((time_usec + self._gps_latency_usec, self._gps_fix(time_usec, pos_ned_m,
                                                                                      vel_ned_m_s)))
            self._next_gps_usec = (time_usec // self._gps_period_usec + 1) * self._gps_period_usec
        due: GpsReading | None = None
        while self._gps_queue and self._gps_queue[0][0] <= time_usec:
            due = self._gps_queue.popleft()[1]
        return due

    def _gps_fix(self, time_usec: int, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> GpsReading:
        spec = self.spec
        pn, pe, pd = pos_ned_m
        vn, ve, vd = vel_ned_m_s
        eph = epv = 0.0
        if self.noise:
            n = self._normals(6)
            eph, epv, sv = spec.gps_horizontal_noise_m, spec.gps_vertical_noise_m, spec.gps_velocity_noise_m_s
            pn, pe, pd = pn + eph * n[0], pe + eph * n[1], pd + epv * n[2]
            vn, ve, vd = vn + sv * n[3], ve + sv * n[4], vd + sv * n[5]
        lat, lon, alt = geodetic_from_ned(self.home, (pn, pe, pd))
        return GpsReading(time_usec=time_usec, lat_deg=lat, lon_deg=lon, alt_m=alt, vel_ned_m_s=(vn, ve, vd),
                          eph_m=eph, epv_m=epv)
