"""The commander: the mode machine, the one place that decides the mode (pure, time passed in; issue 8).

:class:`Commander` holds the flight mode and the arming and flying state. It

- applies every command record of :mod:`autopilot.flight.commands` (:meth:`Commander.apply`, one handler per
  record type, the handlers are this module's functions): each checks its preconditions and answers with a
  :class:`~autopilot.flight.modes.CommandResult` (MAVLINK_REQUIREMENTS.md section 3: duplicates ACCEPTED and
  idempotent, valid-but-not-now DENIED, may-pass-soon TEMPORARILY_REJECTED);
- steps the mode machine once per frame (:meth:`Commander.step`): the land detector's touchdown, auto-disarm
  (COM_DISARM_LAND, COM_DISARM_PRFLT), takeoff complete, and the mission bridge in MISSION mode;
- runs the failsafes once per frame after the mode machine (:meth:`Commander.run_safety`): the safety stage
  (:mod:`autopilot.flight.safety`: the geofence check and the failsafe state machine of
  :mod:`autopilot.flight.failsafe`, PX4 semantics: GCS link, battery, geofence, position loss, stalled simulator
  link, offboard loss) decides; what it decides goes through one hook, :meth:`Commander.failsafe_action`, which
  issues the action as a record with source :attr:`~autopilot.flight.commands.CommandSource.FAILSAFE` (RTL falls
  back to Land, anything refused to Hold). A mode command from anyone else through :meth:`Commander.apply` is
  the user's takeover. Arming is refused outside an enabled geofence or with the battery critical, a mission
  leaving the fence is refused at start (the item named), RTL goes to the nearest of home and the rally
  points (RTL_TYPE), and DO_FENCE_ENABLE is the :class:`~autopilot.flight.commands.EnableGeofence` record.

Its config (:class:`CommanderConfig`) is pushed by the core when the parameters change (the safety stage's by
:meth:`autopilot.flight.safety.SafetyStage.configure`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from autopilot.control import make_controller
from autopilot.flight.commands import (
    Arm,
    ChangeSpeed,
    Command,
    CommandSource,
    Disarm,
    EnableGeofence,
    Hold,
    InjectFailure,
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
from autopilot.flight.estimation_stage import EstimationStage
from autopilot.flight.events import EventLog, ModeChanged
from autopilot.flight.failsafe import FailsafeAction
from autopilot.flight.land_detector import LandDetector
from autopilot.flight.mission_bridge import MissionBridge
from autopilot.flight.modes import CommandReason, CommandResult, FlightMode, MavLandedState, MavSeverity, MissionState
from autopilot.flight.preflight import Preflight
from autopilot.flight.safety import SafetyInputs, SafetyStage
from autopilot.guidance.planner import Guidance, Phase
from autopilot.guidance.trajectory import TrajectoryError
from autopilot.hil.sensor_adapter import TruthState
from autopilot.model.frames import geodetic_from_ned, ned_from_geodetic
from autopilot.model.params import ParamStore
from autopilot.model.types import ZERO3, Vec3, VehicleState
from autopilot.model.vehicle import Airframe

_FAILSAFE = CommandSource.FAILSAFE
_USER_MODE_COMMANDS = (Takeoff, Land, ReturnToLaunch, Hold, SetMode, StartMission, Reposition)
"""Commands that choose a mode: from anyone but a failsafe, a takeover of a failsafe's Hold, RTL or Land."""
_FAILSAFE_RECORDS: dict[FailsafeAction, Command] = {FailsafeAction.HOLD: Hold(_FAILSAFE),
                                                    FailsafeAction.RTL: ReturnToLaunch(_FAILSAFE),
                                                    FailsafeAction.LAND: Land(_FAILSAFE)}
_RESUMES: dict[FlightMode, Command] = {FlightMode.MISSION: StartMission(None, _FAILSAFE),
                                       FlightMode.RTL: ReturnToLaunch(_FAILSAFE), FlightMode.LAND: Land(_FAILSAFE)}
