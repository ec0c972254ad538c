"""The error-state EKF the autopilot flies on (``EST_SOURCE`` = 1), behind the estimator interface.

Sola, "Quaternion kinematics for the error-state Kalman filter" (arXiv:1711.02508): nominal state propagated
from every IMU sample (:mod:`.eskf_state`), error-state covariance predicted every ``EKF2_PREDICT_US`` from
the accumulated delta angle and velocity, measurements fused into the error state, injected, and the error
reset (:mod:`.eskf_math`). PX4 EKF2's structure and parameters (:mod:`.eskf_params`):

- **Alignment** (:class:`.eskf_aiding.Aligner`): the first ``ALIGN_TIME_S`` of samples are averaged; tilt from
  the accelerometer, heading from the tilt-compensated magnetometer and ``EKF2_MAG_DECL``; position and velocity
  zero horizontally at the origin; the height from the barometer around the origin's altitude (offset zero).
  Tilt counts as aligned when its standard deviation is below 3 deg (ECL ``control.cpp``), latched.
- **GPS** (:mod:`.eskf_aiding`): used after the quality checks (:mod:`.gps_checks`) have held for
  ``EKF2_REQ_GPS_H``; position (N, E, D) and velocity fused with the delay ``EKF2_GPS_DELAY``: the innovation is
  formed against the state buffered at the measurement time (a buffer of the nominal state at the prediction
  rate, horizon ``DELAY_HORIZON_US``) and the correction applied now; a simplification of EKF2's delayed
  horizon that keeps the innovation's timing right. Gated per group (horizontal position, height, velocity)
  with ``innov^2 / (gate^2 S) <= 1`` (ECL ``vel_pos_fusion.cpp``); horizontal position and velocity are reset
  to GPS when aiding starts or resumes, and the position after ``POS_RESET_AFTER_REJECT_S`` of rejections (ECL
  ``reset_timeout_max``).
- **Barometer**: the latest sample fused every ``BARO_FUSION_PERIOD_US`` (EKF2: at most 20 Hz).
- **Magnetometer heading**: fused at ``MAG_FUSION_PERIOD_US`` as a yaw measurement (EKF2's heading fusion).
- **No aiding**: after ``EKF2_NOAID_TOUT`` without GPS position or velocity, the horizontal position is invalid
  and a constant position is fused with ``EKF2_NOAID_NOISE`` (EKF2's fake position, CONST_POS_MODE); before
  GPS is first used the same is fused with 0.5 m (the vehicle sits at the origin).
- **Reset**: a simulator reset (or time going backwards) restarts the filter from alignment.

Pure: no I/O, clocks or threads.
"""

from __future__ import annotations

from autopilot.estimation.base import EstimatorStatus
from autopilot.estimation.eskf_aiding import Aiding, Aligner
from autopilot.estimation.eskf_params import EskfConfig
from autopilot.estimation.eskf_status import Variances, status_of, variances_of
from autopilot.hil.sensor_adapter import SensorFrame
from autopilot.model.frames import GeoPoint
from autopilot.model.types import VehicleState

_ZERO3 = (0.0, 0.0, 0.0)
ARM_RATIO_POS = 0.5
ARM_RATIO_VEL = 0.5
ARM_RATIO_HGT = 1.0
"""PX4 commander's arming limits on the test ratios (COM_ARM_EKF_POS, _VEL, _HGT)."""


class Eskf:
    """The filter (see the module docstring). ``update`` once per frame; ``status`` for health and arming."""

    def __init__(self, config: EskfConfig | None = None) -> None:
        self.config = config if config is not None else EskfConfig()
        self.reset()

    def configure(self, config: EskfConfig) -> None:
        """New parameters (noises, gates, delays apply from the next sample; no restart)."""
        self.config = config
        self._aiding.configure(config)

    def reset(self) -> None:
        """Back to before alignment (a clean restart)."""
        self._aligner = Aligner(self.config)
        self._aiding = Aiding(self.config)
        self._last_usec: int | None = None
        self._status: EstimatorStatus | None = None
        self._state = VehicleState(0.0, _ZERO3, _ZERO3)

    @property
    def aligned(self) -> bool:
        return self._aiding.nominal is not None

    @property
    def aiding(self) -> Aiding:
        """The fusion logic and its state (for tests, status and reporting)."""
        return self._aiding

    def update(self, sensors: SensorFrame, origin: GeoPoint) -> VehicleState:
        """Propagate with this frame's IMU sample and fuse what it carries; the estimate at its time."""
        t = sensors.time_usec
        last = self._last_usec
        if sensors.reset or (last is not None and t < last):
            self.reset()
            last = None
        self._last_usec = t
        aiding = self._aiding
        nominal = aiding.nominal
        if nominal is None:
            nominal = self._aligner.add(sensors, origin)
            if nominal is None:
                return self._state
            aiding.start(nominal, self._aligner.initial_covariance(), t, origin)
            self._status = None
        elif last is not None and t > last:
            imu = sensors.imu
            nominal.propagate(imu.accel_frd_m_s2, imu.gyro_frd_rad_s, (t - last) * 1e-6)
            if t >= aiding.next_event_usec or sensors.gps is not None:
                aiding.step(sensors, origin, t)
                self._status = None
        p, v = nominal.pos, nominal.vel
        self._state = VehicleState(t * 1e-6, p, v, nominal.q, nominal.rate, nominal.specific_force)
        return self._state

    @property
    def state(self) -> VehicleState:
        """The last estimate."""
        return self._state

    @property
    def status(self) -> EstimatorStatus:
        """Validity, accuracies, test ratios and ESTIMATOR_STATUS flags (rebuilt only when they changed)."""
        if self._status is None:
            self._status = status_of(self._aiding, self._last_usec or 0)
        return self._status

    def preflight_failure(self) -> str | None:
        """Why arming must wait (PX4 estimatorCheck / ArduPilot's prearm texts), or None: the filter not aligned,
        a GPS check failing or not yet held, GPS not fused, or test ratios above PX4's arming limits (position and
        velocity 0.5, height 1.0)."""
        aiding = self._aiding
        if aiding.nominal is None or not aiding.tilt_aligned:
            return "EKF attitude not aligned"
        if aiding.gps_checks.failure is not None:
            return aiding.gps_checks.failure
        if not aiding.gps_aiding:
            return "EKF not using GPS"
        for name, ratio, limit in (("position", aiding.ratio_pos, ARM_RATIO_POS), ("velocity", aiding.ratio_vel,
                                   ARM_RATIO_VEL), ("height", aiding.ratio_hgt, ARM_RATIO_HGT)):
            if ratio > limit:
                return f"EKF {name} test ratio {ratio:.2f} (needs < {limit:.2f})"
        return None

    def variances(self) -> Variances:
        """Diagonal of the error covariance by block (NaN before alignment)."""
        return variances_of(self._aiding)
