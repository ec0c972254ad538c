"""The flight core: the whole flight stack stepped once per simulator frame (pure; issue 4, "Flight").

:class:`AutopilotCore` is what the autopilot process (``autopilot.shell``) and the in-process runner
(``sitl.runner``) drive. It is pure: no sockets, clocks or threads; its time is the last frame's
``time_usec`` (integer microseconds, converted to seconds once per step). It is a thin composition: it owns
the stages, pushes their typed configs and steps them; it decides nothing itself. Every command is a record of
:mod:`autopilot.flight.commands` applied by :meth:`AutopilotCore.apply` (at the last frame's simulated time),
which is the commander's (:class:`autopilot.flight.commander.Commander`, the mode machine and the one place
that decides the mode), and answered with a :class:`~autopilot.flight.modes.CommandResult` (MAV_RESULT, enum
reason, text); the methods ``arm()``, ``takeoff()``, ... build the record and call it.

Per frame, :meth:`AutopilotCore.step` runs, in this order:
  1. reset detection (time going backwards or ``FIELDS_RESET``): flight state re-initialised (disarmed, READY,
     every stage reset), mission and parameters kept, a StatusText event. Every frame stepped is a new one: a
     repeated frame (same ``time_usec``) is answered by the lockstep protocol
     (:class:`autopilot.hil.lockstep.AutopilotSide`, used by the sim link and the runner) with the previous
     reply's bytes, and never reaches the core;
  2. the sensor adapter (:func:`autopilot.hil.sensor_adapter.sensor_frame_from_sim`: wire units -> SI), then the
     estimator chosen by EST_SOURCE (:mod:`autopilot.estimation.base`), NED around the origin;
  3. when ``ParamStore.version`` changed: typed configs pushed to the stages (guidance limits, sequencer, commander,
     land detector, battery), enum parameters decoded (EST_SOURCE, WE_TYPE, link-loss actions);
  4. pre-flight (:mod:`autopilot.flight.preflight`: GPS freshness, home);
  5. the commander (:meth:`~autopilot.flight.commander.Commander.step`): the land detector
     (:mod:`autopilot.flight.land_detector`) and touchdown, auto-disarm, takeoff complete, and in MISSION mode
     the mission bridge (:mod:`autopilot.flight.mission_bridge`: the sequencer says what to fly, guidance is
     given each new target once, DO items come back as command records through ``apply``);
     then the failsafes (:meth:`~autopilot.flight.commander.Commander.run_safety`: the safety stage,
     :mod:`autopilot.flight.safety`, with the battery's charge and the estimator's status; its actions come back
     as Hold/RTL/Land/Disarm records with source FAILSAFE through ``apply``);
  6. guidance (:mod:`autopilot.guidance.planner`), its trajectory sampled at the current time;
  7. the control chain (:class:`autopilot.flight.control_chain.ControlChain`: wind estimator, controller, mixer,
     saturation fed back), shared with the trajectory follower; idle motors armed on the ground, off disarmed;
  8. the battery (:mod:`autopilot.flight.battery`), integrated over the thrusts;
  9. the reply: ``HIL_ACTUATOR_CONTROLS`` with the motor commands in ``controls[0..3]`` when armed
     (all zero when disarmed), ``mode`` = 1 (custom mode enabled) | 128 when armed, ``flags`` = 1 (lockstep).

The failsafes are the commander's: the shell gives the safety stage (``AutopilotCore.safety``) its wall-clock
link times, calls :meth:`AutopilotCore.offboard_link_lost` when the setpoint stream stops and
:meth:`AutopilotCore.poll_safety` while the simulator link is stalled.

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
from collections.abc import Sequence
from dataclasses import dataclass

from autopilot.control import CONTROLLER_NAMES, WIND_ESTIMATOR_NAMES, make_controller, make_wind_estimator
from autopilot.estimation.base import TRUTH_FLAGS, EstimatorStatus, origin_of
from autopilot.flight.battery import BatteryConfig, BatteryModel
from autopilot.flight.commander import Commander, CommanderConfig, CommanderStages
from autopilot.flight.commands import (
    Arm,
    ChangeSpeed,
    Command,
    Disarm,
    Hold,
    Land,
    OffboardTarget,
    Reposition,
    ReturnToLaunch,
    SetController,
    SetCurrentItem,
    SetMode,
    SetOffboardTarget,
    StartMission,
    Takeoff,
)
from autopilot.flight.control_chain import ControlChain
from autopilot.flight.estimation_stage import EstimationStage
from autopilot.flight.events import Event, EventLog, ModeChanged, StatusText
from autopilot.flight.land_detector import LandDetector, LandDetectorConfig
from autopilot.flight.mission_bridge import MissionBridge
from autopilot.flight.modes import CommandReason, CommandResult, FlightMode, MavLandedState, MavSeverity, MissionState
from autopilot.flight.preflight import Preflight
from autopilot.flight.safety import SafetyStage, SafetyStatus
from autopilot.guidance.planner import Guidance, GuidanceLimits
from autopilot.hil.records import (
    FLAG_LOCKSTEP,
    MODE_FLAG_CUSTOM_MODE_ENABLED,
    MODE_FLAG_SAFETY_ARMED,
    HilActuatorControls,
    SimFrame,
)
from autopilot.mission.items import MissionItem
from autopilot.mission.sequencer import MissionItemReached, SequencerConfig
from autopilot.model.frames import GeoPoint, Quat, Vec3, euler_from_quat
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import ZERO3, SpeedKind, TrajectoryPoint, VehicleState
from autopilot.model.vehicle import Airframe

# ---- records the shell consumes ----------------------------------------------------------------

_TRUTH_VALID = EstimatorStatus(True, True, True, True, False, 0.0, 0.0, 0.0, flags=TRUTH_FLAGS)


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
    estimator: EstimatorStatus = _TRUTH_VALID
    """The estimator's health (ESTIMATOR_STATUS, EKF_STATUS_REPORT, SYS_STATUS bits)."""
    ekf_in_use: bool = False
    """EST_SOURCE = 1: the vehicle flies on the EKF (else on the truth)."""
    ekf_initialised: bool = False
    odometry_covariance: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    """ODOMETRY's pose and velocity covariances (21 each) from the EKF; None on the truth."""
    estimator_resets: int = 0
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
        self._pre = Preflight()
        self._land = LandDetector(LandDetectorConfig.from_params(params))
        self._chain = ControlChain(airframe, params, make_controller(controller, params, airframe))
        self._est = EstimationStage()
        self._guidance = Guidance(GuidanceLimits.from_params(params))
        self._events = EventLog()
        self._bridge = MissionBridge(SequencerConfig.from_params(params), self._guidance, self._pre, self._events)
        self._battery = BatteryModel(BatteryConfig.from_params(params))
        self.safety = SafetyStage(params)
        """The failsafe state machine and the geofence (the shell feeds it the wall-clock link times)."""
        stages = CommanderStages(self._pre, self._land, self._chain, self._guidance, self._bridge, self._events,
                                 self._est, self.safety)
        self._cmd = Commander(airframe, params, CommanderConfig.from_params(params), stages, controller)
        self._wind_type = 0
        self._params_version = -1
        self._init_flight_state()
        self._sync_params()

    # ---- state ----------------------------------------------------------------------------------
    def _init_flight_state(self) -> None:
        self._t_us: int | None = None
        self._motor_commands: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
        self._setpoint: TrajectoryPoint | None = None
        self._pre.reset()
        self._land.reset()
        self._cmd.reset()
        self._bridge.replan()
        self._chain.reset()
        self._guidance.clear()
        self._guidance.reset_speeds()
        self._battery.reset()
        self.safety.reset()

    def _sync_params(self) -> None:
        """Step 3 of the module docstring: typed configs pushed to the stages, enum parameters decoded."""
        p = self.params
        if p.version == self._params_version:
            return
        self._params_version = p.version
        self._guidance.set_limits(GuidanceLimits.from_params(p))
        self._bridge.configure(SequencerConfig.from_params(p))
        self._cmd.configure(CommanderConfig.from_params(p))
        self._land.configure(LandDetectorConfig.from_params(p))
        self._battery.configure(BatteryConfig.from_params(p))
        self.safety.configure(p)
        self._est.configure(p, self._events)
        we = int(round(p.get("WE_TYPE")))
        if we != self._wind_type:
            self._wind_type = we
            self._chain.set_wind_estimator(
                make_wind_estimator(_WE_NAMES[we], p, self.airframe) if we in _WE_NAMES else None)

    def pop_events(self) -> list[Event]:
        """Events since the last call, oldest first."""
        return self._events.pop()

    # ---- the step -------------------------------------------------------------------------------
    def step(self, frame: SimFrame) -> HilActuatorControls:
        """Run the flight stack for one frame; returns the HIL_ACTUATOR_CONTROLS reply (see the module doc)."""
        t_us = frame.time_usec
        reset = self._t_us is not None and (frame.is_reset or t_us < self._t_us)
        if reset:
            self._reset("simulator reset" if frame.is_reset else "simulator time went backwards")
        dt_s = 0.0 if self._t_us is None else (t_us - self._t_us) * 1e-6
        self._t_us = t_us
        cmd = self._cmd
        cmd.now_s = t = t_us * 1e-6
        sensors = self._est.sensors_of(frame, reset)
        pre = self._pre
        if pre.origin is None:
            pre.origin = origin_of(sensors)
        state = self._est.update(sensors, pre.origin)
        cmd.state = state
        cmd.truth = sensors.truth
        if self.params.version != self._params_version:
            self._sync_params()
        pre.update(t_us, sensors.gps)
        if pre.home is None and pre.gps_ok and not cmd.armed:
            cmd.set_home_here()
            self._events.text(MavSeverity.INFO, "Home position set")
        cmd.step(t, state)
        self._run_safety()
        commands = self._control(t, dt_s, state)
        mode = MODE_FLAG_CUSTOM_MODE_ENABLED | (MODE_FLAG_SAFETY_ARMED if cmd.armed else 0)
        return HilActuatorControls(t_us, commands + _UNUSED_CONTROLS, mode, FLAG_LOCKSTEP)

    def _control(self, t: float, dt_s: float, state: VehicleState) -> tuple[float, float, float, float]:
        """Steps 6-8: guidance sampled, the control chain (idle on the ground, off disarmed), the battery."""
        cmd = self._cmd
        commands: tuple[float, float, float, float]
        if cmd.armed and cmd.flying and dt_s > 0.0:
            sp = self._guidance.sample(t, dt_s)
            if sp is None:
                self._guidance.plan_hold(t, state)
                sp = self._guidance.sample(t, dt_s)
            assert sp is not None
            # Adaptation learns the flight dynamics: on the ground the contact force, not the model, balances
            # the thrust, so alpha_hat would drift (the mass estimate grows while the motors spin up).
            out = self._chain.step(state, sp, dt_s, adapt=not cmd.on_ground())
            self._setpoint = sp
            commands = out.commands
            thrusts: tuple[float, ...] = out.thrusts_n
        elif cmd.armed:
            out = self._chain.idle()  # on the ground: motors at idle
            self._setpoint = None
            commands = out.commands
            thrusts = out.thrusts_n
        else:
            self._chain.off()
            self._setpoint = None
            commands = (0.0, 0.0, 0.0, 0.0)
            thrusts = ()
        self._motor_commands = commands = self._est.motors(commands)
        self._battery.integrate(thrusts, dt_s)
        return commands

    def _reset(self, why: str) -> None:
        """Simulator reset: flight state re-initialised (disarmed, READY); mission and parameters kept."""
        self._init_flight_state()
        self._est.reset()
        self._bridge.set_items(self._bridge.items)
        self._cmd.set_mode(FlightMode.READY)
        self._events.text(MavSeverity.WARNING, f"{why}: flight state re-initialised (disarmed)")

    # ---- commands (applied at the last frame's simulated time) ----------------------------------
    def apply(self, command: Command, t_s: float | None = None) -> CommandResult:
        """Apply one command record (:mod:`autopilot.flight.commands`) at simulated time ``t_s`` (None: the last
        frame's time, which is what every caller passes). The one entry for every command source: the commander."""
        return self._cmd.apply(command, t_s)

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

    # ---- failsafes (the commander's; a parameter set since the last frame counts already) ----------
    def _run_safety(self) -> None:
        est = self._est.estimator.status
        self._cmd.run_safety(0.01 * self._battery.estimate.remaining_pct, est.pos_horiz_valid,
                             est.pos_horiz_accuracy_m)

    def poll_safety(self) -> None:
        """Run the failsafes without a new frame (the shell calls this while the simulator link is stalled)."""
        self._sync_params()
        self._run_safety()

    def offboard_link_lost(self) -> None:
        """The shell saw the setpoint stream stop (COM_OF_LOSS_T, wall clock): COM_OBL_ACT acts at once."""
        self._cmd.offboard_link_lost()
        self.poll_safety()

    # ---- mission management ---------------------------------------------------------------------
    @property
    def mission_items(self) -> tuple[MissionItem, ...]:
        """The mission as uploaded (for MISSION_REQUEST_LIST downloads)."""
        return self._bridge.items

    def set_mission(self, items: Sequence[MissionItem]) -> None:
        """Replace the mission (validated items numbered 0..n-1): NOT_STARTED at item 0. Flying it: HOLD."""
        cmd = self._cmd
        flying_mission = cmd.mode is FlightMode.MISSION and cmd.armed and cmd.flying
        self._bridge.set_items(items)
        if flying_mission:
            self.hold()
            self._events.text(MavSeverity.WARNING, "Mission replaced in flight: holding")
        elif cmd.mode is FlightMode.MISSION and cmd.armed and not items:
            cmd.set_mode(FlightMode.READY)

    def clear_mission(self) -> None:
        """MISSION_CLEAR_ALL: no mission; MISSION mode is left (HOLD in the air, READY on the ground)."""
        cmd = self._cmd
        self._bridge.clear()
        if cmd.mode is FlightMode.MISSION:
            if cmd.armed and cmd.flying:
                self.hold()
            else:
                cmd.set_mode(FlightMode.READY)

    # ---- telemetry ------------------------------------------------------------------------------
    @property
    def mode(self) -> FlightMode:
        return self._cmd.mode

    @property
    def armed(self) -> bool:
        return self._cmd.armed

    @property
    def controller_name(self) -> str:
        return self._cmd.controller_name

    @property
    def origin(self) -> GeoPoint | None:
        """The EKF origin: the first frame's position (NED frame of ``pos_ned_m``)."""
        return self._pre.origin

    @property
    def state(self) -> VehicleState | None:
        return self._cmd.state

    def current_setpoint(self) -> TrajectoryPoint | None:
        """The guidance setpoint of the last frame (None on the ground or disarmed); cheaper than status()."""
        return self._setpoint

    def status(self) -> VehicleStatus:
        """A snapshot after the last step (see :class:`VehicleStatus`)."""
        cmd, pre = self._cmd, self._pre
        st = cmd.state
        pos = st.pos_ned_m if st is not None else ZERO3
        q = st.q_ned_frd if st is not None else (1.0, 0.0, 0.0, 0.0)
        lat, lon, alt = self._est.geodetic(st, pre.origin, cmd.truth)
        why = CommandReason.ALREADY_ARMED if cmd.armed else cmd.arming_check()
        reason = "" if why is CommandReason.NONE else why.value
        if why is CommandReason.ESTIMATOR_NOT_READY:
            reason = self._est.preflight_failure() or reason
        bat = self._battery.estimate
        seq = self._bridge.sequencer
        sp = self._setpoint
        return VehicleStatus(
            time_usec=self._t_us or 0, mode=cmd.mode, armed=cmd.armed, landed_state=self._land.landed,
            pos_ned_m=pos, vel_ned_m_s=st.vel_ned_m_s if st is not None else ZERO3, q_ned_frd=q,
            rate_frd_rad_s=st.rate_frd_rad_s if st is not None else ZERO3,
            lat_deg=lat, lon_deg=lon, alt_amsl_m=alt, alt_rel_m=self._alt_rel_m(),
            heading_rad=euler_from_quat(q)[2] % (2.0 * math.pi),
            home=pre.home, home_ned_m=pre.home_ned, gps_ok=pre.gps_ok, gps_fix_type=pre.gps_fix_type,
            gps_satellites=pre.gps_satellites,
            mission_seq=seq.current_seq, mission_total=seq.total, mission_state=seq.state,
            arming_ok=why is CommandReason.NONE, arming_reason=reason,
            battery_voltage_v=bat.voltage_v, battery_remaining_pct=bat.remaining_pct,
            battery_current_a=bat.current_a, motor_commands=self._motor_commands, setpoint=sp,
            tracking_error_m=math.dist(sp.pos_ned_m, pos) if sp is not None else 0.0,
            controller=cmd.controller_name, offboard_stream_live=cmd.offboard_target is not None,
            **self._est.report(),
            safety=self.safety.status(),
        )

    def _alt_rel_m(self) -> float:
        state = self._cmd.state
        if state is None:
            return 0.0
        ref = self._pre.home_ned[2] if self._pre.home_ned is not None else 0.0
        return ref - state.pos_ned_m[2]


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