"""The user's mode resumed when the failsafe ends (a Hold of the failsafe is left for it)."""
# Enum members used on every frame, as module globals (a class attribute lookup on an Enum costs ~0.1 us).
_ON_GROUND = MavLandedState.ON_GROUND
_MODE_MISSION = FlightMode.MISSION
_MODE_TAKEOFF = FlightMode.TAKEOFF
_DESCEND = Phase.DESCEND


@dataclass(frozen=True, slots=True)
class CommanderConfig:
    """The commander's parameters, decoded once per parameter change."""

    disarm_land_s: float
    """COM_DISARM_LAND: auto-disarm this long after touchdown (< 0: never)."""
    disarm_preflight_s: float
    """COM_DISARM_PRFLT: auto-disarm when armed this long without a takeoff (< 0: never)."""

    @classmethod
    def from_params(cls, p: ParamStore) -> CommanderConfig:
        return cls(p.get("COM_DISARM_LAND"), p.get("COM_DISARM_PRFLT"))


@dataclass(frozen=True, slots=True)
class CommanderStages:
    """The stages the commander drives (built by the core, shared with it)."""

    pre: Preflight
    land: LandDetector
    chain: ControlChain
    guidance: Guidance
    bridge: MissionBridge
    events: EventLog
    estimation: EstimationStage
    safety: SafetyStage


