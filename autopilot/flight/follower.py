"""A minimal flight stack that flies one trajectory with one controller: the paper's experiments (VI, VII).

:class:`TrajectoryFollower` is the smallest thing with ``step(frame: SimFrame) -> HilActuatorControls``:
no modes, no mission, no arming logic (always armed). Per frame it runs the same pieces the flight core
(:mod:`autopilot.flight.core`) runs, in the same order:

  1. the state estimate from the frame (the sensor adapter, then
     :class:`autopilot.estimation.base.TruthEstimator`, NED around ``origin``; or ``estimator``, e.g. the EKF,
     flown on from ``estimate_from_s`` of simulated time: before that it runs alongside while the vehicle flies on
     the truth, as a real filter converges on the ground before take-off);
  2. ``extra_estimators`` (wind estimators run alongside, passively, to compare estimators on one flight);
  3. the setpoint: ``trajectory.sample(t - start)`` (``start`` = the first frame's time unless given);
  4. the control chain (:class:`autopilot.flight.control_chain.ControlChain`, the one the flight core runs):
     optionally a wind estimator (with ``compensate`` its force is handed to the controller once valid), the
     controller (:func:`autopilot.control.make_controller` or an instance) with the mixer's saturation of the
     previous period, and the mixer: motor commands 0..1 in ``controls[0..3]``, ``mode`` armed | custom,
     ``flags`` lockstep.

The control period ``dt_s`` is the time between consecutive frames (the nominal ``control_period_s`` on the
first frame). After each step :attr:`TrajectoryFollower.last` holds what was computed (state, setpoint,
wrench, mixer output, wind estimate, adaptive alpha_hat) for logging and figures.

Pure: no I/O, no clocks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from autopilot.control import Controller, WindEstimate, WindEstimator, make_controller, make_wind_estimator
from autopilot.control.mixer import Mixer
from autopilot.estimation.base import Estimator, TruthEstimator
from autopilot.flight.control_chain import ControlChain
from autopilot.guidance.trajectory import Trajectory
from autopilot.hil.records import (
    FLAG_LOCKSTEP,
    MODE_FLAG_CUSTOM_MODE_ENABLED,
    MODE_FLAG_SAFETY_ARMED,
    HilActuatorControls,
    SimFrame,
)
from autopilot.hil.sensor_adapter import sensor_frame_from_sim
from autopilot.model.frames import DEFAULT_HOME, GeoPoint
from autopilot.model.params import ParamStore
from autopilot.model.types import (
    MixerOutput,
    TrajectoryPoint,
    VehicleState,
    Wrench,
    fast_init,
)
from autopilot.model.vehicle import Airframe

_UNUSED_CONTROLS = (0.0,) * 12
_ZERO_WRENCH = Wrench(0.0, (0.0, 0.0, 0.0))


class FollowerError(ValueError):
    """Invalid follower configuration (names the argument and value)."""


@fast_init
@dataclass(frozen=True, slots=True)
class FollowerStep:
    """What one :meth:`TrajectoryFollower.step` computed (SI units, NED around the follower's origin)."""

    time_s: float
    state: VehicleState
    """The estimate the controller acted on (ground truth through the wire's quantisation)."""
    setpoint: TrajectoryPoint
    wrench: Wrench
    """The controller's demand."""
    mixer: MixerOutput
    wind: WindEstimate | None
    """The wind estimator's output this period (None without an estimator)."""
    extra_wind: tuple[WindEstimate, ...]
    """The outputs of the passive ``extra_estimators`` (same order), never fed back."""
    compensating: bool
    """True when the estimate's force was handed to the controller this period."""
    alpha_hat: tuple[float, float, float, float, float] | None
    """The adaptive controller's [m, I_roll, I_pitch, I_yaw, m r] after this update (None for others)."""


class TrajectoryFollower:
    """Fly ``trajectory`` with ``controller`` (a name or an instance), always armed; see the module docstring."""

    def __init__(
        self,
        airframe: Airframe,
        params: ParamStore,
        controller: str | Controller,
        trajectory: Trajectory,
        *,
        origin: GeoPoint = DEFAULT_HOME,
        wind_estimator: str | WindEstimator | None = None,
        compensate: bool = False,
        extra_estimators: Sequence[str | WindEstimator] = (),
        start_time_s: float | None = None,
        control_period_s: float = 0.002,
        estimator: Estimator | None = None,
        estimate_from_s: float = 0.0,
    ) -> None:
        if not control_period_s > 0.0:
            raise FollowerError(f"control_period_s must be > 0, got {control_period_s!r}")
        if compensate and wind_estimator is None:
            raise FollowerError("compensate=True needs a wind_estimator")
        self.airframe = airframe
        self.params = params
        ctrl = make_controller(controller, params, airframe) if isinstance(controller, str) else controller
        wind = (make_wind_estimator(wind_estimator, params, airframe) if isinstance(wind_estimator, str)
                else wind_estimator)
        self.extra_estimators: tuple[WindEstimator, ...] = tuple(
            make_wind_estimator(e, params, airframe) if isinstance(e, str) else e for e in extra_estimators)
        self.trajectory = trajectory
        self.origin = origin
        self.chain = ControlChain(airframe, params, ctrl, wind, compensate)
        self._truth = TruthEstimator()
        self._estimator: Estimator = estimator if estimator is not None else self._truth
        self._estimate_from_s = estimate_from_s
        self._start_time_s = start_time_s
        self._control_period_s = control_period_s
        self._prev_time_usec: int | None = None
        self.last: FollowerStep | None = None
        # Looked up once, not per frame: a failed getattr(controller, "alpha_hat", None) costs an exception.
        self._has_alpha = hasattr(ctrl, "alpha_hat")

    @property
    def controller(self) -> Controller:
        return self.chain.controller

    @property
    def wind_estimator(self) -> WindEstimator | None:
        return self.chain.wind

    @property
    def compensate(self) -> bool:
        return self.chain.compensate

    @property
    def mixer(self) -> Mixer:
        return self.chain.mixer

    def reset(self) -> None:
        """Back to the state before the first frame (controller and estimator reset too)."""
        self.chain.reset()
        self._estimator.reset()
        for e in self.extra_estimators:
            e.reset()
        self._prev_time_usec = None
        self.last = None

    def current_setpoint(self) -> TrajectoryPoint | None:
        """The setpoint of the last step (None before the first)."""
        return None if self.last is None else self.last.setpoint

    def step(self, frame: SimFrame) -> HilActuatorControls:
        t_usec = frame.time_usec
        prev = self._prev_time_usec
        reset = prev is not None and (t_usec < prev or frame.is_reset)
        if reset:
            self.reset()
            prev = None
        dt_s = self._control_period_s if prev is None or t_usec == prev else (t_usec - prev) * 1e-6
        self._prev_time_usec = t_usec
        sensors = sensor_frame_from_sim(frame, reset)
        state = self._estimator.update(sensors, self.origin)
        if self._estimator is not self._truth and state.time_s < self._estimate_from_s:
            state = self._truth.update(sensors, self.origin)  # the estimator converges; fly on truth meanwhile
        if self._start_time_s is None:
            self._start_time_s = state.time_s

        chain = self.chain
        extra = (tuple(e.update(state, chain.applied, dt_s) for e in self.extra_estimators)
                 if self.extra_estimators else ())
        setpoint = self.trajectory.sample(state.time_s - self._start_time_s)
        out = chain.step(state, setpoint, dt_s)
        alpha = chain.controller.alpha_hat if self._has_alpha else None  # type: ignore[attr-defined]
        self.last = FollowerStep(time_s=state.time_s, state=state, setpoint=setpoint, wrench=chain.wrench, mixer=out,
                                 wind=chain.wind_estimate, extra_wind=extra, compensating=chain.compensating,
                                 alpha_hat=alpha)
        return HilActuatorControls(time_usec=t_usec, controls=out.commands + _UNUSED_CONTROLS,
                                   mode=MODE_FLAG_SAFETY_ARMED | MODE_FLAG_CUSTOM_MODE_ENABLED, flags=FLAG_LOCKSTEP)
