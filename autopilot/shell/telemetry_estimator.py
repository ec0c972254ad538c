"""The estimator's MAVLink messages: ESTIMATOR_STATUS (QGroundControl), EKF_STATUS_REPORT (MAVProxy), ODOMETRY.

Field values come from :mod:`autopilot.estimation.reporting` via the core's
:class:`~autopilot.flight.core.VehicleStatus`; this module only encodes them.

- ESTIMATOR_STATUS (230): flags (ESTIMATOR_STATUS_FLAGS), the test ratios of velocity, horizontal position,
  height and heading, and the 1-sigma horizontal and vertical position accuracies.
- EKF_STATUS_REPORT (193) is in ArduPilot's ``ardupilotmega`` dialect only: its message class comes from that
  dialect and is packed by the common-dialect link (the same MAVLink 2 framing, its own CRC extra), here at the
  edge and nowhere else.
- ODOMETRY (331): position NED (frame LOCAL_NED), attitude quaternion, velocity NED (child frame LOCAL_NED),
  body rates, the covariances (NaN where unknown; the first element NaN on the truth, which has none),
  reset_counter = the EKF's resets to GPS, estimator_type GPS_INS (the EKF) or NAIVE (the truth), quality 100
  while the horizontal position is valid, else 0.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as apm
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.estimation.reporting import ekf_status_report

if TYPE_CHECKING:
    from autopilot.flight.core import VehicleStatus

MSG_ID_ESTIMATOR_STATUS = mavlink2.MAVLINK_MSG_ID_ESTIMATOR_STATUS
MSG_ID_EKF_STATUS_REPORT = apm.MAVLINK_MSG_ID_EKF_STATUS_REPORT
MSG_ID_ODOMETRY = mavlink2.MAVLINK_MSG_ID_ODOMETRY
_NAN21 = (math.nan,) * 21


def estimator_status(mav: mavlink2.MAVLink, st: VehicleStatus) -> mavlink2.MAVLink_message:
    e = st.estimator
    return mav.estimator_status_encode(
        st.time_usec, e.flags & 0xFFFF, e.test_ratio_vel, e.test_ratio_pos, e.test_ratio_hgt, e.test_ratio_mag, 0.0,
        0.0, _finite(e.pos_horiz_accuracy_m), _finite(e.pos_vert_accuracy_m))


def ekf_status(st: VehicleStatus) -> mavlink2.MAVLink_message:
    flags, vel, pos, hgt, mag, terrain = ekf_status_report(st.estimator, st.ekf_initialised or not st.ekf_in_use)
    return apm.MAVLink_ekf_status_report_message(flags, vel, pos, hgt, mag, terrain, 0.0)  # type: ignore[return-value]


def odometry(mav: mavlink2.MAVLink, st: VehicleStatus) -> mavlink2.MAVLink_message:
    x, y, z = st.pos_ned_m
    vx, vy, vz = st.vel_ned_m_s
    p, q, r = st.rate_frd_rad_s
    pose, vel = st.odometry_covariance if st.odometry_covariance is not None else (_NAN21, _NAN21)
    return mav.odometry_encode(
        st.time_usec, mavlink2.MAV_FRAME_LOCAL_NED, mavlink2.MAV_FRAME_LOCAL_NED, x, y, z, st.q_ned_frd, vx, vy, vz,
        p, q, r, pose, vel, st.estimator_resets & 0xFF,
        mavlink2.MAV_ESTIMATOR_TYPE_GPS_INS if st.ekf_in_use else mavlink2.MAV_ESTIMATOR_TYPE_NAIVE,
        100 if st.estimator.pos_horiz_valid else 0)


def _finite(v: float) -> float:
    return v if math.isfinite(v) else 1e6