class Commander:
    """The mode machine (see the module docstring). The core sets ``state``, ``truth`` and ``now_s`` per frame."""

    def __init__(self, airframe: Airframe, params: ParamStore, config: CommanderConfig, stages: CommanderStages,
                 controller_name: str) -> None:
        self.airframe = airframe
        self.params = params
        self.config = config
        self.pre, self.land, self.chain = stages.pre, stages.land, stages.chain
        self.guidance, self.bridge, self.events = stages.guidance, stages.bridge, stages.events
        self.estimation = stages.estimation
        self.safety = stages.safety
        self.controller_name = controller_name
        self._mode = FlightMode.READY
        self.reset()

    def reset(self) -> None:
        """Flight state re-initialised (disarmed; the mode is left to the caller)."""
        self.now_s = 0.0
        self.state: VehicleState | None = None
        self.truth: TruthState | None = None
        """The last frame's ground truth (its geodetic position is converted only when asked for)."""
        self.armed = False
        self.flying = False
        self.has_flown = False
        self.ground_since_s = 0.0
        self.takeoff_target_down_m: float | None = None
        self.pending_takeoff_alt_m: float | None = None
        """A takeoff commanded while disarmed (TAKEOFF mode on the ground): flown when armed (PX4's way)."""
        self.offboard_target: OffboardTarget | None = None

    def configure(self, config: CommanderConfig) -> None:
        self.config = config

    @property
    def mode(self) -> FlightMode:
        return self._mode

    def set_mode(self, mode: FlightMode) -> None:
        """The one place the mode changes (a ModeChanged event); leaving a running mission pauses it."""
        if mode is self._mode:
            return
        if self._mode is FlightMode.MISSION:
            self.bridge.pause_if_active()
        self.pending_takeoff_alt_m = None
        self._mode = mode
        self.bridge.replan()
        self.events.emit(ModeChanged(mode))

    # ---- queries --------------------------------------------------------------------------------
    def on_ground(self) -> bool:
        return self.land.landed is _ON_GROUND

    def arming_check(self) -> CommandReason:
        """Why arming would be refused now (NONE: it would pass): the pre-flight checks, then the safety stage's
        (outside an enabled geofence, battery critical); the estimator's own checks before them."""
        reason = self.pre.arming_check(self.state is not None, self.on_ground())
        if reason is not CommandReason.NONE or self.state is None or self.pre.home_ned is None:
            return reason
        if self.estimation.preflight_failure() is not None:
            return CommandReason.ESTIMATOR_NOT_READY
        return self.safety.arming_refusal(self.pre.home, self.pos_rel_home())

    def pos_rel_home(self) -> Vec3:
        """The position relative to home (NED, m; zeros before home is set)."""
        h, st = self.pre.home_ned, self.state
        if h is None or st is None:
            return ZERO3
        p = st.pos_ned_m
        return (p[0] - h[0], p[1] - h[1], p[2] - h[2])

    def rtl_target_ned(self) -> Vec3:
        """Where RTL lands: the nearest of home and the rally points (RTL_TYPE), at home's ground height."""
        home, home_ned, origin = self.pre.home, self.pre.home_ned, self.pre.origin
        assert home is not None and home_ned is not None and origin is not None
        if self.state is None:
            return home_ned
        lat, lon, _ = self.estimation.geodetic(self.state, origin, self.truth)
        dest = self.safety.rtl_target(home, lat, lon)
        if dest is home:
            return home_ned
        n, e, _ = ned_from_geodetic(origin, dest.lat_deg, dest.lon_deg, home.alt_m)
        return (n, e, home_ned[2])

    def no_frame(self) -> CommandResult | None:
        if self.state is None:
            return CommandResult.rejected(CommandReason.NO_FRAME, "no simulator data yet")
        return None

    def set_home_here(self) -> None:
        self.pre.set_home(*self.estimation.geodetic(self.state, self.pre.origin, self.truth))

    # ---- commands -------------------------------------------------------------------------------
    def apply(self, command: Command, t_s: float | None = None) -> CommandResult:
        """Apply one command record at simulated time ``t_s`` (None: the last frame's time)."""
        handler = _HANDLERS.get(type(command))
        if handler is None:
            return CommandResult.unsupported(CommandReason.UNSUPPORTED_COMMAND, f"command {command!r} not supported")
        result = handler(self, command, self.now_s if t_s is None else t_s)
        if result.accepted and isinstance(command, _USER_MODE_COMMANDS) and command.source is not _FAILSAFE:
            self.safety.user_mode(self._mode)
        return result

    def plan(self, what: str, plan: Callable[[], None]) -> CommandResult:
        """Run a guidance plan; a generator refusing its input (TrajectoryError) is reported, and the vehicle holds."""
        try:
            plan()
        except TrajectoryError as exc:
            self.events.text(MavSeverity.ERROR, f"{what}: cannot plan ({exc}): holding")
            if self.state is not None and self.flying:
                self.guidance.plan_hold(self.now_s, self.state)
                self.set_mode(FlightMode.HOLD)
            return CommandResult.failed(CommandReason.PLAN_FAILED, f"{what}: cannot plan: {exc}")
        return CommandResult.ok()

    # ---- the mode machine, per frame ------------------------------------------------------------
    def step(self, t: float, state: VehicleState) -> None:
        """Touchdown, auto-disarm, takeoff complete, the mission (in this order)."""
        self._update_landed(t, state)
        if self.armed:
            if not self.flying:
                self._auto_disarm(t)
            if self.armed:
                self._run_mode(t, state)

    def start_flying(self) -> None:
        """Hand the motors to the controller (a takeoff from the ground, or a plan in the air)."""
        if self.flying:
            return
        self.flying = True
        self.has_flown = True
        self.chain.restart()
        self.land.start_flying(None if self.state is None else self.state.pos_ned_m[2])

    def note_climb_target(self, down_m: float | None) -> None:
        """The height the current takeoff climbs to (landed state TAKEOFF until most of it is done)."""
        self.land.note_climb_target(down_m)

    def _update_landed(self, t: float, state: VehicleState) -> None:
        flying = self.flying and self.armed
        descending = flying and self.guidance.phase(t) is _DESCEND
        sp = self.guidance.last_setpoint if flying else None
        if self.land.update(t, state, self.armed, self.flying, descending,
                            None if sp is None else sp.pos_ned_m[2], self.chain.applied.thrust_n):
            self.flying = False
            self.land.touched_down()
            self.ground_since_s = t
            self.guidance.clear()
            self.chain.controller.reset()
            self.events.text(MavSeverity.INFO, "Landed")

    def _auto_disarm(self, t: float) -> None:
        if not self.armed or self.flying or not self.on_ground():
            return
        limit = self.config.disarm_land_s if self.has_flown else self.config.disarm_preflight_s
        if limit >= 0.0 and t - self.ground_since_s >= limit:
            self.disarm("Disarmed: landed" if self.has_flown else "Disarmed: no takeoff after arming")

    def disarm(self, text: str) -> None:
        self.armed = False
        self.flying = False
        self.land.disarmed()
        self.guidance.clear()
        self.chain.controller.reset()
        self.takeoff_target_down_m = None
        self.bridge.pause_if_active()
        self.set_mode(FlightMode.READY)
        self.events.text(MavSeverity.INFO, text)

    def _run_mode(self, t: float, state: VehicleState) -> None:
        mode = self._mode
        if mode is _MODE_MISSION:
            self.bridge.step(t, state, self.on_ground(), self)
        elif mode is _MODE_TAKEOFF and self.takeoff_target_down_m is not None:
            done = self.guidance.finished(t) and abs(state.pos_ned_m[2] - self.takeoff_target_down_m) \
                <= self.bridge.sequencer.config.alt_radius_m
            if done:
                self.takeoff_target_down_m = None
                self.set_mode(FlightMode.HOLD)  # keeps the plan: it ends in a hold at the top
                self.events.text(MavSeverity.INFO, "Takeoff complete")

    # ---- failsafes (the safety stage decides; its actions are records with source FAILSAFE) ------------
    def run_safety(self, battery_remaining: float, pos_horiz_valid: bool, pos_horiz_accuracy_m: float) -> None:
        """The failsafes at the last frame's time (every frame after :meth:`step`, and while the simulator link
        is stalled): the fence check and the failsafe machine; its texts, its action, or the user's mode resumed."""
        state = self.state
        if state is None:
            return
        out = self.safety.step(self.now_s, SafetyInputs(
            self.armed, self.flying, self._mode, self.pre.home, self.pos_rel_home(), state.vel_ned_m_s,
            battery_remaining, pos_horiz_valid, pos_horiz_accuracy_m, self.offboard_target is None))
        for ev in out.events:
            self.events.text(ev.severity, ev.text)
        if out.command is not None:
            self.failsafe_action(out.command)
        elif out.resume_user_mode and self.armed and self.flying:
            resume = _RESUMES.get(self.safety.resume_mode)
            if resume is not None:
                self.apply(resume)

    def failsafe_action(self, action: FailsafeAction) -> None:
        """The hook every failsafe decision goes through: ``action`` issued with source FAILSAFE; RTL falls back
        to Land, anything refused to Hold."""
        if action is FailsafeAction.DISARM:
            self.apply(Disarm(True, _FAILSAFE))
            return
        record = _FAILSAFE_RECORDS.get(action)
        if record is None:
            return
        result = self.apply(record)
        if not result.accepted and action is FailsafeAction.RTL:
            result = self.apply(Land(_FAILSAFE))
        if not result.accepted:
            self.apply(Hold(_FAILSAFE))

    def offboard_link_lost(self) -> None:
        """The shell saw the setpoint stream stop (COM_OF_LOSS_T, wall clock): the stream is not live any more.
        Flying, the failsafe (COM_OBL_ACT) is the safety stage's (the core runs it at once); on the ground
        OFFBOARD is left (HOLD armed, READY disarmed)."""
        self.offboard_target = None
        if self._mode is FlightMode.OFFBOARD and not (self.armed and self.flying):
            self.set_mode(FlightMode.HOLD if self.armed else FlightMode.READY)


