"""The estimator interface (issue 8, item 1) and its first implementation, the truth pass-through.

The flight core calls ``estimator.update(sensor_frame, origin)`` once per new frame and flies on the returned
:class:`~autopilot.model.types.VehicleState` (NED around ``origin``, SI units); it reads ``estimator.status``
for arming checks and health reporting. Which estimator runs is chosen by the parameter ``EST_SOURCE``
(:class:`EstimatorSource`: 0 = truth, 1 = the EKF of :mod:`autopilot.estimation.eskf`, the default), decoded
once.

:class:`TruthEstimator` is the state of the simulator's ground truth (``SensorFrame.truth``) as the wire
carries it, the paper's truth-based experiments: position (degE7 and mm on the wire, about 1 cm) -> NED metres
around the origin (:func:`autopilot.model.frames.ned_from_geodetic`'s arithmetic, inlined), velocity
(1 cm/s), attitude renormalised, body rates as sent, specific force from the IMU. The same numbers as the
former ``estimation.truth.state_from_frame``.

Pure. May import: the standard library, :mod:`autopilot.model`, :mod:`autopilot.hil`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Protocol

from autopilot.hil.sensor_adapter import SensorFrame
from autopilot.model.frames import EARTH_RADIUS_M, GeoPoint
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import VehicleState

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("EST_SOURCE", 1.0, 0.0, 1.0, "",
              "State estimate the vehicle flies on: 0 the simulator's ground truth (the paper's experiments), "
              "1 the error-state EKF on the simulated sensors"),
)


class EstimatorSource(IntEnum):
    """EST_SOURCE, decoded once."""

    TRUTH = 0
    EKF = 1


class EstimatorError(ValueError):
    """An estimator that cannot be built (names the parameter and value)."""


@dataclass(frozen=True, slots=True)
class EstimatorStatus:
    attitude_valid: bool
    velocity_valid: bool
    pos_horiz_valid: bool
    pos_vert_valid: bool
    gps_fused: bool
    pos_horiz_accuracy_m: float
    pos_vert_accuracy_m: float
    vel_accuracy_m_s: float
    test_ratio_pos: float = 0.0
    test_ratio_vel: float = 0.0
    test_ratio_hgt: float = 0.0
    test_ratio_mag: float = 0.0
    flags: int = 0
    """ESTIMATOR_STATUS_FLAGS bits (MAVLink)."""


class Estimator(Protocol):
    def reset(self) -> None: ...

    def update(self, sensors: SensorFrame, origin: GeoPoint) -> VehicleState: ...

    @property
    def status(self) -> EstimatorStatus: ...

    def preflight_failure(self) -> str | None:
        """Why the estimate is not good enough to arm on (a STATUSTEXT-ready sentence), or None."""
        ...


# ESTIMATOR_STATUS_FLAGS (common.xml): ATTITUDE 1, VELOCITY_HORIZ 2, VELOCITY_VERT 4, POS_HORIZ_REL 8,
# POS_HORIZ_ABS 16, POS_VERT_ABS 32
TRUTH_FLAGS = 1 | 2 | 4 | 8 | 16 | 32
_TRUTH_STATUS = EstimatorStatus(True, True, True, True, False, 0.0, 0.0, 0.0, flags=TRUTH_FLAGS)


class TruthEstimator:
    """EST_SOURCE = 0: the simulator's ground truth through the wire's quantisation (module docstring)."""

    def reset(self) -> None:
        """Nothing to forget: every estimate comes from one frame."""

    @property
    def status(self) -> EstimatorStatus:
        """Always valid in every part (the truth is); ``gps_fused`` False (no GPS is fused)."""
        return _TRUTH_STATUS

    def preflight_failure(self) -> str | None:
        """Never: the truth is always good enough."""
        return None

    def update(self, sensors: SensorFrame, origin: GeoPoint) -> VehicleState:
        s = sensors.truth
        # ned_from_geodetic(origin, ...) and quat_normalize, inlined (the same arithmetic): this runs every frame
        lat0 = origin.lat_deg
        north = math.radians(s.lat_deg - lat0) * EARTH_RADIUS_M
        east = math.radians(s.lon_deg - origin.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
        qw, qx, qy, qz = s.q_frd_to_ned
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if n == 0.0:
            raise ValueError("cannot normalize a zero quaternion")
        imu = sensors.imu
        return VehicleState(imu.time_usec * 1e-6, (north, east, origin.alt_m - s.alt_amsl_m), s.vel_ned_m_s,
                            (qw / n, qx / n, qy / n, qz / n), s.rate_frd_rad_s, imu.accel_frd_m_s2)


def estimator_source(params: ParamStore) -> EstimatorSource:
    """EST_SOURCE decoded (the store has already range-checked it)."""
    return EstimatorSource(int(round(params.get("EST_SOURCE"))))


def make_estimator(source: EstimatorSource, params: ParamStore | None = None) -> Estimator:
    """The estimator for ``source`` (the EKF configured from ``params``' EKF2_* values, defaults without)."""
    if source is EstimatorSource.TRUTH:
        return TruthEstimator()
    from autopilot.estimation.eskf import Eskf  # here: eskf imports this module
    from autopilot.estimation.eskf_params import EskfConfig
    return Eskf(EskfConfig.from_params(params) if params is not None else None)


def origin_of(sensors: SensorFrame) -> GeoPoint:
    """The geodetic position of a frame's ground truth, as the NED origin (the first frame's position)."""
    t = sensors.truth
    return GeoPoint(t.lat_deg, t.lon_deg, t.alt_amsl_m)


__all__ = [
    "PARAMS",
    "Estimator",
    "EstimatorError",
    "EstimatorSource",
    "EstimatorStatus",
    "TruthEstimator",
    "estimator_source",
    "make_estimator",
    "origin_of",
]
