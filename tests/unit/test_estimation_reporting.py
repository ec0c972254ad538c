"""The estimator's MAVLink field values (autopilot.estimation.reporting)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.estimation import reporting as rp
from autopilot.estimation.base import EstimatorStatus


def status(**kw: object) -> EstimatorStatus:
    base = dict(attitude_valid=True, velocity_valid=True, pos_horiz_valid=True, pos_vert_valid=True, gps_fused=True,
                pos_horiz_accuracy_m=0.5, pos_vert_accuracy_m=0.3, vel_accuracy_m_s=0.1, test_ratio_pos=0.25,
                test_ratio_vel=0.04, test_ratio_hgt=0.81, test_ratio_mag=0.0, flags=1 | 2 | 4 | 8 | 16 | 32)
    base.update(kw)
    return EstimatorStatus(**base)  # type: ignore[arg-type]


def test_ekf_status_report_sends_root_ratios_and_shared_flags() -> None:
    flags, vel, pos, hgt, mag, terrain = rp.ekf_status_report(status(), initialised=True)
    assert flags == 63 and not flags & rp.EKF_UNINITIALIZED
    assert (vel, pos, hgt, mag, terrain) == pytest.approx((0.2, 0.5, 0.9, 0.0, 0.0))
    glitch, *_ = rp.ekf_status_report(status(flags=63 | 1024), initialised=True)
    assert glitch & rp.EKF_GPS_GLITCHING and not glitch & rp.EKF_UNINITIALIZED
    assert rp.ekf_status_report(status(), initialised=False)[0] == rp.EKF_UNINITIALIZED


def test_odometry_covariance_layout() -> None:
    p = np.diag(np.arange(1.0, 17.0))
    p[0, 1] = p[1, 0] = 0.5
    pose, vel = rp.odometry_covariances(p.tolist())
    assert len(pose) == len(vel) == 21
    assert pose[0] == 1.0 and pose[1] == 0.5 and pose[6] == 2.0  # (0,0), (0,1), (1,1)
    assert pose[15] == 7.0 and pose[18] == 8.0 and pose[20] == 9.0  # roll, pitch, yaw variances
    assert vel[0] == 4.0 and vel[6] == 5.0 and vel[11] == 6.0
    assert math.isnan(vel[15]) and math.isnan(vel[20])  # rates unknown


def test_gps_is_present_and_healthy_only_while_fused() -> None:
    present, enabled, healthy = rp.sys_status_sensors(status())
    assert present & rp.SENSOR_GPS and healthy & rp.SENSOR_GPS and present == enabled
    present, _, healthy = rp.sys_status_sensors(status(gps_fused=False, pos_horiz_valid=False))
    assert not present & rp.SENSOR_GPS and not healthy & rp.SENSOR_GPS
    assert present & rp.SENSOR_XY_POSITION_CONTROL and not healthy & rp.SENSOR_XY_POSITION_CONTROL
    _, _, healthy = rp.sys_status_sensors(status(attitude_valid=False))
    assert not healthy & rp.SENSOR_AHRS