# ---- the command handlers (one per record type; applied at the last frame's simulated time) -------------------

def _arm(c: Commander, cmd: Arm, t_s: float) -> CommandResult:
    if c.armed:
        return CommandResult.ok(CommandReason.ALREADY_ARMED)
    if (r := c.no_frame()) is not None:
        return r
    reason = c.arming_check()
    if reason is CommandReason.NOT_LANDED:
        return CommandResult.denied(reason, "arming denied: not landed")
    if reason is CommandReason.ESTIMATOR_NOT_READY:
        return CommandResult.denied(reason, f"Arming denied: {c.estimation.preflight_failure()}")
    if reason is not CommandReason.NONE:
        return CommandResult.rejected(reason, f"arming refused: {reason.value}")
    c.armed = True
    c.flying = False
    c.has_flown = False
    c.ground_since_s = t_s
    c.set_home_here()
    c.guidance.clear()
    c.chain.controller.reset()
    c.events.text(MavSeverity.INFO, "Armed")
    pending = c.pending_takeoff_alt_m
    if c.mode is FlightMode.MISSION:
        c.bridge.start(None)
    elif c.mode is FlightMode.TAKEOFF and pending is not None:  # NAV_TAKEOFF, then ARM: it climbs
        c.pending_takeoff_alt_m = None
        if not _takeoff(c, Takeoff(pending, cmd.source), t_s).accepted:
            c.set_mode(FlightMode.READY)
    elif c.mode is not FlightMode.READY:
        c.set_mode(FlightMode.READY)
    return CommandResult.ok()


