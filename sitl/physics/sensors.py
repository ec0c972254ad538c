"""Sensors from the true state: IMU, magnetometer, barometer, GPS (pure, seeded).

All noise comes from the ``numpy.random.Generator`` passed in; with ``noise=False`` every value is
exact (no white noise, no bias), and no random numbers are drawn.

- IMU (FRD): accelerometer = specific force (acceleration minus gravity: -g along z when resting
  level) + bias + white noise; gyroscope = body rate + bias + white noise. White noise has the
  standard deviation ``density * sqrt(1 / interval)`` for a sample that represents the interval since
  the previous one (``sigma = density * sqrt(rate)``); each bias is a random walk,
  ``b += bias_random_walk * sqrt(interval) * n``, starting at a turn-on bias drawn at each reset
  (``*_turn_on_bias_*`` standard deviation per axis).
- Magnetometer (FRD, gauss): the configured NED field rotated into the body + white noise
  (``mag_noise_gauss`` per sample).
- Barometer: ISA troposphere, ``T = 288.15 K - 0.0065 K/m * h`` and
  ``p = 1013.25 hPa * (T / 288.15 K)^5.255877`` at the altitude AMSL ``h``; white noise
  ``baro_noise_hpa`` on the pressure; ``pressure_alt_m`` is the ISA altitude of the *measured* pressure
  (so it carries the noise, as a real baro altitude does); the pressure also drifts: an offset that is a
  random walk (``baro_drift_hpa_sqrt_s``), zero at reset; the temperature is the ISA value, exact.
- GPS: sampled on its own grid (every ``1 / gps_rate_hz``), from the true state at the sample time,
  delivered ``gps_latency_s`` later (a delay buffer); the position error is a first-order Gauss-Markov
  process per axis (``gps_*_correlated_m`` standard deviation, ``gps_correlation_time_s``; started in its
  stationary distribution at reset: atmospheric and multipath errors wander over tens of seconds) plus
  white noise (``gps_horizontal_noise_m``, ``gps_vertical_noise_m``); the velocity has white noise;
  ``eph_m``/``epv_m`` report the total position sigmas (0 without noise). The latency applies with
  or without noise: it is a property of the receiver, not noise.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from autopilot.model.frames import GeoPoint, Quat, Vec3, geodetic_from_ned
from autopilot.model.types import fast_init
from autopilot.model.vehicle import SensorSpec

ISA_SEA_LEVEL_PRESSURE_HPA = 1013.25
ISA_SEA_LEVEL_TEMPERATURE_K = 288.15
ISA_LAPSE_RATE_K_M = 0.0065
ISA_EXPONENT = 5.255877
"""g M / (R L) for the ISA troposphere."""
KELVIN_OFFSET = 273.15
_INV_ISA_EXPONENT = 1.0 / ISA_EXPONENT
_NORMAL_BATCH = 16 * 64


def isa_pressure_hpa(alt_amsl_m: float) -> float:
    """ISA static pressure (hPa) at an altitude AMSL (m), troposphere."""
    return ISA_SEA_LEVEL_PRESSURE_HPA * (isa_temperature_k(alt_amsl_m) / ISA_SEA_LEVEL_TEMPERATURE_K) ** ISA_EXPONENT


def isa_temperature_k(alt_amsl_m: float) -> float:
    """ISA temperature (K) at an altitude AMSL (m), troposphere."""
    return ISA_SEA_LEVEL_TEMPERATURE_K - ISA_LAPSE_RATE_K_M * alt_amsl_m


def isa_altitude_m(pressure_hpa: float) -> float:
    """ISA altitude AMSL (m) of a static pressure (hPa); inverse of :func:`isa_pressure_hpa`."""
    ratio = (pressure_hpa / ISA_SEA_LEVEL_PRESSURE_HPA) ** _INV_ISA_EXPONENT
    return (ISA_SEA_LEVEL_TEMPERATURE_K / ISA_LAPSE_RATE_K_M) * (1.0 - ratio)


@fast_init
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


@fast_init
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
        """New turn-on biases and GPS error (drawn; zero without noise), baro drift zero, GPS buffer emptied; the
        Generator is not reseeded."""
        self._accel_bias: Vec3 = (0.0, 0.0, 0.0)
        self._gyro_bias: Vec3 = (0.0, 0.0, 0.0)
        self._baro_offset_hpa = 0.0
        self._gps_error: Vec3 = (0.0, 0.0, 0.0)
        self._next_gps_usec = 0
        self._gps_queue: deque[tuple[int, GpsReading]] = deque()
        self._batch: list[float] = []
        self._ni = 0
        if self.noise:
            spec = self.spec
            n = self._normals(9)
            sa, sg = spec.accel_turn_on_bias_m_s2, spec.gyro_turn_on_bias_rad_s
            self._accel_bias = (sa * n[0], sa * n[1], sa * n[2])
            self._gyro_bias = (sg * n[3], sg * n[4], sg * n[5])
            sh, sv = spec.gps_horizontal_correlated_m, spec.gps_vertical_correlated_m
            self._gps_error = (sh * n[6], sh * n[7], sv * n[8])

    def _normals(self, count: int) -> list[float]:
        """The next ``count`` standard normals of the Generator (drawn in batches: cheaper per frame, and
        the same sequence of calls gives the same numbers, whatever the batch size)."""
        i = self._ni
        if i + count > len(self._batch):
            self._refill()
            i = 0
        self._ni = i + count
        return self._batch[i:i + count]

    def _refill(self) -> None:
        """Keep the unused normals, append a new batch, restart the index at 0."""
        self._batch = self._batch[self._ni:] + self._rng.standard_normal(_NORMAL_BATCH).tolist()
        self._ni = 0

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
        # The field in the body: rotate_ned_to_frd(q, field) inlined (the conjugate's vector part, -q_vec).
        w, x, y, z = q_ned_frd
        x, y, z = -x, -y, -z
        vx, vy, vz = self.mag_field_ned_gauss
        tx = 2.0 * (y * vz - z * vy)
        ty = 2.0 * (z * vx - x * vz)
        tz = 2.0 * (x * vy - y * vx)
        mx = vx + w * tx + (y * tz - z * ty)
        my = vy + w * ty + (z * tx - x * tz)
        mz = vz + w * tz + (x * ty - y * tx)
        # ISA (isa_temperature_k, isa_pressure_hpa, inlined: the same arithmetic)
        temperature_k = ISA_SEA_LEVEL_TEMPERATURE_K - ISA_LAPSE_RATE_K_M * (self.home.alt_m - pos_ned_m[2])
        pressure = ISA_SEA_LEVEL_PRESSURE_HPA * (temperature_k / ISA_SEA_LEVEL_TEMPERATURE_K) ** ISA_EXPONENT
        fx, fy, fz = specific_force_frd_m_s2
        gx, gy, gz = rate_frd_rad_s
        if self.noise:
            fx, fy, fz, gx, gy, gz, mx, my, mz, pressure = self._add_noise(interval_s, fx, fy, fz, gx, gy, gz, mx, my,
                                                                           mz, pressure)
        # GPS: only look at the receiver when a sample is due or a delayed fix may be
        queue = self._gps_queue
        gps = (self._gps(time_usec, pos_ned_m, vel_ned_m_s)
               if time_usec >= self._next_gps_usec or (queue and queue[0][0] <= time_usec) else None)
        return SensorReadings(
            time_usec,
            (fx, fy, fz),
            (gx, gy, gz),
            (mx, my, mz),
            pressure,
            (ISA_SEA_LEVEL_TEMPERATURE_K / ISA_LAPSE_RATE_K_M)
            * (1.0 - (pressure / ISA_SEA_LEVEL_PRESSURE_HPA) ** _INV_ISA_EXPONENT),  # isa_altitude_m, inlined
            temperature_k - KELVIN_OFFSET,
            gps,
        )

    def _add_noise(self, interval_s: float, fx: float, fy: float, fz: float, gx: float, gy: float, gz: float,
                   mx: float, my: float, mz: float, pressure: float) -> tuple[float, float, float, float, float, float,
                                                                         float, float, float, float]:
        """The true values with the biases (one random-walk step over ``interval_s``), the baro drift and white noise
        added: specific force, rates, magnetic field, pressure."""
        spec = self.spec
        # the next 17 standard normals of the batch (see _normals), unpacked
        i = self._ni
        if i + 17 > len(self._batch):
            self._refill()
            i = 0
        self._ni = i + 17
        (n0, n1, n2, n3, n4, n5, n6, n7, n8, n9, n10, n11, n12, n13, n14, n15, n16) = self._batch[i:i + 17]
        root_dt = math.sqrt(interval_s)
        rw_a = spec.accel_bias_random_walk_m_s3_sqrt_hz * root_dt
        rw_g = spec.gyro_bias_random_walk_rad_s2_sqrt_hz * root_dt
        ba0, ba1, ba2 = self._accel_bias
        bg0, bg1, bg2 = self._gyro_bias
        ba0, ba1, ba2 = ba0 + rw_a * n0, ba1 + rw_a * n1, ba2 + rw_a * n2
        bg0, bg1, bg2 = bg0 + rw_g * n3, bg1 + rw_g * n4, bg2 + rw_g * n5
        self._accel_bias = (ba0, ba1, ba2)
        self._gyro_bias = (bg0, bg1, bg2)
        sa = spec.accel_noise_density_m_s2_sqrt_hz / root_dt
        sg = spec.gyro_noise_density_rad_s_sqrt_hz / root_dt
        fx, fy, fz = fx + ba0 + sa * n6, fy + ba1 + sa * n7, fz + ba2 + sa * n8
        gx, gy, gz = gx + bg0 + sg * n9, gy + bg1 + sg * n10, gz + bg2 + sg * n11
        sm = spec.mag_noise_gauss
        mx, my, mz = mx + sm * n12, my + sm * n13, mz + sm * n14
        self._baro_offset_hpa += spec.baro_drift_hpa_sqrt_s * root_dt * n16
        pressure += self._baro_offset_hpa + spec.baro_noise_hpa * n15
        return fx, fy, fz, gx, gy, gz, mx, my, mz, pressure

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
            n = self._normals(9)
            wh, wv, sv = spec.gps_horizontal_noise_m, spec.gps_vertical_noise_m, spec.gps_velocity_noise_m_s
            ch, cv = spec.gps_horizontal_correlated_m, spec.gps_vertical_correlated_m
            # first-order Gauss-Markov over one GPS period: e <- phi e + sigma sqrt(1 - phi^2) n
            phi = math.exp(-self._gps_period_usec * 1e-6 / spec.gps_correlation_time_s)
            k = math.sqrt(1.0 - phi * phi)
            en, ee, ed = self._gps_error
            en, ee, ed = phi * en + ch * k * n[6], phi * ee + ch * k * n[7], phi * ed + cv * k * n[8]
            self._gps_error = (en, ee, ed)
            pn, pe, pd = pn + en + wh * n[0], pe + ee + wh * n[1], pd + ed + wv * n[2]
            vn, ve, vd = vn + sv * n[3], ve + sv * n[4], vd + sv * n[5]
            eph, epv = math.hypot(wh, ch), math.hypot(wv, cv)
        lat, lon, alt = geodetic_from_ned(self.home, (pn, pe, pd))
        return GpsReading(time_usec=time_usec, lat_deg=lat, lon_deg=lon, alt_m=alt, vel_ned_m_s=(vn, ve, vd),
                          eph_m=eph, epv_m=epv)
