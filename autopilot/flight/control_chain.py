"""The control chain: wind estimator, controller, mixer, with the mixer's saturation fed back (issue 8, item 1).

One implementation, shared by the flight core (:class:`autopilot.flight.core.AutopilotCore`) and the trajectory
follower (:class:`autopilot.flight.follower.TrajectoryFollower`): no second copy anywhere. Per control period
:meth:`ControlChain.step` runs, in this order:

  1. the wind estimator (if any), fed the wrench the mixer achieved over the period that just ended; with
     ``compensate`` its force is handed to the controller (``set_disturbance_force_ned``) once the estimate is
     valid (zero before);
  2. the adaptation switch (``set_adaptation_enabled``) when the caller says whether to adapt (the core: not
     on the ground, where the contact force, not the model, balances the thrust);
  3. the controller, with the mixer's saturation report of the previous period;
  4. the mixer (:class:`autopilot.control.mixer.Mixer`): motor commands 0..1, the achieved wrench, saturation.

:meth:`ControlChain.idle` is the armed-on-the-ground output (motors at MOT_IDLE, no control), :meth:`off` the
disarmed one. State: the controller's and estimator's own, the last saturation and the achieved wrench.

Pure: no I/O, no clocks; time is passed in (``dt_s``).
"""

from __future__ import annotations

from collections.abc import Callable

from autopilot.control.base import Controller
from autopilot.control.mixer import Mixer
from autopilot.control.wind_estimator import WindEstimate, WindEstimator
from autopilot.model.params import ParamStore
from autopilot.model.types import NO_SATURATION, ZERO3, MixerOutput, Saturation, TrajectoryPoint, VehicleState, Wrench
from autopilot.model.vehicle import Airframe

NO_WRENCH = Wrench(0.0, ZERO3)
"""No thrust, no torque (frozen: shared)."""


class ControlChain:
    """Wind estimator -> controller -> mixer, saturation fed back (see the module docstring)."""

    def __init__(self, airframe: Airframe, params: ParamStore, controller: Controller,
                 wind: WindEstimator | None = None, compensate: bool = True) -> None:
        self.mixer = Mixer(airframe, params)
        self.wind: WindEstimator | None = wind
        self.compensate = compensate
        self.set_controller(controller)
        self.saturation: Saturation = NO_SATURATION
        self.applied: Wrench = NO_WRENCH
        """The wrench the mixer achieved last period (what the wind estimator is fed)."""
        self.wrench: Wrench = NO_WRENCH
        """The controller's last demand."""
        self.wind_estimate: WindEstimate | None = None
        self.compensating = False

    def set_controller(self, controller: Controller) -> None:
        self.controller = controller
        self._set_adaptation: Callable[[bool], None] | None = getattr(controller, "set_adaptation_enabled", None)

    def set_wind_estimator(self, wind: WindEstimator | None) -> None:
        """Swap the estimator (WE_TYPE changed); the controller's disturbance force goes back to zero."""
        self.wind = wind
        self.controller.set_disturbance_force_ned(ZERO3)

    def reset(self) -> None:
        """Controller and estimator reset, no saturation, no achieved wrench (before a first frame)."""
        self.restart()
        self.applied = NO_WRENCH

    def restart(self) -> None:
        """Controller and estimator reset, no saturation (the controller takes the motors over)."""
        self.controller.reset()
        if self.wind is not None:
            self.wind.reset()
        self.saturation = NO_SATURATION

    def step(self, state: VehicleState, setpoint: TrajectoryPoint, dt_s: float, adapt: bool | None = None
             ) -> MixerOutput:
        """One control period (module docstring); ``adapt`` None leaves the adaptation switch alone."""
        wind = self.wind
        if wind is not None:
            est = wind.update(state, self.applied, dt_s)
            self.wind_estimate = est
            if self.compensate:
                self.compensating = est.valid
                self.controller.set_disturbance_force_ned(est.force_ned_n if est.valid else ZERO3)
        if adapt is not None and self._set_adaptation is not None:
            self._set_adaptation(adapt)
        wrench = self.controller.update(state, setpoint, dt_s, self.saturation)
        self.wrench = wrench
        out = self.mixer.mix(wrench)
        self.saturation = out.saturation
        self.applied = out.achieved
        return out

    def idle(self) -> MixerOutput:
        """Armed on the ground: the motors at idle, no control."""
        out = self.mixer.mix(NO_WRENCH)
        self.saturation = NO_SATURATION
        self.applied = out.achieved
        return out

    def off(self) -> None:
        """Disarmed: the motors stop (nothing achieved)."""
        self.applied = NO_WRENCH


__all__ = ["NO_WRENCH", "ControlChain"]