def _disarm(c: Commander, cmd: Disarm, t_s: float) -> CommandResult:
    if not c.armed:
        return CommandResult.ok(CommandReason.ALREADY_DISARMED)
    if c.flying and not c.on_ground() and not cmd.force:
        return CommandResult.denied(CommandReason.IN_AIR, "disarm denied: in the air (use force)")
    c.disarm("Disarmed" if not cmd.force else "Disarmed by force")
    return CommandResult.ok()


def _takeoff(c: Commander, cmd: Takeoff, t_s: float) -> CommandResult:
    """An absolute target, so a repeated command does not stack; in the air it changes the altitude here.
    Disarmed on the ground (PX4, and how QGroundControl takes off: NAV_TAKEOFF, then ARM): TAKEOFF mode with the
    altitude kept; arming then takes off."""
    if (r := c.no_frame()) is not None:
        return r
    alt_rel_m = cmd.alt_rel_m
    alt = c.params.get("MIS_TAKEOFF_ALT") if alt_rel_m is None or math.isnan(alt_rel_m) else alt_rel_m
    if not (math.isfinite(alt) and 0.0 < alt <= c.params.spec("MIS_TAKEOFF_ALT").max):
        return CommandResult.denied(CommandReason.INVALID_ARGUMENT,
                                    f"takeoff denied: altitude {alt_rel_m!r} m must be in (0, "
                                    f"{c.params.spec('MIS_TAKEOFF_ALT').max}]")
    if not c.armed:
        if not c.on_ground():
            return CommandResult.denied(CommandReason.NOT_LANDED, "takeoff denied: disarmed and not landed")
        c.set_mode(FlightMode.TAKEOFF)
        c.pending_takeoff_alt_m = alt
        return CommandResult.ok(CommandReason.TAKEOFF_STARTS_WHEN_ARMED, f"takeoff to {alt:.1f} m when armed")
    assert c.pre.home_ned is not None and c.state is not None
    down = c.pre.home_ned[2] - alt
    if c.mode is FlightMode.TAKEOFF and c.takeoff_target_down_m is not None \
            and abs(c.takeoff_target_down_m - down) < 0.05:
        return CommandResult.ok(CommandReason.ALREADY_TAKING_OFF)
    c.set_mode(FlightMode.TAKEOFF)
    c.start_flying()
    c.note_climb_target(down)
    c.takeoff_target_down_m = down
    state = c.state
    result = c.plan("takeoff", lambda: c.guidance.plan_climb(t_s, state, down))
    if result.accepted:
        c.events.text(MavSeverity.INFO, f"Taking off to {alt:.1f} m")
    return result


