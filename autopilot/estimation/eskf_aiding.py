"""Alignment and aiding of the error-state EKF: covariance prediction, GPS, baro, heading and fake-position
fusion, gating, timeouts (see :mod:`autopilot.estimation.eskf` for the design and its sources).

Pure.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from autopilot.estimation import eskf_math as em
from autopilot.estimation.eskf_math import ATT, BARO, POS, VEL
from autopilot.estimation.eskf_params import EskfConfig
from autopilot.estimation.eskf_state import NominalState, euler_of, wrap_pi
from autopilot.estimation.gps_checks import GpsChecks
from autopilot.hil.sensor_adapter import GpsSample, SensorFrame
from autopilot.model.frames import (
    GeoPoint,
    Vec3,
    ned_from_geodetic,
    quat_from_euler,
    quat_to_rotation_matrix,
    rotate_frd_to_ned,
)

ALIGN_TIME_S = 0.2
"""IMU/mag/baro averaging before the filter starts (the vehicle is assumed still)."""
INITIAL_SD = {"pos_ne": 0.5, "pos_d": 0.1, "vel": 0.3, "tilt": 0.1, "yaw": 0.1, "accel_bias": 0.2,
              "gyro_bias": 0.1, "baro": 0.1}
"""Initial standard deviations (m, m/s, rad, m/s^2, rad/s, m); tilt, biases as ECL's initial_tilt_err,
switch_on_accel_bias, switch_on_gyro_bias."""
TILT_ALIGNED_SD_RAD = math.radians(3.0)
"""ECL control.cpp: tilt is aligned (latched) when its variance is below (3 deg)^2."""
DELAY_HORIZON_US = 300_000
BARO_FUSION_PERIOD_US = 50_000
"""Baro fused at 20 Hz (EKF2: at most 20 Hz), the latest sample."""
MAG_FUSION_PERIOD_US = 100_000
FAKE_POS_PERIOD_US = 200_000
FAKE_POS_NOISE_ON_GROUND_M = 0.5
"""EKF2 fuses its fake position with 0.5 m before aiding starts, EKF2_NOAID_NOISE once in flight."""
POS_RESET_AFTER_REJECT_S = 7.0
"""ECL reset_timeout_max: a GPS position rejected this long (while velocity is fused) resets the position; a
velocity rejected this long resets velocity and position."""
GPS_VERTICAL_NOISE_SCALE = 1.5
"""GPS height noise = 1.5 x the horizontal lower limit (ECL: vertical GPS accuracy is about 1.5x worse)."""


class Aligner:
    """Averages the first samples and builds the initial nominal state and covariance."""

    def __init__(self, config: EskfConfig) -> None:
        self.config = config
        self._n = 0
        self._t0: int | None = None
        self._acc = [0.0, 0.0, 0.0]
        self._mag = [0.0, 0.0, 0.0]
        self._n_mag = 0
        self._baro = 0.0
        self._n_baro = 0

    def add(self, s: SensorFrame, origin: GeoPoint) -> NominalState | None:
        """Add a frame's samples; the initial state once ``ALIGN_TIME_S`` of them are in, else None."""
        if self._t0 is None:
            self._t0 = s.time_usec
        a = s.imu.accel_frd_m_s2
        for i in range(3):
            self._acc[i] += a[i]
        self._n += 1
        if s.mag is not None:
            m = s.mag.field_frd_gauss
            for i in range(3):
                self._mag[i] += m[i]
            self._n_mag += 1
        if s.baro is not None:
            self._baro += s.baro.alt_amsl_m
            self._n_baro += 1
        if (s.time_usec - self._t0) * 1e-6 < ALIGN_TIME_S or self._n_baro == 0:
            return None
        fx, fy, fz = (c / self._n for c in self._acc)
        roll = math.atan2(-fy, -fz)
        pitch = math.atan2(fx, math.hypot(fy, fz))
        yaw = 0.0
        if self._n_mag:
            m = (self._mag[0] / self._n_mag, self._mag[1] / self._n_mag, self._mag[2] / self._n_mag)
            yaw = heading_from_mag(roll, pitch, m, self.config.mag_declination_rad)
        q = quat_from_euler(roll, pitch, yaw)
        # height from the barometer around the origin's altitude, its offset zero until GPS height says otherwise
        return NominalState((0.0, 0.0, origin.alt_m - self._baro / self._n_baro), (0.0, 0.0, 0.0), q, 0.0)

    @staticmethod
    def initial_covariance() -> np.ndarray:
        sd = INITIAL_SD
        diag = ([sd["pos_ne"]] * 2 + [sd["pos_d"]] + [sd["vel"]] * 3 + [sd["tilt"]] * 2 + [sd["yaw"]]
                + [sd["accel_bias"]] * 3 + [sd["gyro_bias"]] * 3 + [sd["baro"]])
        return np.diag(np.square(diag))


