"""The estimation stage: the sensors as the vehicle sees them, the estimator EST_SOURCE selects, and its watch.

Per frame the core asks it for the frame's SI sensors (:func:`autopilot.hil.sensor_adapter.sensor_frame_from_sim`,
then MAV_CMD_INJECT_FAILURE's failed sensors, :mod:`autopilot.hil.failure_injection`) and the estimate
(:meth:`update`); the estimator's status (a position invalid after EKF2_NOAID_TOUT without aiding) feeds the
failsafe state machine's position-loss condition (:mod:`autopilot.flight.failsafe`, COM_POS_FS_*).
It also gives the arming
check its estimator reason, the geodetic position of the estimate (the truth's exactly with EST_SOURCE = 0),
the motor outputs after an injected motor failure, and the estimator's part of the status snapshot.

Pure: no I/O, no clocks.
"""

from __future__ import annotations

from typing import Any

from autopilot.estimation.base import (
    Estimator,
    EstimatorError,
    EstimatorSource,
    TruthEstimator,
    estimator_source,
    make_estimator,
)
from autopilot.estimation.eskf import Eskf
from autopilot.estimation.eskf_params import EskfConfig
from autopilot.estimation.reporting import odometry_covariances
from autopilot.flight.commands import InjectFailure
from autopilot.flight.events import EventLog
from autopilot.flight.modes import CommandReason, CommandResult, MavSeverity
from autopilot.hil.failure_injection import FailureInjector
from autopilot.hil.records import SimFrame
from autopilot.hil.sensor_adapter import SensorFrame, TruthState, sensor_frame_from_sim
from autopilot.model.frames import GeoPoint, geodetic_from_ned
from autopilot.model.params import ParamStore
from autopilot.model.types import VehicleState


class EstimationStage:
    """The estimator behind :class:`autopilot.estimation.base.Estimator`, chosen by EST_SOURCE (see the module doc)."""

    def __init__(self) -> None:
        self.estimator: Estimator = TruthEstimator()
        self.source = EstimatorSource.TRUTH
        self.failures = FailureInjector()

    def reset(self) -> None:
        """Simulator reset: the filter restarts (injected failures stay, as on PX4 until cleared)."""
        self.estimator.reset()

    def configure(self, params: ParamStore, events: EventLog) -> None:
        """EST_SOURCE decoded once per parameter change; the EKF's config pushed."""
        source = estimator_source(params)
        if source is not self.source:
            try:
                self.estimator = make_estimator(source, params)
                self.source = source
            except EstimatorError as exc:
                events.text(MavSeverity.ERROR, f"{exc}: keeping {self.source.name}")
        elif isinstance(self.estimator, Eskf):
            self.estimator.configure(EskfConfig.from_params(params))

    def sensors_of(self, frame: SimFrame, reset: bool) -> SensorFrame:
        """The frame's SI sensor records as the (possibly failed) sensors deliver them."""
        sensors = sensor_frame_from_sim(frame, reset)
        return self.failures.apply(sensors) if self.failures.active else sensors

    def update(self, sensors: SensorFrame, origin: GeoPoint) -> VehicleState:
        return self.estimator.update(sensors, origin)

    def motors(self, commands: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        """The motor outputs after an injected motor failure."""
        return self.failures.motors(commands) if self.failures.active else commands

    def preflight_failure(self) -> str | None:
        """Why the estimator is not ready to arm (None: it is)."""
        return self.estimator.preflight_failure()

    def geodetic(self, state: VehicleState | None, origin: GeoPoint | None, truth: TruthState | None
                 ) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_m AMSL) of the estimate (the truth's exactly with EST_SOURCE = 0); zeros before
        the first frame."""
        if self.source is EstimatorSource.EKF:
            if state is None or origin is None:
                return (0.0, 0.0, 0.0)
            return geodetic_from_ned(origin, state.pos_ned_m)
        return (0.0, 0.0, 0.0) if truth is None else (truth.lat_deg, truth.lon_deg, truth.alt_amsl_m)

    def inject(self, cmd: InjectFailure, params: ParamStore, events: EventLog) -> CommandResult:
        """MAV_CMD_INJECT_FAILURE, when SYS_FAILURE_EN allows it (as PX4)."""
        if params.get("SYS_FAILURE_EN") < 0.5:
            return CommandResult.denied(CommandReason.NOT_AVAILABLE, "Failure injection disabled (SYS_FAILURE_EN = 0)")
        why = self.failures.set(cmd.unit, cmd.failure_type, cmd.instance)
        if why is not None:
            return CommandResult.unsupported(CommandReason.UNSUPPORTED_COMMAND, why)
        events.text(MavSeverity.WARNING, f"Failure injected: unit {cmd.unit}, type {cmd.failure_type}, "
                                         f"instance {cmd.instance}")
        return CommandResult.ok()

    def report(self) -> dict[str, Any]:
        """The estimator's fields of :class:`autopilot.flight.core.VehicleStatus`."""
        est = self.estimator
        if not isinstance(est, Eskf):
            return {"estimator": est.status}
        cov = odometry_covariances(est.aiding.p.tolist()) if est.aligned else None
        return {"estimator": est.status, "ekf_in_use": True, "ekf_initialised": est.aligned,
                "odometry_covariance": cov, "estimator_resets": est.aiding.resets}