def _land(c: Commander, cmd: Land, t_s: float) -> CommandResult:
    """Descend and land here (brakes first); on the ground: accepted, nothing to do."""
    if (r := c.no_frame()) is not None:
        return r
    if not c.armed or not c.flying:
        return CommandResult.ok(CommandReason.ALREADY_LANDED)
    if c.mode is FlightMode.LAND:
        return CommandResult.ok(CommandReason.ALREADY_LANDING)
    assert c.state is not None and c.pre.home_ned is not None
    c.set_mode(FlightMode.LAND)
    state, ground = c.state, c.pre.home_ned[2]
    result = c.plan("land", lambda: c.guidance.plan_land(t_s, state, ground))
    if result.accepted:
        c.events.text(MavSeverity.INFO, "Landing")
    return result


def _rtl(c: Commander, cmd: ReturnToLaunch, t_s: float) -> CommandResult:
    """Climb to RTL_RETURN_ALT (if lower), fly home, land. DENIED on the ground."""
    if (r := c.no_frame()) is not None:
        return r
    if not c.armed or not c.flying:
        return CommandResult.denied(CommandReason.ON_GROUND, "RTL denied: on the ground")
    if c.mode is FlightMode.RTL:
        return CommandResult.ok(CommandReason.ALREADY_RETURNING)
    assert c.state is not None and c.pre.home_ned is not None
    c.set_mode(FlightMode.RTL)
    state, home, radius = c.state, c.rtl_target_ned(), c.bridge.sequencer.config.acc_radius_m
    result = c.plan("RTL", lambda: c.guidance.plan_rtl(t_s, state, home, radius))
    if result.accepted:
        c.events.text(MavSeverity.INFO, "Returning to launch")
    return result


def _hold(c: Commander, cmd: Hold, t_s: float) -> CommandResult:
    """Hold the current position (brake smoothly); on the ground (armed or not, as PX4): HOLD mode, staying
    landed."""
    if (r := c.no_frame()) is not None:
        return r
    if not c.armed and not c.on_ground():
        return CommandResult.denied(CommandReason.NOT_ARMED, "hold denied: disarmed in the air")
    moving = c.flying and c.guidance.plan_name != "hold" and not c.guidance.finished(t_s)
    if c.mode is FlightMode.HOLD and not moving:  # a go-to (DO_REPOSITION) flies in HOLD: it stops here
        return CommandResult.ok(CommandReason.ALREADY_HOLDING)
    assert c.state is not None
    c.set_mode(FlightMode.HOLD)
    c.takeoff_target_down_m = None
    if c.flying:
        c.guidance.plan_hold(t_s, c.state)
    return CommandResult.ok()


def _set_mode(c: Commander, cmd: SetMode, t_s: float) -> CommandResult:
    """Switch mode (DO_SET_MODE); each mode has the rules of its command."""
    mode, src = cmd.mode, cmd.source
    if mode is FlightMode.READY:
        if c.armed and c.flying:
            return CommandResult.denied(CommandReason.IN_AIR, "READY denied: in the air")
        c.set_mode(FlightMode.READY)
        return CommandResult.ok()
    if mode is FlightMode.TAKEOFF:
        if c.mode is FlightMode.TAKEOFF:
            return CommandResult.ok(CommandReason.ALREADY_TAKING_OFF)
        return _takeoff(c, Takeoff(None, src), t_s)
    if mode is FlightMode.HOLD:
        return _hold(c, Hold(src), t_s)
    if mode is FlightMode.MISSION:
        return _start_mission(c, StartMission(None, src), t_s)
    if mode is FlightMode.RTL:
        return _rtl(c, ReturnToLaunch(src), t_s)
    if mode is FlightMode.LAND:
        if not c.armed or not c.flying:
            return CommandResult.denied(CommandReason.ON_GROUND, "LAND denied: on the ground")
        return _land(c, Land(src), t_s)
    return _start_offboard(c, t_s)