def heading_from_mag(roll: float, pitch: float, field_frd: Vec3, declination_rad: float) -> float:
    """Yaw (rad) from a body field, levelled with roll and pitch: ``decl - atan2(m_e, m_n)`` of the level field."""
    mx, my, _ = rotate_frd_to_ned(quat_from_euler(roll, pitch, 0.0), field_frd)
    return wrap_pi(declination_rad - math.atan2(my, mx))


class Aiding:
    """Covariance, delayed-state buffer and every fusion (see :mod:`autopilot.estimation.eskf`)."""

    def __init__(self, config: EskfConfig) -> None:
        self.config = config
        self.gps_checks = GpsChecks(config)
        self.nominal: NominalState | None = None
        self.p = np.zeros((em.N_ERR, em.N_ERR))
        self.origin: GeoPoint | None = None
        self._buffer: deque[tuple[int, Vec3, Vec3]] = deque()
        self._f_cache: tuple[float, np.ndarray, np.ndarray] | None = None
        self.tilt_aligned = False
        """Latched once the tilt standard deviation falls below TILT_ALIGNED_SD_RAD (ECL's tilt_align flag)."""
        self.gps_aiding = False
        """GPS (position or velocity) fused within EKF2_NOAID_TOUT."""
        self.gps_ever_used = False
        self.last_aid_usec = 0
        self.last_pos_fused_usec = 0
        self.pos_reject_since_usec: int | None = None
        self.vel_reject_since_usec: int | None = None
        self.hold_pos: Vec3 = (0.0, 0.0, 0.0)
        self.ratio_pos = self.ratio_vel = self.ratio_hgt = self.ratio_mag = 0.0
        self.gps_glitch = False
        self.resets = 0
        """Position/velocity resets to GPS (ODOMETRY reset_counter)."""
        self._next_predict_usec = self._next_baro_usec = self._next_mag_usec = self._next_fake_usec = 0
        self.next_event_usec = 0

    def configure(self, config: EskfConfig) -> None:
        self.config = config
        self.gps_checks.config = config
        self._f_cache = None

    def start(self, nominal: NominalState, p0: np.ndarray, t: int, origin: GeoPoint) -> None:
        self.nominal = nominal
        self.p = p0
        self.origin = origin
        self._next_predict_usec = t + self.config.predict_period_usec
        self._next_baro_usec = t + BARO_FUSION_PERIOD_US
        self._next_mag_usec = t + MAG_FUSION_PERIOD_US
        self._next_fake_usec = t + FAKE_POS_PERIOD_US
        self._buffer.append((t, nominal.pos, nominal.vel))
        self._schedule()

    def _schedule(self) -> None:
        """The next time :meth:`step` has something to do without a GPS fix (``next_event_usec``)."""
        deadline = (self.last_aid_usec + self.config.no_aid_timeout_usec + 1 if self.gps_aiding
                    else self._next_fake_usec)
        self.next_event_usec = min(self._next_predict_usec, self._next_baro_usec, self._next_mag_usec, deadline)

    # ---- per frame --------------------------------------------------------------------------------
    def step(self, s: SensorFrame, origin: GeoPoint, t: int) -> None:
        """Predict and fuse what is due after the nominal state was propagated to ``t``. Call it when the frame
        carries a GPS fix or ``t >= next_event_usec``."""
        n = self.nominal
        assert n is not None
        if t >= self._next_predict_usec:
            self._predict(n, t)
            self._next_predict_usec = t + self.config.predict_period_usec
        if s.baro is not None and t >= self._next_baro_usec:
            self._fuse_baro(n, s.baro.alt_amsl_m, t)
        if s.mag is not None and t >= self._next_mag_usec:
            self._fuse_heading(n, s.mag.field_frd_gauss, t)
        if s.gps is not None:
            self._gps(n, s.gps, origin, t)
        if self.gps_aiding and t - self.last_aid_usec > self.config.no_aid_timeout_usec:
            self.gps_aiding = False
            self.hold_pos = n.pos
        if not self.gps_aiding and t >= self._next_fake_usec:
            self._fuse_fake_pos(n, t)
        if not self.tilt_aligned:
            p = self.p
            self.tilt_aligned = bool(max(p[ATT, ATT], p[ATT + 1, ATT + 1]) < TILT_ALIGNED_SD_RAD ** 2)
        self._schedule()

    def _predict(self, n: NominalState, t: int) -> None:
        c = self.config
        dt = n.d_t
        cache = self._f_cache
        if cache is None or abs(cache[0] - dt) > 1e-9:
            q = em.process_noise(dt, c.gyro_noise_rad_s, c.accel_noise_m_s2, c.gyro_bias_noise_rad_s2,
                                 c.accel_bias_noise_m_s3, c.baro_offset_noise_m_s)
            cache = (dt, q, em.transition(((1.0, 0.0, 0.0),) * 3, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), dt))
            self._f_cache = cache
        f = em.transition(quat_to_rotation_matrix(n.q), n.d_angle, n.d_vel, dt, cache[2])
        self.p = em.predict_covariance(self.p, f, cache[1])
        n.clear_deltas()
        buf = self._buffer
        buf.append((t, n.pos, n.vel))
        if t - buf[0][0] > DELAY_HORIZON_US:
            buf.popleft()

    def delayed(self, t_usec: int) -> tuple[Vec3, Vec3]:
        """The buffered (position, velocity) nearest to ``t_usec`` (the oldest if it is older still)."""
        newer = None
        for entry in reversed(self._buffer):
            if entry[0] <= t_usec:
                if newer is not None and newer[0] - t_usec < t_usec - entry[0]:
                    entry = newer
                return entry[1], entry[2]
            newer = entry
        oldest = self._buffer[0]
        return oldest[1], oldest[2]

    def _apply(self, n: NominalState, rows: list[tuple[np.ndarray, float, float]]) -> None:
        dx = np.zeros(em.N_ERR)
        self.p = em.fuse_sequential(self.p, dx, rows)
        n.inject(dx)
        self.p = em.reset_covariance(self.p, dx[ATT:ATT + 3])

    def _gate(self, h: np.ndarray, innovation: float, r: float, gate_sd: float) -> float:
        return innovation * innovation / (gate_sd * gate_sd * em.innovation_variance(self.p, h, r))

    # ---- barometer, heading, fake position ----------------------------------------------------------
    def _fuse_baro(self, n: NominalState, z: float, t: int) -> None:
        assert self.origin is not None
        self._next_baro_usec = t + BARO_FUSION_PERIOD_US
        h = em.unit_row(POS + 2, -1.0)
        h[BARO] = 1.0
        innovation = z - (self.origin.alt_m - n.pos[2] + n.baro_offset)
        r = self.config.baro_noise_m ** 2
        self.ratio_hgt = self._gate(h, innovation, r, self.config.baro_gate_sd)
        if self.ratio_hgt <= 1.0:
            self._apply(n, [(h, innovation, r)])

    def _fuse_heading(self, n: NominalState, field: Vec3, t: int) -> None:
        self._next_mag_usec = t + MAG_FUSION_PERIOD_US
        roll, pitch, yaw = euler_of(n.q)
        measured = heading_from_mag(roll, pitch, field, self.config.mag_declination_rad)
        innovation = wrap_pi(measured - yaw)
        h = np.zeros(em.N_ERR)
        cp = max(math.cos(pitch), 1e-3)
        h[ATT + 1] = math.sin(roll) / cp
        h[ATT + 2] = math.cos(roll) / cp
        r = self.config.heading_noise_rad ** 2
        self.ratio_mag = self._gate(h, innovation, r, self.config.heading_gate_sd)
        if self.ratio_mag <= 1.0:
            self._apply(n, [(h, innovation, r)])

    def _fuse_fake_pos(self, n: NominalState, t: int) -> None:
        self._next_fake_usec = t + FAKE_POS_PERIOD_US
        sd = self.config.no_aid_noise_m if self.gps_ever_used else FAKE_POS_NOISE_ON_GROUND_M
        r = sd * sd
        self._apply(n, [(em.unit_row(POS + i), self.hold_pos[i] - n.pos[i], r) for i in range(2)])

    # ---- GPS ------------------------------------------------------------------------------------------
    def _gps(self, n: NominalState, g: GpsSample, origin: GeoPoint, t: int) -> None:
        if not self.gps_checks.update(g, t):
            return
        c = self.config
        meas_pos = ned_from_geodetic(origin, g.lat_deg, g.lon_deg, g.alt_amsl_m)
        past_pos, past_vel = self.delayed(t - c.gps_delay_usec)
        if not self.gps_aiding:
            self._reset_to_gps(n, meas_pos, g.vel_ned_m_s, past_pos, past_vel, g)
            self.gps_aiding = self.gps_ever_used = True
            self.last_aid_usec = self.last_pos_fused_usec = t
            return
        floor = c.gps_pos_noise_m
        r_h = max(g.eph_m, floor) ** 2
        r_v = max(g.epv_m, GPS_VERTICAL_NOISE_SCALE * floor) ** 2
        r_vel = c.gps_vel_noise_m_s ** 2
        pos_rows = [(em.unit_row(POS + i), meas_pos[i] - past_pos[i], r_h) for i in range(2)]
        hgt_row = (em.unit_row(POS + 2), meas_pos[2] - past_pos[2], r_v)
        vel_rows = [(em.unit_row(VEL + i), g.vel_ned_m_s[i] - past_vel[i], r_vel) for i in range(3)]
        self.ratio_pos = max(self._gate(h, y, r, c.gps_pos_gate_sd) for h, y, r in pos_rows)
        self.ratio_vel = max(self._gate(h, y, r, c.gps_vel_gate_sd) for h, y, r in vel_rows)
        ratio_gps_hgt = self._gate(*hgt_row, c.gps_pos_gate_sd)
        rows: list[tuple[np.ndarray, float, float]] = []
        if self.ratio_vel <= 1.0:
            rows += vel_rows
            self.last_aid_usec = t
            self.vel_reject_since_usec = None
        elif self.vel_reject_since_usec is None:
            self.vel_reject_since_usec = t
        elif (t - self.vel_reject_since_usec) * 1e-6 > POS_RESET_AFTER_REJECT_S:
            # the inertial solution has diverged (ECL: both reset to GPS after reset_timeout_max)
            self._reset_to_gps(n, meas_pos, g.vel_ned_m_s, past_pos, past_vel, g)
            self.vel_reject_since_usec = self.pos_reject_since_usec = None
            self.last_aid_usec = self.last_pos_fused_usec = t
            return
        self.gps_glitch = self.ratio_pos > 1.0
        if not self.gps_glitch:
            rows += pos_rows
            self.last_aid_usec = self.last_pos_fused_usec = t
            self.pos_reject_since_usec = None
        elif self.pos_reject_since_usec is None:
            self.pos_reject_since_usec = t
        if ratio_gps_hgt <= 1.0:
            rows.append(hgt_row)
        if rows:
            self._apply(n, rows)
        since = self.pos_reject_since_usec
        if since is not None and (t - since) * 1e-6 > POS_RESET_AFTER_REJECT_S and self.ratio_vel <= 1.0:
            self._reset_to_gps(n, meas_pos, None, past_pos, past_vel, g)
            self.pos_reject_since_usec = None
            self.last_pos_fused_usec = t

    def _reset_to_gps(self, n: NominalState, meas_pos: Vec3, meas_vel: Vec3 | None, past_pos: Vec3,
                      past_vel: Vec3, g: GpsSample) -> None:
        """Horizontal position (and velocity, when given) to the fix, carried forward by what happened since."""
        p = n.pos
        n.pos = (p[0] + meas_pos[0] - past_pos[0], p[1] + meas_pos[1] - past_pos[1], p[2])
        var_h = max(g.eph_m, self.config.gps_pos_noise_m) ** 2
        em.clear_block(self.p, POS, [var_h, var_h])
        if meas_vel is not None:
            v = n.vel
            n.vel = tuple(v[i] + meas_vel[i] - past_vel[i] for i in range(3))  # type: ignore[assignment]
            em.clear_block(self.p, VEL, [self.config.gps_vel_noise_m_s ** 2] * 3)
        self.resets += 1
        self.gps_glitch = False
        self.ratio_pos = 0.0
