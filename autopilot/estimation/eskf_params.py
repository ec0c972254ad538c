"""The error-state EKF's parameters (PX4 EKF2 names and semantics), declared once, and their typed record.

Names, units and defaults follow PX4's ``src/modules/ekf2/module.yaml`` / ``params_*.yaml`` (and the older
``ekf2_params.c``) where PX4 has the parameter; the defaults differ where this simulator's sensors (see the
airframe file's ``[sensors]`` table) make PX4's generic default wrong, and each such default says why.
``EKF2_BAR_B_NOISE`` (the barometer offset's random walk) is ours: PX4 estimates a baro bias in a separate
filter. Noises of the IMU are per-sample (discrete) standard deviations, as in EKF2: the process noise of a
delta velocity over ``dt`` is ``(EKF2_ACC_NOISE * dt)^2``; bias noises are random-walk densities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.model.params import ParamSpec, ParamStore

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("EKF2_PREDICT_US", 10000.0, 2000.0, 20000.0, "us",
              "Covariance prediction period: delta angles and velocities are accumulated over it (EKF2)"),
    ParamSpec("EKF2_GYR_NOISE", 0.015, 0.0001, 0.1, "rad/s", "Rate gyro noise for covariance prediction (EKF2)"),
    ParamSpec("EKF2_ACC_NOISE", 0.35, 0.01, 1.0, "m/s^2",
              "Accelerometer noise for covariance prediction (EKF2)"),
    ParamSpec("EKF2_GYR_B_NOISE", 0.001, 0.0, 0.01, "rad/s^2", "Process noise of the gyro bias (EKF2)"),
    ParamSpec("EKF2_ACC_B_NOISE", 0.003, 0.0, 0.01, "m/s^3", "Process noise of the accelerometer bias (EKF2)"),
    ParamSpec("EKF2_BAR_B_NOISE", 0.005, 0.0, 0.1, "m/s",
              "Process noise of the barometer height offset (random walk; ours, observable through GPS height)"),
    ParamSpec("EKF2_GPS_P_NOISE", 3.0, 0.01, 10.0, "m",
              "Lower limit of the GPS position noise; the fix's eph/epv are used when larger (EKF2 default 0.5: "
              "a receiver's error is correlated over tens of seconds, which a filter that takes each fix as "
              "independent can only be consistent with if the noise is inflated, here to 3 m)"),
    ParamSpec("EKF2_GPS_V_NOISE", 0.3, 0.01, 5.0, "m/s", "GPS velocity noise (EKF2)"),
    ParamSpec("EKF2_GPS_P_GATE", 5.0, 1.0, 10.0, "SD", "GPS position innovation gate (EKF2)"),
    ParamSpec("EKF2_GPS_V_GATE", 5.0, 1.0, 10.0, "SD", "GPS velocity innovation gate (EKF2)"),
    ParamSpec("EKF2_GPS_DELAY", 120.0, 0.0, 300.0, "ms",
              "GPS measurement delay relative to the IMU (EKF2 default 110; 120 is the simulated receiver's)"),
    ParamSpec("EKF2_BARO_NOISE", 0.5, 0.01, 15.0, "m",
              "Barometric height noise of a fused (20 Hz averaged) sample (EKF2 default 3.5 m is a real baro's "
              "gusts and prop wash, which the simulator has not)"),
    ParamSpec("EKF2_BARO_GATE", 5.0, 1.0, 10.0, "SD", "Barometric height innovation gate (EKF2)"),
    ParamSpec("EKF2_BARO_DELAY", 0.0, 0.0, 300.0, "ms", "Barometer measurement delay (EKF2)"),
    ParamSpec("EKF2_HEAD_NOISE", 0.1, 0.01, 1.0, "rad",
              "Magnetic heading noise (EKF2 default 0.3 is for uncalibrated compasses near motors)"),
    ParamSpec("EKF2_HDG_GATE", 2.6, 1.0, 10.0, "SD", "Heading innovation gate (EKF2)"),
    ParamSpec("EKF2_MAG_DECL", 4.09, -180.0, 180.0, "deg",
              "Magnetic declination, east positive (the simulator's field at home: atan2(0.015, 0.21))"),
    ParamSpec("EKF2_MAG_DELAY", 0.0, 0.0, 300.0, "ms", "Magnetometer measurement delay (EKF2)"),
    ParamSpec("EKF2_NOAID_TOUT", 5000000.0, 500000.0, 50000000.0, "us",
              "Maximum time without position or velocity aiding before the position is invalid (EKF2)"),
    ParamSpec("EKF2_NOAID_NOISE", 10.0, 0.5, 50.0, "m",
              "Noise of the constant-position fusion while unaided in flight (EKF2)"),
    ParamSpec("EKF2_REQ_EPH", 3.0, 2.0, 100.0, "m", "Required horizontal accuracy to start using GPS (EKF2)"),
    ParamSpec("EKF2_REQ_EPV", 5.0, 2.0, 100.0, "m", "Required vertical accuracy to start using GPS (EKF2)"),
    ParamSpec("EKF2_REQ_NSATS", 6.0, 4.0, 12.0, "", "Required number of satellites to start using GPS (EKF2)"),
    ParamSpec("EKF2_REQ_GPS_H", 10.0, 0.1, 30.0, "s",
              "Time the GPS checks must pass without a failure before GPS is used (EKF2)"),
)


@dataclass(frozen=True, slots=True)
class EskfConfig:
    """The parameters above in SI units (seconds, radians), read once per parameter change."""

    predict_period_usec: int = 10000
    gyro_noise_rad_s: float = 0.015
    accel_noise_m_s2: float = 0.35
    gyro_bias_noise_rad_s2: float = 0.001
    accel_bias_noise_m_s3: float = 0.003
    baro_offset_noise_m_s: float = 0.005
    gps_pos_noise_m: float = 3.0
    gps_vel_noise_m_s: float = 0.3
    gps_pos_gate_sd: float = 5.0
    gps_vel_gate_sd: float = 5.0
    gps_delay_usec: int = 120000
    baro_noise_m: float = 0.5
    baro_gate_sd: float = 5.0
    baro_delay_usec: int = 0
    heading_noise_rad: float = 0.1
    heading_gate_sd: float = 2.6
    mag_declination_rad: float = math.radians(4.09)
    mag_delay_usec: int = 0
    no_aid_timeout_usec: int = 5000000
    no_aid_noise_m: float = 10.0
    req_eph_m: float = 3.0
    req_epv_m: float = 5.0
    req_nsats: int = 6
    req_gps_health_s: float = 10.0

    @classmethod
    def from_params(cls, params: ParamStore) -> EskfConfig:
        g = params.get
        return cls(
            predict_period_usec=round(g("EKF2_PREDICT_US")),
            gyro_noise_rad_s=g("EKF2_GYR_NOISE"), accel_noise_m_s2=g("EKF2_ACC_NOISE"),
            gyro_bias_noise_rad_s2=g("EKF2_GYR_B_NOISE"), accel_bias_noise_m_s3=g("EKF2_ACC_B_NOISE"),
            baro_offset_noise_m_s=g("EKF2_BAR_B_NOISE"),
            gps_pos_noise_m=g("EKF2_GPS_P_NOISE"), gps_vel_noise_m_s=g("EKF2_GPS_V_NOISE"),
            gps_pos_gate_sd=g("EKF2_GPS_P_GATE"), gps_vel_gate_sd=g("EKF2_GPS_V_GATE"),
            gps_delay_usec=round(g("EKF2_GPS_DELAY") * 1000.0),
            baro_noise_m=g("EKF2_BARO_NOISE"), baro_gate_sd=g("EKF2_BARO_GATE"),
            baro_delay_usec=round(g("EKF2_BARO_DELAY") * 1000.0),
            heading_noise_rad=g("EKF2_HEAD_NOISE"), heading_gate_sd=g("EKF2_HDG_GATE"),
            mag_declination_rad=math.radians(g("EKF2_MAG_DECL")),
            mag_delay_usec=round(g("EKF2_MAG_DELAY") * 1000.0),
            no_aid_timeout_usec=round(g("EKF2_NOAID_TOUT")), no_aid_noise_m=g("EKF2_NOAID_NOISE"),
            req_eph_m=g("EKF2_REQ_EPH"), req_epv_m=g("EKF2_REQ_EPV"), req_nsats=round(g("EKF2_REQ_NSATS")),
            req_gps_health_s=g("EKF2_REQ_GPS_H"),
        )
