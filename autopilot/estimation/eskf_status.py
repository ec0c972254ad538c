"""The error-state EKF's health: validity, 1-sigma accuracies, test ratios, ESTIMATOR_STATUS flags, variances.

Flag bits are MAVLink's ESTIMATOR_STATUS_FLAGS (common.xml). The horizontal accuracy is
``sqrt(P_nn + P_ee)`` and the vertical ``sqrt(P_dd)`` (1 sigma, as PX4's ``get_ekf_lpos_accuracy``).

Pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.estimation.base import EstimatorStatus
from autopilot.estimation.eskf_aiding import Aiding
from autopilot.estimation.eskf_math import ATT, POS, VEL
from autopilot.model.frames import Vec3

ESTIMATOR_ATTITUDE = 1
ESTIMATOR_VELOCITY_HORIZ = 2
ESTIMATOR_VELOCITY_VERT = 4
ESTIMATOR_POS_HORIZ_REL = 8
ESTIMATOR_POS_HORIZ_ABS = 16
ESTIMATOR_POS_VERT_ABS = 32
ESTIMATOR_CONST_POS_MODE = 128
ESTIMATOR_PRED_POS_HORIZ_REL = 256
ESTIMATOR_PRED_POS_HORIZ_ABS = 512
ESTIMATOR_GPS_GLITCH = 1024
ESTIMATOR_ACCEL_ERROR = 2048

_NAN3 = (math.nan, math.nan, math.nan)


@dataclass(frozen=True, slots=True)
class Variances:
    """Diagonal of the error covariance by block: position NED (m^2), velocity NED (m^2/s^2), attitude error
    about FRD x, y, z (rad^2)."""

    pos_ned_m2: Vec3
    vel_ned_m2_s2: Vec3
    att_frd_rad2: Vec3


def variances_of(aiding: Aiding) -> Variances:
    if aiding.nominal is None:
        return Variances(_NAN3, _NAN3, _NAN3)
    d = aiding.p.diagonal().tolist()
    return Variances((d[POS], d[POS + 1], d[POS + 2]), (d[VEL], d[VEL + 1], d[VEL + 2]),
                     (d[ATT], d[ATT + 1], d[ATT + 2]))


def status_of(aiding: Aiding, now_usec: int) -> EstimatorStatus:
    """The status at ``now_usec`` (see the module docstring)."""
    if aiding.nominal is None:
        return EstimatorStatus(False, False, False, False, False, math.inf, math.inf, math.inf)
    p = aiding.p
    attitude = aiding.tilt_aligned
    aided = aiding.gps_aiding and attitude
    flags = ESTIMATOR_POS_VERT_ABS | ESTIMATOR_VELOCITY_VERT
    if attitude:
        flags |= ESTIMATOR_ATTITUDE
    if aided:
        flags |= (ESTIMATOR_VELOCITY_HORIZ | ESTIMATOR_POS_HORIZ_REL | ESTIMATOR_POS_HORIZ_ABS
                  | ESTIMATOR_PRED_POS_HORIZ_REL | ESTIMATOR_PRED_POS_HORIZ_ABS)
    else:
        flags |= ESTIMATOR_CONST_POS_MODE
        if attitude and aiding.gps_checks.passed:
            flags |= ESTIMATOR_PRED_POS_HORIZ_REL | ESTIMATOR_PRED_POS_HORIZ_ABS
    if aiding.gps_glitch:
        flags |= ESTIMATOR_GPS_GLITCH
    return EstimatorStatus(
        attitude_valid=attitude,
        velocity_valid=aided,
        pos_horiz_valid=aided,
        pos_vert_valid=True,
        gps_fused=aiding.gps_aiding,
        pos_horiz_accuracy_m=math.sqrt(p[POS, POS] + p[POS + 1, POS + 1]),
        pos_vert_accuracy_m=math.sqrt(p[POS + 2, POS + 2]),
        vel_accuracy_m_s=math.sqrt(p[VEL, VEL] + p[VEL + 1, VEL + 1] + p[VEL + 2, VEL + 2]),
        test_ratio_pos=aiding.ratio_pos,
        test_ratio_vel=aiding.ratio_vel,
        test_ratio_hgt=aiding.ratio_hgt,
        test_ratio_mag=aiding.ratio_mag,
        flags=flags,
    )