def _start_mission(c: Commander, cmd: StartMission, t_s: float) -> CommandResult:
    """Fly the mission (MISSION_START / mode MISSION): from ``first_seq`` if given, else resume where it was
    (from item 0 after COMPLETE). Disarmed: MISSION mode is set and the mission starts on arming."""
    seq, first_seq = c.bridge.sequencer, cmd.first_seq
    if seq.total == 0:
        return CommandResult.denied(CommandReason.NO_MISSION, "mission denied: no mission")
    if first_seq is not None and not 0 <= first_seq < seq.total:
        return CommandResult.denied(CommandReason.NO_SUCH_ITEM,
                                    f"mission denied: item {first_seq} not in 0..{seq.total - 1}")
    if c.mode is FlightMode.MISSION and seq.state is MissionState.ACTIVE and first_seq is None:
        return CommandResult.ok(CommandReason.MISSION_ALREADY_RUNNING)
    why = c.safety.mission_refusal(c.pre.home or c.pre.origin, seq.items)
    if why is not None:
        return CommandResult.denied(CommandReason.MISSION_LEAVES_GEOFENCE, f"mission denied: {why}")
    if not c.armed:
        if first_seq is not None:
            seq.set_current(first_seq)
        c.set_mode(FlightMode.MISSION)
        return CommandResult.ok(CommandReason.MISSION_STARTS_WHEN_ARMED)
    c.set_mode(FlightMode.MISSION)
    c.bridge.start(first_seq)
    c.events.text(MavSeverity.INFO, f"Mission started at item {seq.current_seq}")
    return CommandResult.ok()


def _reposition(c: Commander, cmd: Reposition, t_s: float) -> CommandResult:
    """Fly to a point (DO_REPOSITION), then hold there (HOLD mode). NaN lat/lon: here; None/NaN alt: keep it."""
    if (r := c.no_frame()) is not None:
        return r
    if not c.armed or not c.flying:
        return CommandResult.denied(CommandReason.ON_GROUND, "reposition denied: on the ground (take off first)")
    assert c.state is not None and c.pre.origin is not None
    lat_deg, lon_deg, alt_amsl_m = cmd.lat_deg, cmd.lon_deg, cmd.alt_amsl_m
    here_lat, here_lon, here_alt = geodetic_from_ned(c.pre.origin, c.state.pos_ned_m)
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
    target = ned_from_geodetic(c.pre.origin, lat, lon, alt)
    c.set_mode(FlightMode.HOLD)
    c.takeoff_target_down_m = None
    state = c.state
    return c.plan("reposition", lambda: c.guidance.plan_leg(t_s, state, [target], name="reposition"))


def _set_offboard_target(c: Commander, cmd: SetOffboardTarget, t_s: float) -> CommandResult:
    """A new offboard setpoint (also marks the stream live, which OFFBOARD mode needs)."""
    target = cmd.target
    for name, vec in (("pos_ned_m", target.pos_ned_m), ("vel_ned_m_s", target.vel_ned_m_s)):
        if vec is not None and not all(math.isfinite(x) for x in vec):
            return CommandResult.denied(CommandReason.INVALID_ARGUMENT,
                                        f"offboard target {name} = {vec!r} is not finite")
    for name, val in (("yaw_rad", target.yaw_rad), ("yaw_rate_rad_s", target.yaw_rate_rad_s)):
        if val is not None and not math.isfinite(val):
            return CommandResult.denied(CommandReason.INVALID_ARGUMENT,
                                        f"offboard target {name} = {val!r} is not finite")
    c.offboard_target = target
    if c.mode is FlightMode.OFFBOARD:
        c.guidance.set_offboard_target(target.pos_ned_m, target.vel_ned_m_s, target.yaw_rad, target.yaw_rate_rad_s)
    return CommandResult.ok()


def _start_offboard(c: Commander, t_s: float) -> CommandResult:
    if (r := c.no_frame()) is not None:
        return r
    if not c.armed:
        return CommandResult.denied(CommandReason.NOT_ARMED, "OFFBOARD denied: not armed")
    target = c.offboard_target
    if target is None:
        return CommandResult.rejected(CommandReason.NO_OFFBOARD_STREAM,
                                      "OFFBOARD refused: no offboard setpoint stream")
    if c.mode is FlightMode.OFFBOARD:
        return CommandResult.ok(CommandReason.ALREADY_OFFBOARD)
    assert c.state is not None
    c.set_mode(FlightMode.OFFBOARD)
    c.takeoff_target_down_m = None
    c.start_flying()
    c.note_climb_target(None)
    c.guidance.start_offboard(c.state)
    c.guidance.set_offboard_target(target.pos_ned_m, target.vel_ned_m_s, target.yaw_rad, target.yaw_rate_rad_s)
    return CommandResult.ok()


