"""What the estimator's status and covariance become on the MAVLink side (pure field values, no encoding).

- ``EKF_STATUS_REPORT`` (ardupilotmega.xml, id 193), read by MAVProxy: the flags carry ESTIMATOR_STATUS's bits up
  to 512 (the same meaning), never UNINITIALIZED (1024) once the filter runs, GPS_GLITCHING (32768) for a
  glitch; the "variances" are the square roots of the test ratios, as ArduPilot sends them (AP_NavEKF3_Outputs:
  below 0.5 good, 0.5-0.8 warning, above bad).
- ``ODOMETRY`` (id 331): the 21-element upper triangles (row-major) of the 6x6 pose covariance
  (x, y, z, roll, pitch, yaw) and velocity covariance (vx, vy, vz, rollspeed, pitchspeed, yawspeed) from the error
  covariance; the attitude error is about the body axes (Sola's local error), close to roll/pitch/yaw for the
  small tilts of a multicopter; rate variances are unknown (NaN, as the message allows).
- ``SYS_STATUS`` sensor bits that follow the estimator (PX4's SYS_STATUS stream): GPS present only while GPS is
  fused, AHRS healthy while the attitude is valid, XY position control healthy while the horizontal position is.

Pure.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from autopilot.estimation.base import EstimatorStatus

EKF_FLAGS_SHARED = 0x3FF
"""ESTIMATOR_STATUS bits 1..512 mean the same in EKF_STATUS_REPORT."""
EKF_UNINITIALIZED = 1024
EKF_GPS_GLITCHING = 32768
ESTIMATOR_GPS_GLITCH = 1024

SENSOR_3D_GYRO = 1
SENSOR_3D_ACCEL = 2
SENSOR_3D_MAG = 4
SENSOR_ABSOLUTE_PRESSURE = 8
SENSOR_GPS = 32
SENSOR_ATTITUDE_STABILIZATION = 1024
SENSOR_XY_POSITION_CONTROL = 4096
SENSOR_AHRS = 2097152


def ekf_status_report(status: EstimatorStatus, initialised: bool) -> tuple[int, float, float, float, float, float]:
    """(flags, velocity_variance, pos_horiz_variance, pos_vert_variance, compass_variance, terrain_alt_variance)."""
    flags = status.flags & EKF_FLAGS_SHARED
    if status.flags & ESTIMATOR_GPS_GLITCH:
        flags |= EKF_GPS_GLITCHING
    if not initialised:
        flags = EKF_UNINITIALIZED
    root = math.sqrt
    return (flags, root(max(status.test_ratio_vel, 0.0)), root(max(status.test_ratio_pos, 0.0)),
            root(max(status.test_ratio_hgt, 0.0)), root(max(status.test_ratio_mag, 0.0)), 0.0)


def upper_triangle(m: Sequence[Sequence[float]]) -> tuple[float, ...]:
    """The 21 upper-triangle entries of a 6x6 matrix, row-major (MAVLink's covariance layout)."""
    return tuple(float(m[i][j]) for i in range(6) for j in range(i, 6))


def odometry_covariances(p: Sequence[Sequence[float]]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(pose_covariance, velocity_covariance) for ODOMETRY from the 16x16 error covariance (NED, body attitude)."""
    nan = math.nan
    pose = [[float(p[i][j]) if i < 3 and j < 3 else nan for j in range(6)] for i in range(6)]
    for i in range(3):
        for j in range(3):
            pose[3 + i][3 + j] = float(p[6 + i][6 + j])
            pose[i][3 + j] = float(p[i][6 + j])
    vel = [[float(p[3 + i][3 + j]) if i < 3 and j < 3 else nan for j in range(6)] for i in range(6)]
    return upper_triangle(pose), upper_triangle(vel)


def sys_status_sensors(status: EstimatorStatus) -> tuple[int, int, int]:
    """(present, enabled, healthy) bits of the sensors and capabilities that follow the estimator."""
    base = SENSOR_3D_GYRO | SENSOR_3D_ACCEL | SENSOR_3D_MAG | SENSOR_ABSOLUTE_PRESSURE
    present = base | SENSOR_AHRS | SENSOR_ATTITUDE_STABILIZATION | SENSOR_XY_POSITION_CONTROL
    healthy = base
    if status.gps_fused:
        present |= SENSOR_GPS
        healthy |= SENSOR_GPS
    if status.attitude_valid:
        healthy |= SENSOR_AHRS | SENSOR_ATTITUDE_STABILIZATION
    if status.pos_horiz_valid:
        healthy |= SENSOR_XY_POSITION_CONTROL
    return present, present, healthy
