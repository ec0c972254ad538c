"""The flight core: the whole flight stack stepped once per simulator frame (pure; issue 4, "Flight").

:class:`AutopilotCore` is what the autopilot process (``autopilot.shell``) and the in-process runner
(``sitl.runner``) drive. It is pure: no sockets, clocks or threads; its time is the last frame's
``time_usec`` (integer microseconds, converted to seconds once per step). Every command is a record of
:mod:`autopilot.flight.commands` applied by :meth:`AutopilotCore.apply` (at the last frame's simulated time)
and answered with a :class:`~autopilot.flight.modes.CommandResult` (MAV_RESULT, enum reason, text); the
methods ``arm()``, ``takeoff()``, ... build the record and call it.

The core composes stages; per frame, :meth:`AutopilotCore.step` runs, in this order:
  1. reset detection (time going backwards or ``FIELDS_RESET``): flight state re-initialised
     (disarmed, READY, every stage reset), mission and parameters kept, a StatusText event;
  2. the sensor adapter (:func:`autopilot.hil.sensor_adapter.sensor_frame_from_sim`: wire units -> SI), then the
     estimator chosen by EST_SOURCE (:mod:`autopilot.estimation.base`), NED around the origin;
  3. when ``ParamStore.version`` changed: typed configs pushed to the stages (guidance limits, sequencer, land
     detector), enum parameters decoded (EST_SOURCE, WE_TYPE, link-loss actions);
  4. pre-flight (:mod:`autopilot.flight.preflight`: GPS freshness, home), the land detector
     (:mod:`autopilot.flight.land_detector`), auto-disarm;
  5. the mode machine and the mission bridge (the sequencer, :mod:`autopilot.mission.sequencer`, says what to
     fly; its DO items come back as command records through ``apply``), then the safety stage
     (:mod:`autopilot.flight.safety`: the geofence check and the failsafe state machine of
     :mod:`autopilot.flight.failsafe`; its actions come back as Hold/RTL/Land/Disarm records with source
     FAILSAFE through ``apply``; a mode command from anyone else is the user's takeover);
  6. guidance (:mod:`autopilot.guidance.planner`), which turns that into a trajectory, sampled at the current time;
  7. the control chain (:class:`autopilot.flight.control_chain.ControlChain`: wind estimator, controller, mixer,
     saturation fed back), shared with the trajectory follower; idle motors armed on the ground, off disarmed;
  8. the battery (:mod:`autopilot.flight.battery`), integrated over the thrusts;
  9. the reply: ``HIL_ACTUATOR_CONTROLS`` with the motor commands in ``controls[0..3]`` when armed
     (all zero when disarmed), ``mode`` = 1 (custom mode enabled) | 128 when armed, ``flags`` = 1 (lockstep).

Home and origin: the origin of the NED frame is the first frame's position (the sim starts at home, on the
ground); home is set at the first valid GPS (a HIL_GPS with fix_type >= 3 within the last second of simulated
time) and again at arming (PX4). Arming checks: landed, GPS valid, home set (the shell adds "sim link alive").

Landed state (MAV_LANDED_STATE): ON_GROUND while disarmed or armed and idle (motors at MOT_IDLE, no control);
TAKEOFF from the moment the controller takes over until 80 % of the climb is done; IN_AIR; LANDING while
guidance descends to land; ON_GROUND again at touchdown, detected in any mode when the setpoint stays more
than LNDMC_SP_GAP below the vehicle, the thrust is below the nominal weight and the vertical speed below
LNDMC_Z_VEL_MAX, for LNDMC_TRIG_TIME. Then the motors idle and the vehicle disarms COM_DISARM_LAND later
(COM_DISARM_PRFLT after an arming without takeoff). After a forced disarm in the air it is IN_AIR until it
has been still for LNDMC_TRIG_TIME.

Commands follow MAVLINK_REQUIREMENTS.md section 3: duplicates are idempotent (arming twice, a second takeoff
to the same altitude, land while landing, RTL while returning are ACCEPTED and change nothing); what is valid
but not allowed now is DENIED (arm in the air, RTL/land-by-mode/reposition on the ground, MISSION without a
mission); what may pass soon is TEMPORARILY_REJECTED (no frame yet, no GPS, OFFBOARD without setpoints).

Events (:meth:`AutopilotCore.pop_events`) tell the shell what to broadcast: MISSION_ITEM_REACHED,
STATUSTEXT, and mode changes (the shell sends the next HEARTBEAT at once). Everything else it reports
comes from the :meth:`AutopilotCore.status` snapshot; the shell diffs ``mission_seq`` to send
MISSION_CURRENT immediately when it changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from autopilot.control import CONTROLLER_NAMES, WIND_ESTIMATOR_NAMES, make_controller, make_wind_estimator
from autopilot.estimation.base import (
    Estimator,
    EstimatorError,
    EstimatorSource,
    TruthEstimator,
    estimator_source,
    make_estimator,
    origin_of,
)
from autopilot.flight.battery import BatteryModel
from autopilot.flight.commands import (
    Arm,
    ChangeSpeed,
    Command,
    CommandSource,
    Disarm,
    EnableGeofence,
    Hold,
    Land,
    OffboardTarget,
    Reposition,
    ReturnToLaunch,
    SetController,
    SetCurrentItem,
    SetMode,
    SetOffboardTarget,
    SetParam,
    StartMission,
    Takeoff,
)
from autopilot.flight.control_chain import ControlChain
from autopilot.flight.failsafe import FailsafeAction
from autopilot.flight.land_detector import LandDetector, LandDetectorConfig
from autopilot.flight.modes import CommandReason, CommandResult, FlightMode, MavLandedState, MavSeverity, MissionState
from autopilot.flight.preflight import Preflight
from autopilot.flight.safety import SafetyInputs, SafetyStage, SafetyStatus
from autopilot.guidance.planner import Guidance, GuidanceLimits, Phase
from autopilot.guidance.trajectory import TrajectoryError
from autopilot.hil.records import (
    FLAG_LOCKSTEP,
    MODE_FLAG_CUSTOM_MODE_ENABLED,
    MODE_FLAG_SAFETY_ARMED,
    HilActuatorControls,
    SimFrame,
)
from autopilot.hil.sensor_adapter import TruthState, sensor_frame_from_sim
from autopilot.mission.items import MissionItem
from autopilot.mission.sequencer import (
    Climb,
    FlyLeg,
    HoldHere,
    MissionItemReached,
    MissionSequencer,
    NavTarget,
    ReturnHome,
    SequencerConfig,
    SpeedChange,
)
from autopilot.mission.sequencer import Land as LandTarget
from autopilot.model.frames import (
    GeoPoint,
    Quat,
    Vec3,
    euler_from_quat,
    geodetic_from_ned,
    ned_from_geodetic,
)
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import ZERO3, SpeedKind, TrajectoryPoint, VehicleState
from autopilot.model.vehicle import Airframe

# ---- records the shell consumes ----------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class StatusText:
    """Broadcast STATUSTEXT(severity, text); severity is a :class:`~autopilot.flight.modes.MavSeverity`."""

    severity: int
    text: str


@dataclass(frozen=True, slots=True)
class ModeChanged:
    """The flight mode changed (the shell sends a HEARTBEAT at once)."""

    mode: FlightMode


Event = MissionItemReached | StatusText | ModeChanged


@dataclass(frozen=True, slots=True)
class VehicleStatus:
    """A snapshot of the vehicle for telemetry, taken after the last step (SI units, NED around the origin).

    ``pos_ned_m`` is relative to the EKF origin (the first frame's position; LOCAL_POSITION_NED);
    ``home_ned_m`` is home in the same frame (HOME_POSITION x, y, z). ``alt_rel_m`` is the altitude above
    home (0 before home is set). ``landed_state`` is a MAV_LANDED_STATE, ``mission_state`` a
    MISSION_STATE; ``mission_seq`` is the current item (0 with no mission), ``mission_total`` the count.
    ``motor_commands`` are the last commands sent (0..1, motor index order; zeros when disarmed).
    ``setpoint`` is the guidance setpoint the controller followed (None on the ground / disarmed) and
    ``tracking_error_m`` the distance from it.
    """

    time_usec: int
    mode: FlightMode
    armed: bool
    landed_state: MavLandedState
    pos_ned_m: Vec3
    vel_ned_m_s: Vec3
    q_ned_frd: Quat
    rate_frd_rad_s: Vec3
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float
    heading_rad: float
    """Yaw in [0, 2 pi): clockwise from north."""
    home: GeoPoint | None
    home_ned_m: Vec3 | None
    gps_ok: bool
    gps_fix_type: int
    gps_satellites: int
    mission_seq: int
    mission_total: int
    mission_state: MissionState
    arming_ok: bool
    arming_reason: str
    """Why arming would be refused now ("" when ``arming_ok``)."""
    battery_voltage_v: float
    battery_remaining_pct: float
    battery_current_a: float
    motor_commands: tuple[float, float, float, float]
    setpoint: TrajectoryPoint | None
    tracking_error_m: float
    controller: str
    offboard_stream_live: bool
    safety: SafetyStatus | None = None
    """The failsafes, the battery warning level and the geofence (:class:`autopilot.flight.safety.SafetyStatus`)."""

    @property
    def in_air(self) -> bool:
        return self.landed_state in (MavLandedState.IN_AIR, MavLandedState.TAKEOFF, MavLandedState.LANDING)


# ---- parameters ---------------------------------------------------------------------------------

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("COM_DISARM_LAND", 2.0, -1.0, 20.0, "s", "Auto-disarm this long after touchdown (-1: never)"),
    ParamSpec("COM_DISARM_PRFLT", 10.0, -1.0, 60.0, "s", "Auto-disarm when armed this long, no takeoff (-1: never)"),
    ParamSpec("COM_DL_LOSS_T", 10.0, 1.0, 300.0, "s", "GCS link loss after this long without a GCS heartbeat (shell)"),
    ParamSpec("NAV_DLL_ACT", 0.0, 0.0, 3.0, "", "GCS link loss action in the air: 0 none, 1 hold, 2 RTL, 3 land"),
    ParamSpec("COM_OF_LOSS_T", 1.0, 0.1, 60.0, "s", "Offboard setpoint stream lost after this long (shell)"),
    ParamSpec("COM_OBL_ACT", 0.0, 0.0, 2.0, "", "Offboard loss action: 0 hold, 1 land, 2 RTL"),
    ParamSpec("LNDMC_Z_VEL_MAX", 0.25, 0.01, 5.0, "m/s", "Touchdown: vertical speed below this"),
    ParamSpec("LNDMC_SP_GAP", 0.3, 0.05, 5.0, "m", "Touchdown: descent setpoint at least this far below"),
    ParamSpec("LNDMC_TRIG_TIME", 0.5, 0.0, 10.0, "s", "Touchdown: conditions held this long"),
    ParamSpec("WE_TYPE", 0.0, 0.0, 2.0, "",
              "Wind estimate fed to the controller as a disturbance force: 0 none, 1 drag observer, 2 paper (V)"),
)

_WE_NAMES = {1: "drag", 2: "paper"}
# Enum members used on every frame, as module globals (a class attribute lookup on an Enum costs ~0.1 us).
_ON_GROUND = MavLandedState.ON_GROUND
_MISSION_ACTIVE = MissionState.ACTIVE
_MISSION_COMPLETE = MissionState.COMPLETE
_MODE_MISSION = FlightMode.MISSION
_MODE_TAKEOFF = FlightMode.TAKEOFF
_DESCEND = Phase.DESCEND
_FAILSAFE = CommandSource.FAILSAFE
_USER_MODE_COMMANDS = (Takeoff, Land, ReturnToLaunch, Hold, SetMode, StartMission, Reposition)
"""Commands that choose a mode: from anyone but a failsafe, a takeover of a failsafe's Hold, RTL or Land."""
_UNUSED_CONTROLS = (0.0,) * 12
"""HIL_ACTUATOR_CONTROLS.controls[4..15]."""


# ---- the core -----------------------------------------------------------------------------------

class AutopilotCore:
    """The flight stack, stepped once per simulator frame (see the module docstring).

    ``params`` must hold :func:`autopilot.flight.param_table.make_param_store`'s table (every module's PARAMS).
    ``controller``: one of :data:`autopilot.control.CONTROLLER_NAMES`.
    """

    def __init__(self, airframe: Airframe, params: ParamStore, controller: str = "fl") -> None:
        self.airframe = airframe
        self.params = params
        self._controller_name = controller
        self._pre = Preflight()
        self._land = LandDetector(LandDetectorConfig.from_params(params))
        self._chain = ControlChain(airframe, params, make_controller(controller, params, airframe))
        self._estimator: Estimator = TruthEstimator()
        self._estimator_source = EstimatorSource.TRUTH
        self._guidance = Guidance(GuidanceLimits.from_params(params))
        self._sequencer = MissionSequencer((), SequencerConfig.from_params(params))
        self._battery = BatteryModel(params)
        self._wind_type = 0
        self._params_version = -1
        self._handlers: dict[type, Callable[[Any, float], CommandResult]] = {
            Arm: self._do_arm, Disarm: self._do_disarm, Takeoff: self._do_takeoff, Land: self._do_land,
            ReturnToLaunch: self._do_rtl, Hold: self._do_hold, SetMode: self._do_set_mode,
            StartMission: self._do_start_mission, SetCurrentItem: self._do_set_current_item,
            ChangeSpeed: self._do_change_speed, Reposition: self._do_reposition,
            SetOffboardTarget: self._do_set_offboard_target, SetController: self._do_set_controller,
            SetParam: self._do_set_param, EnableGeofence: self._do_enable_geofence,
        }
        self._events: list[Event] = []
        self._mode = FlightMode.READY
        self.safety = SafetyStage(params)
        """The failsafe state machine and the geofence (the shell feeds it the wall-clock link times)."""
        self._init_flight_state()
        self._sync_params()

    # ---- state ----------------------------------------------------------------------------------
    def _init_flight_state(self) -> None:
        self._t_us: int | None = None
        self._now_s = 0.0
        self._pre.reset()
        self._state: VehicleState | None = None
        self._frame_truth: TruthState | None = None
        """The last frame's ground truth (its geodetic position is converted only when asked for)."""
        self._last_reply: HilActuatorControls | None = None
        self._armed = False
        self._flying = False
        self._has_flown = False
        self._land.reset()
        self._ground_since_s = 0.0
        self._takeoff_target_down_m: float | None = None
        self._motor_commands: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self._setpoint: TrajectoryPoint | None = None
        self._offboard_target: OffboardTarget | None = None
        self._planned_target_id: int | None = None
        self._chain.reset()
        self._guidance.clear()
        self._guidance.reset_speeds()
        self._battery.reset()
        self.safety.reset()

    def _sync_params(self) -> None:
        p = self.params
        if p.version == self._params_version:
            return
        self._params_version = p.version
        self._guidance.set_limits(GuidanceLimits.from_params(p))
        self._sequencer.config = SequencerConfig.from_params(p)
        self._disarm_land_s = p.get("COM_DISARM_LAND")
        self._disarm_preflight_s = p.get("COM_DISARM_PRFLT")
        self._land.configure(LandDetectorConfig.from_params(p))
        self.safety.configure(p)
        source = estimator_source(p)
        if source is not self._estimator_source:
            try:
                self._estimator = make_estimator(source)
                self._estimator_source = source
            except EstimatorError as exc:
                self._text(MavSeverity.ERROR, f"{exc}: keeping {self._estimator_source.name}")
        we = int(round(p.get("WE_TYPE")))
        if we != self._wind_type:
            self._wind_type = we
            self._chain.set_wind_estimator(
                make_wind_estimator(_WE_NAMES[we], p, self.airframe) if we in _WE_NAMES else None)

    # ---- events ---------------------------------------------------------------------------------
    def _emit(self, event: Event) -> None:
        self._events.append(event)

    def _text(self, severity: MavSeverity, text: str) -> None:
        self._events.append(StatusText(int(severity), text))

    def pop_events(self) -> list[Event]:
        """Events since the last call, oldest first."""
        events, self._events = self._events, []
        return events

    def _set_mode(self, mode: FlightMode) -> None:
        if mode is self._mode:
            return
        if self._mode is FlightMode.MISSION and self._sequencer.state is MissionState.ACTIVE:
            self._sequencer.pause()
        self._mode = mode
        self._planned_target_id = None
        self._emit(ModeChanged(mode))

    # ---- the step -------------------------------------------------------------------------------
    def step(self, frame: SimFrame) -> HilActuatorControls:
        """Run the flight stack for one frame; returns the HIL_ACTUATOR_CONTROLS reply (see the module doc)."""
        t_us = frame.time_usec
        if t_us == self._t_us and self._last_reply is not None:
            return self._last_reply  # a repeated frame (a reset frame too): the same answer, no control run
        reset = self._t_us is not None and (frame.is_reset or t_us < self._t_us)
        if reset:
            self._reset("simulator reset" if frame.is_reset else "simulator time went backwards")
        dt_s = 0.0 if self._t_us is None else (t_us - self._t_us) * 1e-6
        self._t_us = t_us
        self._now_s = t = t_us * 1e-6
        sensors = sensor_frame_from_sim(frame, reset)
        if self._pre.origin is None:
            self._pre.origin = origin_of(sensors)
        state = self._estimator.update(sensors, self._pre.origin)
        self._state = state
        self._frame_truth = sensors.truth
        if self.params.version != self._params_version:
            self._sync_params()

        self._pre.update(t_us, sensors.gps)
        if self._pre.home is None and self._gps_ok() and not self._armed:
            self._set_home_here()
            self._text(MavSeverity.INFO, "Home position set")

        self._run_logic(t, state)

        commands: tuple[float, float, float, float]
        if self._armed and self._flying and dt_s > 0.0:
            sp = self._guidance.sample(t, dt_s)
            if sp is None:
                self._guidance.plan_hold(t, state)
                sp = self._guidance.sample(t, dt_s)
            assert sp is not None
            # Adaptation learns the flight dynamics: on the ground the contact force, not the model, balances
            # the thrust, so alpha_hat would drift (the mass estimate grows while the motors spin up).
            out = self._chain.step(state, sp, dt_s, adapt=not self._on_ground())
            self._setpoint = sp
            commands = out.commands
            thrusts: tuple[float, ...] = out.thrusts_n
        elif self._armed:
            out = self._chain.idle()  # on the ground: motors at idle
            self._setpoint = None
            commands = out.commands
            thrusts = out.thrusts_n
        else:
            self._chain.off()
            self._setpoint = None
            commands = (0.0, 0.0, 0.0, 0.0)
            thrusts = ()
        self._motor_commands = commands
        self._battery.integrate(thrusts, dt_s)
        mode = MODE_FLAG_CUSTOM_MODE_ENABLED | (MODE_FLAG_SAFETY_ARMED if self._armed else 0)
        reply = HilActuatorControls(t_us, commands + _UNUSED_CONTROLS, mode, FLAG_LOCKSTEP)
        self._last_reply = reply
        return reply

    def _run_logic(self, t: float, state: VehicleState) -> None:
        """Landed state, auto-disarm, the mode and the mission, then the failsafes (in this order, every frame)."""
        self._update_landed(t, state)
        if self._armed:
            if not self._flying:
                self._auto_disarm(t)
            self._run_mode(t, state)
        self._run_safety(t, state)

    # ---- failsafes (the safety stage decides; its actions are commands with source FAILSAFE) -------------
    def _run_safety(self, t: float, state: VehicleState) -> None:
        home_ned = self._pre.home_ned
        p = state.pos_ned_m
        rel = (p[0] - home_ned[0], p[1] - home_ned[1], p[2] - home_ned[2]) if home_ned is not None else ZERO3
        est = self._estimator.status
        out = self.safety.step(t, SafetyInputs(self._armed, self._flying, self._mode, self._pre.home, rel,
                                               state.vel_ned_m_s, 0.01 * self._battery.estimate.remaining_pct,
                                               est.pos_horiz_valid, est.pos_horiz_accuracy_m,
                                               self._offboard_target is None))
        for ev in out.events:
            self._text(ev.severity, ev.text)
        if out.command is not None:
            self._failsafe(out.command)
        elif out.resume_user_mode and self._armed and self._flying:
            resumes: dict[FlightMode, Command] = {FlightMode.MISSION: StartMission(None, _FAILSAFE),
                                                  FlightMode.RTL: ReturnToLaunch(_FAILSAFE),
                                                  FlightMode.LAND: Land(_FAILSAFE)}
            resume = resumes.get(self.safety.resume_mode)
            if resume is not None:
                self.apply(resume)

    def poll_safety(self) -> None:
        """Run the failsafes without a new frame (the shell calls this while the simulator link is stalled)."""
        if self._state is not None:
            self._run_safety(self._now_s, self._state)

    def _failsafe(self, action: FailsafeAction) -> None:
        """Command what the failsafe decided: RTL falls back to Land, anything refused to Hold."""
        if action is FailsafeAction.DISARM:
            self.apply(Disarm(True, _FAILSAFE))
            return
        records: dict[FailsafeAction, Command] = {FailsafeAction.HOLD: Hold(_FAILSAFE),
                                                  FailsafeAction.RTL: ReturnToLaunch(_FAILSAFE),
                                                  FailsafeAction.LAND: Land(_FAILSAFE)}
        record = records[action]
        result = self.apply(record)
        if not result.accepted and action is FailsafeAction.RTL:
            result = self.apply(Land(_FAILSAFE))
        if not result.accepted:
            self.apply(Hold(_FAILSAFE))

    def _rtl_target_ned(self) -> Vec3:
        """Where RTL lands: the nearest of home and the rally points (RTL_TYPE), at home's ground height."""
        home, home_ned, origin = self._pre.home, self._pre.home_ned, self._pre.origin
        assert home is not None and home_ned is not None and origin is not None
        lat, lon, _ = self._frame_geo
        dest = self.safety.rtl_target(home, lat, lon)
        if dest is home:
            return home_ned
        n, e, _ = ned_from_geodetic(origin, dest.lat_deg, dest.lon_deg, home.alt_m)
        return (n, e, home_ned[2])

    def _reset(self, why: str) -> None:
        """Simulator reset: flight state re-initialised (disarmed, READY); mission and parameters kept."""
        self._init_flight_state()
        self._sequencer.set_items(self._sequencer.items)
        self._set_mode(FlightMode.READY)
        self._text(MavSeverity.WARNING, f"{why}: flight state re-initialised (disarmed)")

    # ---- helpers --------------------------------------------------------------------------------
    def _gps_ok(self) -> bool:
        return self._pre.gps_ok

    @property
    def _frame_geo(self) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_m AMSL) of the last frame; zeros before the first."""
        truth = self._frame_truth
        return (0.0, 0.0, 0.0) if truth is None else (truth.lat_deg, truth.lon_deg, truth.alt_amsl_m)

    def _set_home_here(self) -> None:
        self._pre.set_home(*self._frame_geo)

    def _alt_rel_m(self) -> float:
        if self._state is None:
            return 0.0
        ref = self._pre.home_ned[2] if self._pre.home_ned is not None else 0.0
        return ref - self._state.pos_ned_m[2]

    def _on_ground(self) -> bool:
        return self._land.landed is _ON_GROUND

    def _arming_check(self) -> CommandReason:
        """Why arming would be refused now (NONE: it would pass): the pre-flight checks, then the safety stage's
        (outside an enabled geofence, battery critical)."""
        reason = self._pre.arming_check(self._state is not None, self._on_ground())
        if reason is not CommandReason.NONE or self._state is None or self._pre.home_ned is None:
            return reason
        p, h = self._state.pos_ned_m, self._pre.home_ned
        return self.safety.arming_refusal(self._pre.home, (p[0] - h[0], p[1] - h[1], p[2] - h[2]))

    # ---- landed state ---------------------------------------------------------------------------
    def _start_flying(self) -> None:
        """Hand the motors to the controller (a takeoff from the ground, or a plan in the air)."""
        if self._flying:
            return
        self._flying = True
        self._has_flown = True
        self._chain.restart()
        self._land.start_flying(None if self._state is None else self._state.pos_ned_m[2])

    def _note_climb_target(self, down_m: float | None) -> None:
        """The height the current takeoff climbs to (landed state TAKEOFF until most of it is done)."""
        self._land.note_climb_target(down_m)

    def _update_landed(self, t: float, state: VehicleState) -> None:
        descending = self._flying and self._armed and self._guidance.phase(t) is _DESCEND
        sp = self._guidance.last_setpoint if self._armed and self._flying else None
        if self._land.update(t, state, self._armed, self._flying, descending,
                             None if sp is None else sp.pos_ned_m[2], self._chain.applied.thrust_n):
            self._touchdown(t)

    def _touchdown(self, t: float) -> None:
        self._flying = False
        self._land.touched_down()
        self._ground_since_s = t
        self._guidance.clear()
        self._chain.controller.reset()
        self._text(MavSeverity.INFO, "Landed")

    def _auto_disarm(self, t: float) -> None:
        if not self._armed or self._flying or not self._on_ground():
            return
        limit = self._disarm_land_s if self._has_flown else self._disarm_preflight_s
        if limit >= 0.0 and t - self._ground_since_s >= limit:
            self._disarm("Disarmed: landed" if self._has_flown else "Disarmed: no takeoff after arming")

    def _disarm(self, text: str) -> None:
        self._armed = False
        self._flying = False
        self._land.disarmed()
        self._guidance.clear()
        self._chain.controller.reset()
        self._takeoff_target_down_m = None
        if self._sequencer.state is MissionState.ACTIVE:
            self._sequencer.pause()
        self._set_mode(FlightMode.READY)
        self._text(MavSeverity.INFO, text)

    # ---- modes ----------------------------------------------------------------------------------
    def _run_mode(self, t: float, state: VehicleState) -> None:
        if not self._armed:
            return
        mode = self._mode
        if mode is _MODE_MISSION:
            self._run_mission(t, state)
        elif mode is _MODE_TAKEOFF and self._takeoff_target_down_m is not None:
            done = self._guidance.finished(t) and abs(state.pos_ned_m[2] - self._takeoff_target_down_m) \
                <= self._sequencer.config.alt_radius_m
            if done:
                self._takeoff_target_down_m = None
                self._set_mode(FlightMode.HOLD)  # keeps the plan: it ends in a hold at the top
                self._text(MavSeverity.INFO, "Takeoff complete")

    def _run_mission(self, t: float, state: VehicleState) -> None:
        seq = self._sequencer
        if seq.state is not _MISSION_ACTIVE:
            return
        assert self._pre.origin is not None and self._pre.home is not None
        planned, target = self._planned_target_id, seq.target
        flown = planned is not None and target is not None and target.target_id == planned \
            and self._guidance.finished(t)
        for ev in seq.update(t, state.pos_ned_m, self._on_ground(), self._pre.origin, self._pre.home, flown):
            if isinstance(ev, MissionItemReached):
                self._emit(ev)
                self._text(MavSeverity.INFO, f"Reached mission item {ev.seq}")
            elif isinstance(ev, SpeedChange):
                self._apply_speed_change(ev, t)
        if seq.state is _MISSION_COMPLETE:
            self._text(MavSeverity.INFO, "Mission complete")
        target = seq.target
        if target is not None and target.target_id != self._planned_target_id:
            self._planned_target_id = target.target_id
            self._fly_target(t, state, target)

    def _apply_speed_change(self, ev: SpeedChange, t: float) -> None:
        result = self.apply(ChangeSpeed(ev.speed_m_s, ev.kind, CommandSource.MISSION), t)
        self._text(MavSeverity.INFO, f"Mission item {ev.seq}: {result.text}")

    def _plan(self, what: str, plan: Callable[[], None]) -> CommandResult:
        """Run a guidance plan; a generator refusing its input (TrajectoryError) is reported, and the vehicle holds."""
        try:
            plan()
        except TrajectoryError as exc:
            self._text(MavSeverity.ERROR, f"{what}: cannot plan ({exc}): holding")
            if self._state is not None and self._flying:
                self._guidance.plan_hold(self._now_s, self._state)
                self._set_mode(FlightMode.HOLD)
            return CommandResult.failed(CommandReason.PLAN_FAILED, f"{what}: cannot plan: {exc}")
        return CommandResult.ok()

    def _fly_target(self, t: float, state: VehicleState, target: NavTarget) -> None:
        self._plan(f"mission item {self._sequencer.current_seq}", lambda: self._fly_target_unchecked(t, state, target))

    def _fly_target_unchecked(self, t: float, state: VehicleState, target: NavTarget) -> None:
        g = self._guidance
        assert self._pre.home_ned is not None
        if isinstance(target, FlyLeg):
            self._start_flying()
            g.plan_leg(t, state, [w.pos_ned_m for w in target.waypoints], [w.yaw_rad for w in target.waypoints])
        elif isinstance(target, Climb):
            self._start_flying()
            self._note_climb_target(target.down_m)
            g.plan_climb(t, state, target.down_m, target.yaw_rad)
        elif isinstance(target, LandTarget):
            if self._flying:
                g.plan_land(t, state, self._pre.home_ned[2], target.pos_ned_m, target.yaw_rad)
        elif isinstance(target, ReturnHome):
            if self._flying:
                g.plan_rtl(t, state, self._rtl_target_ned(), self._sequencer.config.acc_radius_m)
        elif isinstance(target, HoldHere) and self._flying and g.final_point() is None:
            g.plan_hold(t, state)
        elif isinstance(target, HoldHere) and self._flying:
            fp = g.final_point()
            if fp is not None and math.dist(fp.pos_ned_m, state.pos_ned_m) > self._sequencer.config.acc_radius_m:
                g.plan_hold(t, state)

    # ---- commands (applied at the last frame's simulated time) ----------------------------------
    def apply(self, command: Command, t_s: float | None = None) -> CommandResult:
        """Apply one command record (:mod:`autopilot.flight.commands`) at simulated time ``t_s`` (None: the last
        frame's time, which is what every caller passes). The one entry for every command source."""
        handler = self._handlers.get(type(command))
        if handler is None:
            return CommandResult.unsupported(CommandReason.UNSUPPORTED_COMMAND, f"command {command!r} not supported")
        result = handler(command, self._now_s if t_s is None else t_s)
        if result.accepted and isinstance(command, _USER_MODE_COMMANDS) and command.source is not _FAILSAFE:
            self.safety.user_mode(self._mode)
        return result

    def _no_frame(self) -> CommandResult | None:
        if self._state is None:
            return CommandResult.rejected(CommandReason.NO_FRAME, "no simulator data yet")
        return None

    def _do_arm(self, cmd: Arm, t_s: float) -> CommandResult:
        if self._armed:
            return CommandResult.ok(CommandReason.ALREADY_ARMED)
        if (r := self._no_frame()) is not None:
            return r
        reason = self._arming_check()
        if reason is CommandReason.NOT_LANDED:
            return CommandResult.denied(reason, "arming denied: not landed")
        if reason is not CommandReason.NONE:
            return CommandResult.rejected(reason, f"arming refused: {reason.value}")
        self._armed = True
        self._flying = False
        self._has_flown = False
        self._ground_since_s = t_s
        self._set_home_here()
        self._guidance.clear()
        self._chain.controller.reset()
        self._text(MavSeverity.INFO, "Armed")
        if self._mode is FlightMode.MISSION:
            self._start_sequencer(None)
        elif self._mode is not FlightMode.READY:
            self._set_mode(FlightMode.READY)
        return CommandResult.ok()

    def _do_disarm(self, cmd: Disarm, t_s: float) -> CommandResult:
        if not self._armed:
            return CommandResult.ok(CommandReason.ALREADY_DISARMED)
        if self._flying and not self._on_ground() and not cmd.force:
            return CommandResult.denied(CommandReason.IN_AIR, "disarm denied: in the air (use force)")
        self._disarm("Disarmed" if not cmd.force else "Disarmed by force")
        return CommandResult.ok()

    def _do_takeoff(self, cmd: Takeoff, t_s: float) -> CommandResult:
        """An absolute target, so a repeated command does not stack; in the air it changes the altitude here."""
        if (r := self._no_frame()) is not None:
            return r
        if not self._armed:
            return CommandResult.denied(CommandReason.NOT_ARMED, "takeoff denied: not armed")
        alt_rel_m = cmd.alt_rel_m
        alt = self.params.get("MIS_TAKEOFF_ALT") if alt_rel_m is None or math.isnan(alt_rel_m) else alt_rel_m
        if not (math.isfinite(alt) and 0.0 < alt <= self.params.spec("MIS_TAKEOFF_ALT").max):
            return CommandResult.denied(CommandReason.INVALID_ARGUMENT,
                                        f"takeoff denied: altitude {alt_rel_m!r} m must be in (0, "
                                        f"{self.params.spec('MIS_TAKEOFF_ALT').max}]")
        assert self._pre.home_ned is not None and self._state is not None
        down = self._pre.home_ned[2] - alt
        if self._mode is FlightMode.TAKEOFF and self._takeoff_target_down_m is not None \
                and abs(self._takeoff_target_down_m - down) < 0.05:
            return CommandResult.ok(CommandReason.ALREADY_TAKING_OFF)
        self._set_mode(FlightMode.TAKEOFF)
        self._start_flying()
        self._note_climb_target(down)
        self._takeoff_target_down_m = down
        state = self._state
        result = self._plan("takeoff", lambda: self._guidance.plan_climb(t_s, state, down))
        if result.accepted:
            self._text(MavSeverity.INFO, f"Taking off to {alt:.1f} m")
        return result

    def _do_land(self, cmd: Land, t_s: float) -> CommandResult:
        """Descend and land here (brakes first); on the ground: accepted, nothing to do."""
        if (r := self._no_frame()) is not None:
            return r
        if not self._armed or not self._flying:
            return CommandResult.ok(CommandReason.ALREADY_LANDED)
        if self._mode is FlightMode.LAND:
            return CommandResult.ok(CommandReason.ALREADY_LANDING)
        assert self._state is not None and self._pre.home_ned is not None
        self._set_mode(FlightMode.LAND)
        state, ground = self._state, self._pre.home_ned[2]
        result = self._plan("land", lambda: self._guidance.plan_land(t_s, state, ground))
        if result.accepted:
            self._text(MavSeverity.INFO, "Landing")
        return result

    def _do_rtl(self, cmd: ReturnToLaunch, t_s: float) -> CommandResult:
        """Climb to RTL_RETURN_ALT (if lower), fly home, land. DENIED on the ground."""
        if (r := self._no_frame()) is not None:
            return r
        if not self._armed or not self._flying:
            return CommandResult.denied(CommandReason.ON_GROUND, "RTL denied: on the ground")
        if self._mode is FlightMode.RTL:
            return CommandResult.ok(CommandReason.ALREADY_RETURNING)
        assert self._state is not None and self._pre.home_ned is not None
        self._set_mode(FlightMode.RTL)
        state, home, radius = self._state, self._rtl_target_ned(), self._sequencer.config.acc_radius_m
        result = self._plan("RTL", lambda: self._guidance.plan_rtl(t_s, state, home, radius))
        if result.accepted:
            self._text(MavSeverity.INFO, "Returning to launch")
        return result

    def _do_hold(self, cmd: Hold, t_s: float) -> CommandResult:
        """Hold the current position (brake smoothly); armed on the ground: HOLD mode, staying landed."""
        if (r := self._no_frame()) is not None:
            return r
        if not self._armed:
            return CommandResult.denied(CommandReason.NOT_ARMED, "hold denied: disarmed")
        if self._mode is FlightMode.HOLD:
            if cmd.source is _FAILSAFE and self._flying and self._state is not None:
                self._takeoff_target_down_m = None
                self._guidance.plan_hold(t_s, self._state)  # a failsafe Hold brakes a reposition in progress
            return CommandResult.ok(CommandReason.ALREADY_HOLDING)
        assert self._state is not None
        self._set_mode(FlightMode.HOLD)
        self._takeoff_target_down_m = None
        if self._flying:
            self._guidance.plan_hold(t_s, self._state)
        return CommandResult.ok()

    def _do_set_mode(self, cmd: SetMode, t_s: float) -> CommandResult:
        """Switch mode (DO_SET_MODE); each mode has the rules of its command."""
        mode, src = cmd.mode, cmd.source
        if mode is FlightMode.READY:
            if self._armed and self._flying:
                return CommandResult.denied(CommandReason.IN_AIR, "READY denied: in the air")
            self._set_mode(FlightMode.READY)
            return CommandResult.ok()
        if mode is FlightMode.TAKEOFF:
            if self._mode is FlightMode.TAKEOFF:
                return CommandResult.ok(CommandReason.ALREADY_TAKING_OFF)
            return self._do_takeoff(Takeoff(None, src), t_s)
        if mode is FlightMode.HOLD:
            return self._do_hold(Hold(src), t_s)
        if mode is FlightMode.MISSION:
            return self._do_start_mission(StartMission(None, src), t_s)
        if mode is FlightMode.RTL:
            return self._do_rtl(ReturnToLaunch(src), t_s)
        if mode is FlightMode.LAND:
            if not self._armed or not self._flying:
                return CommandResult.denied(CommandReason.ON_GROUND, "LAND denied: on the ground")
            return self._do_land(Land(src), t_s)
        return self._start_offboard(t_s)

    def _start_sequencer(self, first_seq: int | None) -> bool:
        seq = self._sequencer
        fresh = seq.state in (MissionState.NOT_STARTED, MissionState.COMPLETE) or first_seq is not None
        if not seq.start(first_seq):
            return False
        if fresh:
            self._guidance.reset_speeds()
        self._planned_target_id = None
        return True

    def _do_start_mission(self, cmd: StartMission, t_s: float) -> CommandResult:
        """Fly the mission (MISSION_START / mode MISSION): from ``first_seq`` if given, else resume where it was
        (from item 0 after COMPLETE). Disarmed: MISSION mode is set and the mission starts on arming."""
        seq, first_seq = self._sequencer, cmd.first_seq
        if seq.total == 0:
            return CommandResult.denied(CommandReason.NO_MISSION, "mission denied: no mission")
        if first_seq is not None and not 0 <= first_seq < seq.total:
            return CommandResult.denied(CommandReason.NO_SUCH_ITEM,
                                        f"mission denied: item {first_seq} not in 0..{seq.total - 1}")
        if self._mode is FlightMode.MISSION and seq.state is MissionState.ACTIVE and first_seq is None:
            return CommandResult.ok(CommandReason.MISSION_ALREADY_RUNNING)
        why = self.safety.mission_refusal(self._pre.home or self._pre.origin, seq.items)
        if why is not None:
            return CommandResult.denied(CommandReason.MISSION_LEAVES_GEOFENCE, f"mission denied: {why}")
        if not self._armed:
            if first_seq is not None:
                seq.set_current(first_seq)
            self._set_mode(FlightMode.MISSION)
            return CommandResult.ok(CommandReason.MISSION_STARTS_WHEN_ARMED)
        self._set_mode(FlightMode.MISSION)
        self._start_sequencer(first_seq)
        self._text(MavSeverity.INFO, f"Mission started at item {seq.current_seq}")
        return CommandResult.ok()

    def _do_reposition(self, cmd: Reposition, t_s: float) -> CommandResult:
        """Fly to a point (DO_REPOSITION), then hold there (HOLD mode). NaN lat/lon: here; None/NaN alt: keep it."""
        if (r := self._no_frame()) is not None:
            return r
        if not self._armed or not self._flying:
            return CommandResult.denied(CommandReason.ON_GROUND, "reposition denied: on the ground (take off first)")
        assert self._state is not None and self._pre.origin is not None
        lat_deg, lon_deg, alt_amsl_m = cmd.lat_deg, cmd.lon_deg, cmd.alt_amsl_m
        here_lat, here_lon, here_alt = geodetic_from_ned(self._pre.origin, self._state.pos_ned_m)
        lat = here_lat if math.isnan(lat_deg) else lat_deg
        lon = here_lon if math.isnan(lon_deg) else lon_deg
        alt = here_alt if alt_amsl_m is None or math.isnan(alt_amsl_m) else alt_amsl_m
        bad = CommandReason.INVALID_ARGUMENT
        if not (math.isfinite(lat) and -90.0 <= lat <= 90.0):
            return CommandResult.denied(bad, f"reposition denied: latitude {lat_deg!r}")
        if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
            return CommandResult.denied(bad, f"reposition denied: longitude {lon_deg!r}")
        if not math.isfinite(alt):
            return CommandResult.denied(bad, f"reposition denied: altitude {alt_amsl_m!r}")
        target = ned_from_geodetic(self._pre.origin, lat, lon, alt)
        self._set_mode(FlightMode.HOLD)
        self._takeoff_target_down_m = None
        state = self._state
        return self._plan("reposition", lambda: self._guidance.plan_leg(t_s, state, [target], name="reposition"))

    def _do_set_offboard_target(self, cmd: SetOffboardTarget, t_s: float) -> CommandResult:
        """A new offboard setpoint (also marks the stream live, which OFFBOARD mode needs)."""
        target = cmd.target
        for name, vec in (("pos_ned_m", target.pos_ned_m), ("vel_ned_m_s", target.vel_ned_m_s)):
            if vec is not None and not all(math.isfinite(c) for c in vec):
                return CommandResult.denied(CommandReason.INVALID_ARGUMENT,
                                            f"offboard target {name} = {vec!r} is not finite")
        for name, val in (("yaw_rad", target.yaw_rad), ("yaw_rate_rad_s", target.yaw_rate_rad_s)):
            if val is not None and not math.isfinite(val):
                return CommandResult.denied(CommandReason.INVALID_ARGUMENT,
                                            f"offboard target {name} = {val!r} is not finite")
        self._offboard_target = target
        if self._mode is FlightMode.OFFBOARD:
            self._guidance.set_offboard_target(target.pos_ned_m, target.vel_ned_m_s, target.yaw_rad,
                                               target.yaw_rate_rad_s)
        return CommandResult.ok()

    def _start_offboard(self, t_s: float) -> CommandResult:
        if (r := self._no_frame()) is not None:
            return r
        if not self._armed:
            return CommandResult.denied(CommandReason.NOT_ARMED, "OFFBOARD denied: not armed")
        target = self._offboard_target
        if target is None:
            return CommandResult.rejected(CommandReason.NO_OFFBOARD_STREAM,
                                          "OFFBOARD refused: no offboard setpoint stream")
        if self._mode is FlightMode.OFFBOARD:
            return CommandResult.ok(CommandReason.ALREADY_OFFBOARD)
        assert self._state is not None
        self._set_mode(FlightMode.OFFBOARD)
        self._takeoff_target_down_m = None
        self._start_flying()
        self._note_climb_target(None)
        self._guidance.start_offboard(self._state)
        self._guidance.set_offboard_target(target.pos_ned_m, target.vel_ned_m_s, target.yaw_rad,
                                           target.yaw_rate_rad_s)
        return CommandResult.ok()

    def _do_set_current_item(self, cmd: SetCurrentItem, t_s: float) -> CommandResult:
        """MISSION_SET_CURRENT: fly to ``seq`` next (at once when the mission is running)."""
        if not self._sequencer.set_current(cmd.seq):
            return CommandResult.denied(CommandReason.NO_SUCH_ITEM,
                                        f"no mission item {cmd.seq} (mission has {self._sequencer.total})")
        self._planned_target_id = None
        return CommandResult.ok()

    def _do_change_speed(self, cmd: ChangeSpeed, t_s: float) -> CommandResult:
        """MAV_CMD_DO_CHANGE_SPEED (COMMAND_LONG/INT and the mission item alike): the ``kind`` speed; any value
        <= 0 (-1) or NaN leaves it unchanged. Clipped to the parameter maxima. A command (not the mission's own
        item) re-plans the current mission leg at the new speed."""
        speed_m_s, kind = cmd.speed_m_s, cmd.kind
        if not math.isfinite(speed_m_s) or speed_m_s <= 0.0:
            return CommandResult.ok(CommandReason.SPEED_UNCHANGED)
        try:
            now = self._guidance.set_speed(kind, speed_m_s)
        except ValueError as exc:
            return CommandResult.denied(CommandReason.INVALID_ARGUMENT, str(exc))
        if self._mode is FlightMode.MISSION and cmd.source is not CommandSource.MISSION:
            self._sequencer.restart_target()
            self._planned_target_id = None
        return CommandResult.ok(text=f"{kind.value} speed {now:.2f} m/s")

    def _do_set_controller(self, cmd: SetController, t_s: float) -> CommandResult:
        """Select the controller by name (disarmed only)."""
        if self._armed:
            return CommandResult.denied(CommandReason.ARMED, "controller change denied: disarm first")
        try:
            controller = make_controller(cmd.name, self.params, self.airframe)
        except ValueError as exc:
            return CommandResult.denied(CommandReason.INVALID_ARGUMENT, str(exc))
        self._chain.set_controller(controller)
        self._controller_name = cmd.name
        return CommandResult.ok()

    def _do_set_param(self, cmd: SetParam, t_s: float) -> CommandResult:
        try:
            self.params.set(cmd.name, cmd.value)
        except ValueError as exc:
            return CommandResult.denied(CommandReason.INVALID_ARGUMENT, str(exc))
        return CommandResult.ok()

    def _do_enable_geofence(self, cmd: EnableGeofence, t_s: float) -> CommandResult:
        self.safety.geofence.enable(cmd.enabled)
        self._text(MavSeverity.INFO, "Geofence enabled" if cmd.enabled else "Geofence disabled")
        return CommandResult.ok()

    # ---- the commands as methods (each builds its record and goes through apply) ------------------
    def arm(self) -> CommandResult:
        return self.apply(Arm())

    def disarm(self, force: bool = False) -> CommandResult:
        return self.apply(Disarm(force))

    def takeoff(self, alt_rel_m: float | None = None) -> CommandResult:
        return self.apply(Takeoff(alt_rel_m))

    def land(self) -> CommandResult:
        return self.apply(Land())

    def return_to_launch(self) -> CommandResult:
        return self.apply(ReturnToLaunch())

    def hold(self) -> CommandResult:
        return self.apply(Hold())

    def set_mode(self, mode: FlightMode) -> CommandResult:
        return self.apply(SetMode(mode))

    def start_mission(self, first_seq: int | None = None) -> CommandResult:
        return self.apply(StartMission(first_seq))

    def reposition(self, lat_deg: float, lon_deg: float, alt_amsl_m: float | None = None) -> CommandResult:
        return self.apply(Reposition(lat_deg, lon_deg, alt_amsl_m))

    def set_offboard_target(self, target: OffboardTarget) -> CommandResult:
        return self.apply(SetOffboardTarget(target))

    def set_current_item(self, seq: int) -> CommandResult:
        return self.apply(SetCurrentItem(seq))

    def set_speed(self, speed_m_s: float, kind: SpeedKind = SpeedKind.HORIZONTAL) -> CommandResult:
        return self.apply(ChangeSpeed(speed_m_s, kind))

    def set_controller(self, name: str) -> CommandResult:
        return self.apply(SetController(name))

    def offboard_link_lost(self) -> None:
        """The shell saw the setpoint stream stop (COM_OF_LOSS_T, wall clock): the stream is not live any more.
        Flying, the failsafe (COM_OBL_ACT) is the safety stage's, from the shell's link times; on the ground
        OFFBOARD is left at once (HOLD armed, READY disarmed)."""
        self._offboard_target = None
        if self._mode is FlightMode.OFFBOARD and not (self._armed and self._flying):
            self._set_mode(FlightMode.HOLD if self._armed else FlightMode.READY)
        self.poll_safety()  # the failsafe acts now, not at the next frame

    # ---- mission management ---------------------------------------------------------------------
    @property
    def mission_items(self) -> tuple[MissionItem, ...]:
        """The mission as uploaded (for MISSION_REQUEST_LIST downloads)."""
        return self._sequencer.items

    def set_mission(self, items: Sequence[MissionItem]) -> None:
        """Replace the mission (validated items numbered 0..n-1): NOT_STARTED at item 0. Flying it: HOLD."""
        flying_mission = self._mode is FlightMode.MISSION and self._armed and self._flying
        self._sequencer.set_items(items)
        self._planned_target_id = None
        if flying_mission:
            self.hold()
            self._text(MavSeverity.WARNING, "Mission replaced in flight: holding")
        elif self._mode is FlightMode.MISSION and self._armed and not items:
            self._set_mode(FlightMode.READY)

    def clear_mission(self) -> None:
        """MISSION_CLEAR_ALL: no mission; MISSION mode is left (HOLD in the air, READY on the ground)."""
        self._sequencer.clear()
        self._planned_target_id = None
        if self._mode is FlightMode.MISSION:
            if self._armed and self._flying:
                self.hold()
            else:
                self._set_mode(FlightMode.READY)

    # ---- telemetry ------------------------------------------------------------------------------
    @property
    def mode(self) -> FlightMode:
        return self._mode

    @property
    def armed(self) -> bool:
        return self._armed

    @property
    def controller_name(self) -> str:
        return self._controller_name

    @property
    def origin(self) -> GeoPoint | None:
        """The EKF origin: the first frame's position (NED frame of ``pos_ned_m``)."""
        return self._pre.origin

    @property
    def state(self) -> VehicleState | None:
        return self._state

    def current_setpoint(self) -> TrajectoryPoint | None:
        """The guidance setpoint of the last frame (None on the ground or disarmed); cheaper than status()."""
        return self._setpoint

    def status(self) -> VehicleStatus:
        """A snapshot after the last step (see :class:`VehicleStatus`)."""
        st = self._state
        pos = st.pos_ned_m if st is not None else ZERO3
        vel = st.vel_ned_m_s if st is not None else ZERO3
        q = st.q_ned_frd if st is not None else (1.0, 0.0, 0.0, 0.0)
        rate = st.rate_frd_rad_s if st is not None else ZERO3
        lat, lon, alt = self._frame_geo
        yaw = euler_from_quat(q)[2]
        why = CommandReason.ALREADY_ARMED if self._armed else self._arming_check()
        ok, reason = why is CommandReason.NONE, "" if why is CommandReason.NONE else why.value
        bat = self._battery.estimate
        seq = self._sequencer
        sp = self._setpoint
        err = math.dist(sp.pos_ned_m, pos) if sp is not None else 0.0
        return VehicleStatus(
            time_usec=self._t_us or 0,
            mode=self._mode,
            armed=self._armed,
            landed_state=self._land.landed,
            pos_ned_m=pos,
            vel_ned_m_s=vel,
            q_ned_frd=q,
            rate_frd_rad_s=rate,
            lat_deg=lat,
            lon_deg=lon,
            alt_amsl_m=alt,
            alt_rel_m=self._alt_rel_m(),
            heading_rad=yaw % (2.0 * math.pi),
            home=self._pre.home,
            home_ned_m=self._pre.home_ned,
            gps_ok=self._gps_ok(),
            gps_fix_type=self._pre.gps_fix_type,
            gps_satellites=self._pre.gps_satellites,
            mission_seq=seq.current_seq,
            mission_total=seq.total,
            mission_state=seq.state,
            arming_ok=ok,
            arming_reason=reason,
            battery_voltage_v=bat.voltage_v,
            battery_remaining_pct=bat.remaining_pct,
            battery_current_a=bat.current_a,
            motor_commands=self._motor_commands,
            setpoint=sp,
            tracking_error_m=err,
            controller=self._controller_name,
            offboard_stream_live=self._offboard_target is not None,
            safety=self.safety.status(),
        )


__all__ = [
    "CONTROLLER_NAMES",
    "PARAMS",
    "WIND_ESTIMATOR_NAMES",
    "AutopilotCore",
    "CommandResult",
    "Event",
    "MissionItemReached",
    "ModeChanged",
    "OffboardTarget",
    "StatusText",
    "VehicleStatus",
]