def _set_current_item(c: Commander, cmd: SetCurrentItem, t_s: float) -> CommandResult:
    """MISSION_SET_CURRENT: fly to ``seq`` next (at once when the mission is running)."""
    if not c.bridge.set_current(cmd.seq):
        return CommandResult.denied(CommandReason.NO_SUCH_ITEM,
                                    f"no mission item {cmd.seq} (mission has {c.bridge.sequencer.total})")
    return CommandResult.ok()


def _change_speed(c: Commander, cmd: ChangeSpeed, t_s: float) -> CommandResult:
    """MAV_CMD_DO_CHANGE_SPEED (COMMAND_LONG/INT and the mission item alike): the ``kind`` speed; any value
    <= 0 (-1) or NaN leaves it unchanged. Clipped to the parameter maxima. A command (not the mission's own
    item) re-plans the current mission leg at the new speed."""
    speed_m_s, kind = cmd.speed_m_s, cmd.kind
    if not math.isfinite(speed_m_s) or speed_m_s <= 0.0:
        return CommandResult.ok(CommandReason.SPEED_UNCHANGED)
    try:
        now = c.guidance.set_speed(kind, speed_m_s)
    except ValueError as exc:
        return CommandResult.denied(CommandReason.INVALID_ARGUMENT, str(exc))
    if c.mode is FlightMode.MISSION and cmd.source is not CommandSource.MISSION:
        c.bridge.restart_target()
    return CommandResult.ok(text=f"{kind.value} speed {now:.2f} m/s")


def _set_controller(c: Commander, cmd: SetController, t_s: float) -> CommandResult:
    """Select the controller by name (disarmed only)."""
    if c.armed:
        return CommandResult.denied(CommandReason.ARMED, "controller change denied: disarm first")
    try:
        controller = make_controller(cmd.name, c.params, c.airframe)
    except ValueError as exc:
        return CommandResult.denied(CommandReason.INVALID_ARGUMENT, str(exc))
    c.chain.set_controller(controller)
    c.controller_name = cmd.name
    return CommandResult.ok()


def _set_param(c: Commander, cmd: SetParam, t_s: float) -> CommandResult:
    try:
        c.params.set(cmd.name, cmd.value)
    except ValueError as exc:
        return CommandResult.denied(CommandReason.INVALID_ARGUMENT, str(exc))
    return CommandResult.ok()


def _inject_failure(c: Commander, cmd: InjectFailure, t_s: float) -> CommandResult:
    return c.estimation.inject(cmd, c.params, c.events)


def _enable_geofence(c: Commander, cmd: EnableGeofence, t_s: float) -> CommandResult:
    """MAV_CMD_DO_FENCE_ENABLE: with the fence disabled no breach is reported or acted on."""
    c.safety.geofence.enable(cmd.enabled)
    c.events.text(MavSeverity.INFO, "Geofence enabled" if cmd.enabled else "Geofence disabled")
    return CommandResult.ok()


_HANDLERS: dict[type, Callable[[Commander, Any, float], CommandResult]] = {
    Arm: _arm, Disarm: _disarm, Takeoff: _takeoff, Land: _land, ReturnToLaunch: _rtl, Hold: _hold,
    SetMode: _set_mode, StartMission: _start_mission, SetCurrentItem: _set_current_item,
    ChangeSpeed: _change_speed, Reposition: _reposition, SetOffboardTarget: _set_offboard_target,
    SetController: _set_controller, SetParam: _set_param, InjectFailure: _inject_failure,
    EnableGeofence: _enable_geofence,
}

__all__ = ["Commander", "CommanderConfig", "CommanderStages"]
