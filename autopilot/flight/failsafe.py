"""One failsafe state machine: conditions, their action parameters, and PX4's arbitration (pure, time passed in).

This is PX4's failsafe framework (``src/modules/commander/failsafe/framework.cpp`` and ``failsafe.cpp``) for
the conditions this vehicle has, with time passed in so that unit tests drive :meth:`FailsafeMachine.update`
with synthetic time, as PX4's ``failsafe_test.cpp`` does:

- each condition has an action parameter (``NAV_DLL_ACT``, ``COM_LOW_BAT_ACT``, ``GF_ACTION``,
  ``COM_POS_FS_ACT``, ``COM_SIMLNK_ACT``, ``COM_OBL_ACT``), decoded once per parameter change into
  :class:`FailsafeAction`, ordered by severity (NONE < WARN < HOLD < RTL < LAND < DISARM);
- a condition adds an entry on its rising edge only, so a pilot who takes over is not overridden again
  while the same condition persists; the most severe entry that the user has not taken over wins;
- RTL and LAND are preceded by a Hold of ``COM_FAIL_ACT_T`` seconds. The remaining delay is used up while
  the delayed Hold runs and refills at a quarter of that speed otherwise (PX4 ``updateStartDelay``), so a
  condition that toggles cannot postpone the action for ever, nor make it flap;
- an entry whose condition clears while its action is still delayed is dropped (PX4
  ``removeNonActivatedActions``) and the commander is told it may return to the user's mode; an entry whose
  action was taken stays until the user changes mode or disarms (PX4 ``ClearCondition::OnModeChangeOrDisarm``:
  the vehicle keeps returning after the link comes back, as ArduPilot and PX4 do);
- a mode change by the user cancels HOLD, RTL and LAND entries (PX4 ``getSelectedAction``); DISARM is final;
- on the ground (armed, not in the air) HOLD, RTL and LAND become DISARM (ArduCopter: "Landed: disarm");
- every change of the effective action is an event (a STATUSTEXT naming the cause and the action) and asks
  the shell for an immediate HEARTBEAT.

Conditions and their inputs (:class:`FailsafeInputs`, one record per update):

- GCS link loss: no HEARTBEAT of type GCS for ``COM_DL_LOSS_T`` (the shell measures the quiet time on the
  wall clock, ARCHITECTURE.md "Time", so a 1 Hz ground station at ``--speed 10`` does not flap); "lost" and
  "regained" are said once each, armed or not; the action only while armed;
- battery: state of charge against ``BAT_LOW_THR``, ``BAT_CRIT_THR``, ``BAT_EMERGEN_THR``
  (``src/lib/battery/battery_params_common.c``); while armed the warning level only rises
  (``checks/batteryCheck.cpp``); LOW warns ("return advised"), CRITICAL and EMERGENCY take ``COM_LOW_BAT_ACT``;
- geofence: a breach found by :mod:`autopilot.mission.fence` (uploaded fence, ``GF_MAX_HOR_DIST``,
  ``GF_MAX_VER_DIST``), action ``GF_ACTION`` (``navigator/geofence_params.yaml``);
- position loss: the estimator's horizontal position invalid, or its accuracy worse than
  ``COM_POS_FS_EPH`` (lost at 2.5 times the threshold, regained below it: PX4 Commander's hysteresis);
- a stalled simulator link (no frame for ``COM_SIMLNK_T`` seconds of wall clock, measured by the shell);
- offboard loss: in OFFBOARD (the user's mode), the setpoint stream lost (the shell declares it after
  ``COM_OF_LOSS_T`` of wall clock without a setpoint).

``COM_DL_LOSS_T``, ``NAV_DLL_ACT``, ``COM_OF_LOSS_T`` and ``COM_OBL_ACT`` are declared with the flight core
(their indices predate this module); the rest in :data:`PARAMS`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum, IntEnum

from autopilot.flight.modes import FlightMode, MavSeverity
from autopilot.mission.fence import Breach
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import fast_init

__all__ = [
    "PARAMS",
    "BatteryWarning",
    "Condition",
    "FailsafeAction",
    "FailsafeConfig",
    "FailsafeEvent",
    "FailsafeInputs",
    "FailsafeMachine",
    "FailsafeOutput",
]

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("COM_FAIL_ACT_T", 5.0, 0.0, 25.0, "s", "Hold this long before a failsafe RTL or Land (PX4)"),
    ParamSpec("COM_LOW_BAT_ACT", 3.0, 0.0, 3.0, "",
              "Battery critical/emergency: 0 warn, 1 RTL, 2 land, 3 RTL at critical and land at emergency"),
    ParamSpec("BAT_LOW_THR", 0.15, 0.12, 0.5, "", "Battery LOW below this state of charge (fraction)"),
    ParamSpec("BAT_CRIT_THR", 0.07, 0.05, 0.5, "", "Battery CRITICAL below this state of charge (fraction)"),
    ParamSpec("BAT_EMERGEN_THR", 0.05, 0.03, 0.5, "", "Battery EMERGENCY below this state of charge (fraction)"),
    ParamSpec("GF_ACTION", 2.0, 0.0, 5.0, "", "Geofence breach: 0 none, 1 warn, 2 hold, 3 RTL, 4 terminate, 5 land"),
    ParamSpec("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m", "Maximum horizontal distance from home (0: off)"),
    ParamSpec("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m", "Maximum height above home (0: off)"),
    ParamSpec("GF_PREDICT", 1.0, 0.0, 1.0, "", "Geofence: act on the breach predicted from the braking distance"),
    ParamSpec("COM_POS_FS_EPH", 5.0, 0.1, 1000.0, "m", "Position lost when the horizontal accuracy exceeds 2.5x this"),
    ParamSpec("COM_POS_FS_ACT", 1.0, 0.0, 2.0, "", "Position loss in the air: 0 warn, 1 land, 2 terminate"),
    ParamSpec("COM_SIMLNK_T", 2.0, 0.1, 60.0, "s", "Simulator link stalled after this long without a frame (wall)"),
    ParamSpec("COM_SIMLNK_ACT", 1.0, 0.0, 2.0, "", "Simulator link stalled: 0 warn, 1 hold, 2 land"),
)


class FailsafeAction(IntEnum):
    """What a failsafe makes the vehicle do, in increasing severity (PX4 ``failsafe::Action``, its subset)."""

    NONE = 0
    WARN = 1
    HOLD = 2
    RTL = 3
    LAND = 4
    DISARM = 5
    """Motors off (PX4 Disarm and flight termination: the simulator cannot tell them apart)."""

    @property
    def label(self) -> str:
        return _ACTION_LABEL[self]


_ACTION_LABEL = {
    FailsafeAction.NONE: "none",
    FailsafeAction.WARN: "warning",
    FailsafeAction.HOLD: "Hold",
    FailsafeAction.RTL: "RTL",
    FailsafeAction.LAND: "Land",
    FailsafeAction.DISARM: "Disarm",
}
_DELAYED = (FailsafeAction.RTL, FailsafeAction.LAND)
_CANCELLABLE = (FailsafeAction.HOLD, FailsafeAction.RTL, FailsafeAction.LAND)

# Parameter value -> action, per parameter (each parameter's own numbering, PX4's where it has one).
_NAV_DLL_ACT = {0: FailsafeAction.NONE, 1: FailsafeAction.HOLD, 2: FailsafeAction.RTL, 3: FailsafeAction.LAND}
_COM_OBL_ACT = {0: FailsafeAction.HOLD, 1: FailsafeAction.LAND, 2: FailsafeAction.RTL}
_GF_ACTION = {0: FailsafeAction.NONE, 1: FailsafeAction.WARN, 2: FailsafeAction.HOLD, 3: FailsafeAction.RTL,
              4: FailsafeAction.DISARM, 5: FailsafeAction.LAND}
_COM_POS_FS_ACT = {0: FailsafeAction.WARN, 1: FailsafeAction.LAND, 2: FailsafeAction.DISARM}
_COM_SIMLNK_ACT = {0: FailsafeAction.WARN, 1: FailsafeAction.HOLD, 2: FailsafeAction.LAND}
# COM_LOW_BAT_ACT -> (critical action, emergency action)
_COM_LOW_BAT_ACT = {
    0: (FailsafeAction.WARN, FailsafeAction.WARN),
    1: (FailsafeAction.RTL, FailsafeAction.RTL),
    2: (FailsafeAction.LAND, FailsafeAction.LAND),
    3: (FailsafeAction.RTL, FailsafeAction.LAND),
}
POS_LOST_FACTOR = 2.5
"""A valid position is declared lost only when its accuracy is 2.5x worse than COM_POS_FS_EPH (PX4 Commander)."""


class Condition(Enum):
    """A failsafe condition; the value is the cause as the STATUSTEXT names it."""

    GCS_LINK = "GCS link lost"
    BATTERY_LOW = "Battery low"
    BATTERY_CRITICAL = "Battery critical"
    BATTERY_EMERGENCY = "Battery emergency"
    GEOFENCE = "Geofence breach"
    POSITION = "Position lost"
    SIM_LINK = "Simulator link stalled"
    OFFBOARD = "Offboard lost"


_CONDITIONS = tuple(Condition)


class BatteryWarning(IntEnum):
    """Battery warning level; the value is MAVLink's MAV_BATTERY_CHARGE_STATE (BATTERY_STATUS.charge_state)."""

    UNDEFINED = 0
    OK = 1
    LOW = 2
    CRITICAL = 3
    EMERGENCY = 4


@dataclass(frozen=True, slots=True)
class FailsafeConfig:
    """The failsafe parameters, decoded once (see :meth:`from_params`)."""

    delay_s: float = 5.0
    gcs_loss_s: float = 10.0
    gcs_action: FailsafeAction = FailsafeAction.NONE
    offboard_action: FailsafeAction = FailsafeAction.HOLD
    battery_low: float = 0.15
    battery_critical: float = 0.07
    battery_emergency: float = 0.05
    battery_critical_action: FailsafeAction = FailsafeAction.RTL
    battery_emergency_action: FailsafeAction = FailsafeAction.LAND
    fence_action: FailsafeAction = FailsafeAction.HOLD
    pos_eph_m: float = 5.0
    pos_action: FailsafeAction = FailsafeAction.LAND
    sim_link_s: float = 2.0
    sim_link_action: FailsafeAction = FailsafeAction.HOLD

    @classmethod
    def from_params(cls, params: ParamStore) -> FailsafeConfig:
        """Decode the parameters (values between the table's entries round to the nearest)."""
        def pick(table: dict[int, FailsafeAction], name: str) -> FailsafeAction:
            return table.get(int(round(params.get(name))), FailsafeAction.HOLD)

        crit, emerg = _COM_LOW_BAT_ACT.get(int(round(params.get("COM_LOW_BAT_ACT"))), _COM_LOW_BAT_ACT[3])
        return cls(
            delay_s=params.get("COM_FAIL_ACT_T"),
            gcs_loss_s=params.get("COM_DL_LOSS_T"),
            gcs_action=pick(_NAV_DLL_ACT, "NAV_DLL_ACT"),
            offboard_action=pick(_COM_OBL_ACT, "COM_OBL_ACT"),
            battery_low=params.get("BAT_LOW_THR"),
            battery_critical=params.get("BAT_CRIT_THR"),
            battery_emergency=params.get("BAT_EMERGEN_THR"),
            battery_critical_action=crit,
            battery_emergency_action=emerg,
            fence_action=pick(_GF_ACTION, "GF_ACTION"),
            pos_eph_m=params.get("COM_POS_FS_EPH"),
            pos_action=pick(_COM_POS_FS_ACT, "COM_POS_FS_ACT"),
            sim_link_s=params.get("COM_SIMLNK_T"),
            sim_link_action=pick(_COM_SIMLNK_ACT, "COM_SIMLNK_ACT"),
        )


@fast_init
@dataclass(frozen=True, slots=True)
class FailsafeInputs:
    """What the machine looks at, once per update (the commander fills it; the shell measures link times)."""

    armed: bool
    in_air: bool
    mode: FlightMode
    """The mode the vehicle flies now (possibly a failsafe's)."""
    user_mode: FlightMode
    """The mode the user (GCS, script, mission) last chose (PX4 ``user_intended_mode``)."""
    user_mode_change: bool = False
    """The user asked for a mode in this update (takes over from HOLD, RTL and LAND failsafes)."""
    gcs_quiet_s: float | None = None
    """Seconds since the last HEARTBEAT of type GCS (wall clock); None while no GCS was ever heard."""
    offboard_lost: bool = False
    """The offboard setpoint stream is not live (lost, or never started); counts only in OFFBOARD."""
    sim_quiet_s: float = 0.0
    """Seconds since the last simulator frame (wall clock)."""
    battery_remaining: float | None = None
    """State of charge, 0..1; None when unknown."""
    fence_breach: Breach = Breach.NONE
    """The geofence breach the commander acts on (actual, or predicted when GF_PREDICT = 1)."""
    fence_text: str = ""
    """What was breached, for the STATUSTEXT (e.g. "outside the inclusion polygon")."""
    pos_horiz_valid: bool = True
    pos_horiz_accuracy_m: float = 0.0


@dataclass(frozen=True, slots=True)
class FailsafeEvent:
    """One message for the pilot: a STATUSTEXT."""

    severity: MavSeverity
    text: str
    cause: Condition | None = None
    action: FailsafeAction = FailsafeAction.NONE


@dataclass(frozen=True, slots=True)
class FailsafeOutput:
    """The result of one update."""

    action: FailsafeAction
    """The effective action now (HOLD while an RTL or LAND is delayed)."""
    command: FailsafeAction | None = None
    """An action to command now (HOLD, RTL, LAND or DISARM), on a change of the effective action; else None."""
    resume_user_mode: bool = False
    """A delayed action was dropped because its condition cleared: the user's mode may be resumed."""
    cause: Condition | None = None
    """The condition behind :attr:`action` (None when none is active)."""
    delayed_action: FailsafeAction = FailsafeAction.NONE
    """The RTL or LAND the current Hold delays (NONE when not delaying)."""
    delay_left_s: float = 0.0
    events: tuple[FailsafeEvent, ...] = ()
    heartbeat_now: bool = False
    """The effective action changed: send a HEARTBEAT at once."""
    battery_warning: BatteryWarning = BatteryWarning.UNDEFINED
    active: tuple[Condition, ...] = ()
    """Every condition present now, acted on or not (for SYS_STATUS and the CLI's status)."""


@dataclass(slots=True)
class _Entry:
    """An action a condition asked for (PX4 ``ActionState``)."""

    cause: Condition
    action: FailsafeAction
    present: bool = True
    activated: bool = False
    """Its action was taken (not only delayed); it then stays until a mode change or disarm."""
    taken_over: bool = False


@dataclass(slots=True)
class _Monitors:
    """Per-condition memory: link edges, the latched battery level, the position hysteresis."""

    gcs_lost: bool = False
    sim_stalled: bool = False
    battery: BatteryWarning = BatteryWarning.UNDEFINED
    pos_lost: bool = False
    present: dict[Condition, bool] = field(default_factory=dict)


class FailsafeMachine:
    """PX4's failsafe arbitration for this vehicle's conditions (see the module docstring)."""

    def __init__(self, config: FailsafeConfig | None = None) -> None:
        self._config = config or FailsafeConfig()
        self._entries: dict[Condition, _Entry] = {}
        self._mon = _Monitors()
        self._delay_left_s = self._config.delay_s
        self._last_t_s: float | None = None
        self._effective = FailsafeAction.NONE
        self._effective_cause: Condition | None = None
        self._effective_delayed = FailsafeAction.NONE
        self._last_present: set[Condition] = set()
        self._idle: FailsafeOutput | None = None

    @property
    def config(self) -> FailsafeConfig:
        return self._config

    def configure(self, config: FailsafeConfig) -> None:
        """New parameters; the running delay is clipped to the new COM_FAIL_ACT_T."""
        self._config = config
        self._delay_left_s = min(self._delay_left_s, config.delay_s)
        self._idle = None

    def reset(self) -> None:
        """Forget everything (simulator reset)."""
        self._entries.clear()
        self._mon = _Monitors()
        self._delay_left_s = self._config.delay_s
        self._last_t_s = None
        self._effective = FailsafeAction.NONE
        self._effective_cause = None
        self._effective_delayed = FailsafeAction.NONE
        self._last_present = set()
        self._idle = None

    def update(self, inputs: FailsafeInputs, t_s: float) -> FailsafeOutput:
        """Advance to time ``t_s`` (seconds, the flight clock) with this update's inputs."""
        dt_s = 0.0 if self._last_t_s is None else max(0.0, t_s - self._last_t_s)
        self._last_t_s = t_s
        if self._idle is not None and self._nothing_to_do(inputs):
            # the hot path (every frame of a normal flight): no condition, none before, nothing pending
            self._delay_left_s = min(self._config.delay_s, self._delay_left_s + 0.25 * dt_s)
            return self._idle
        events: list[FailsafeEvent] = []
        present = self._conditions(inputs, events)
        if not inputs.armed:
            # Disarmed: nothing to act on; whatever is present at arming is a new condition.
            self._entries.clear()
            self._last_present = set()
            self._delay_left_s = self._config.delay_s
        else:
            self._track_entries(present)
            if inputs.user_mode_change:
                self._user_takeover(events)
        selected = self._select()
        return self._arbitrate(inputs, selected, dt_s, present, events)

    def _nothing_to_do(self, inp: FailsafeInputs) -> bool:
        """True when this update cannot change anything: no condition now and none in the last update."""
        cfg = self._config
        soc = inp.battery_remaining
        return (soc is not None and soc >= cfg.battery_low
                and (inp.gcs_quiet_s is None or inp.gcs_quiet_s <= cfg.gcs_loss_s)
                and inp.sim_quiet_s <= cfg.sim_link_s and inp.fence_breach is Breach.NONE
                and inp.pos_horiz_valid and inp.pos_horiz_accuracy_m <= cfg.pos_eph_m * POS_LOST_FACTOR
                and not (inp.offboard_lost and inp.user_mode is FlightMode.OFFBOARD))

    def _note_idle(self, out: FailsafeOutput) -> None:
        """Keep ``out`` as the answer of the hot path when it says that nothing is going on."""
        mon = self._mon
        idle = (not self._entries and out.action is FailsafeAction.NONE and not out.events and not out.active
                and not mon.gcs_lost and not mon.sim_stalled and not mon.pos_lost and not mon.present
                and mon.battery is BatteryWarning.OK)
        self._idle = out if idle else None

    # ---- conditions -------------------------------------------------------------------------------
    def _conditions(self, inp: FailsafeInputs, events: list[FailsafeEvent]) -> dict[Condition, FailsafeAction]:
        """The conditions present now with the action each asks for; edge texts into ``events``."""
        cfg = self._config
        found: dict[Condition, FailsafeAction] = {}
        if self._gcs_link(inp, events) and inp.armed:
            found[Condition.GCS_LINK] = cfg.gcs_action
        level = self._battery(inp, events)
        if level >= BatteryWarning.LOW:
            found[Condition.BATTERY_LOW] = FailsafeAction.WARN
        if level >= BatteryWarning.CRITICAL:
            found[Condition.BATTERY_CRITICAL] = cfg.battery_critical_action
        if level >= BatteryWarning.EMERGENCY:
            found[Condition.BATTERY_EMERGENCY] = cfg.battery_emergency_action
        if inp.fence_breach is not Breach.NONE:
            found[Condition.GEOFENCE] = cfg.fence_action
        if self._position(inp, events) and inp.in_air:
            found[Condition.POSITION] = cfg.pos_action
        if self._sim_link(inp, events):
            found[Condition.SIM_LINK] = cfg.sim_link_action
        if inp.user_mode is FlightMode.OFFBOARD and inp.offboard_lost:
            found[Condition.OFFBOARD] = cfg.offboard_action
        self._edge_texts(found, inp, events)
        return found

    def _gcs_link(self, inp: FailsafeInputs, events: list[FailsafeEvent]) -> bool:
        lost = inp.gcs_quiet_s is not None and inp.gcs_quiet_s > self._config.gcs_loss_s
        if lost != self._mon.gcs_lost:
            self._mon.gcs_lost = lost
            if lost:
                events.append(FailsafeEvent(MavSeverity.WARNING, "Connection to ground station lost",
                                            Condition.GCS_LINK))
            else:
                events.append(FailsafeEvent(MavSeverity.INFO, "GCS connection regained", Condition.GCS_LINK))
        return lost

    def _battery(self, inp: FailsafeInputs, events: list[FailsafeEvent]) -> BatteryWarning:
        cfg = self._config
        soc = inp.battery_remaining
        if soc is None or not math.isfinite(soc):
            level = BatteryWarning.UNDEFINED
        elif soc < cfg.battery_emergency:
            level = BatteryWarning.EMERGENCY
        elif soc < cfg.battery_critical:
            level = BatteryWarning.CRITICAL
        elif soc < cfg.battery_low:
            level = BatteryWarning.LOW
        else:
            level = BatteryWarning.OK
        if inp.armed:
            level = max(level, self._mon.battery)
        if level > self._mon.battery and level >= BatteryWarning.LOW:
            events.append(FailsafeEvent(_BATTERY_SEVERITY[level], _BATTERY_TEXT[level], _BATTERY_CAUSE[level]))
        self._mon.battery = level
        return level

    def _position(self, inp: FailsafeInputs, events: list[FailsafeEvent]) -> bool:
        eph = inp.pos_horiz_accuracy_m
        limit = self._config.pos_eph_m * (1.0 if self._mon.pos_lost else POS_LOST_FACTOR)
        lost = not inp.pos_horiz_valid or not math.isfinite(eph) or eph > limit
        if lost != self._mon.pos_lost:
            self._mon.pos_lost = lost
            events.append(FailsafeEvent(MavSeverity.CRITICAL, "Position estimate lost", Condition.POSITION)
                          if lost else
                          FailsafeEvent(MavSeverity.INFO, "Position estimate regained", Condition.POSITION))
        return lost

    def _sim_link(self, inp: FailsafeInputs, events: list[FailsafeEvent]) -> bool:
        stalled = inp.sim_quiet_s > self._config.sim_link_s
        if stalled != self._mon.sim_stalled:
            self._mon.sim_stalled = stalled
            events.append(
                FailsafeEvent(MavSeverity.CRITICAL, f"Simulator link stalled for {inp.sim_quiet_s:.1f} s",
                              Condition.SIM_LINK)
                if stalled else FailsafeEvent(MavSeverity.INFO, "Simulator link resumed", Condition.SIM_LINK))
        return stalled

    def _edge_texts(self, found: dict[Condition, FailsafeAction], inp: FailsafeInputs,
                    events: list[FailsafeEvent]) -> None:
        """Texts of the conditions that have no monitor of their own (geofence, offboard)."""
        before = self._mon.present
        for cond in (Condition.GEOFENCE, Condition.OFFBOARD):
            now = cond in found
            if now and not before.get(cond, False):
                text = f"Geofence: {inp.fence_text}" if cond is Condition.GEOFENCE and inp.fence_text else cond.value
                events.append(FailsafeEvent(MavSeverity.CRITICAL, text, cond))
            elif before.get(cond, False) and not now:
                events.append(FailsafeEvent(MavSeverity.INFO, f"{cond.value}: cleared", cond))
        if found or before:
            self._mon.present = {c: True for c in found}

    # ---- entries ----------------------------------------------------------------------------------
    def _track_entries(self, present: dict[Condition, FailsafeAction]) -> None:
        """Rising edges add entries, falling edges drop not-yet-taken actions (PX4 ``checkFailsafe``)."""
        for cond, entry in list(self._entries.items()):
            if cond in present:
                entry.action = present[cond]
                continue
            entry.present = False
            if not entry.activated or entry.taken_over or entry.action <= FailsafeAction.WARN:
                del self._entries[cond]
        for cond, action in present.items():
            if cond not in self._entries and action > FailsafeAction.NONE and cond not in self._last_present:
                self._entries[cond] = _Entry(cond, action)
        self._last_present = set(present)

    def _user_takeover(self, events: list[FailsafeEvent]) -> None:
        """A user mode change cancels HOLD, RTL and LAND entries; present ones stay muted until they clear."""
        cancelled = [e for e in self._entries.values() if e.action in _CANCELLABLE and not e.taken_over]
        for entry in cancelled:
            if entry.present:
                entry.taken_over = True
            else:
                del self._entries[entry.cause]
        if cancelled and self._effective in _CANCELLABLE:
            worst = max(cancelled, key=lambda e: e.action)
            events.append(FailsafeEvent(MavSeverity.WARNING,
                                        f"Failsafe: {worst.cause.value}: user took over", worst.cause, worst.action))

    def _select(self) -> _Entry | None:
        """The most severe entry the user has not taken over (ties: the earliest condition in Condition order)."""
        best: _Entry | None = None
        if not self._entries:
            return None
        for cond in _CONDITIONS:
            entry = self._entries.get(cond)
            if entry is None or entry.taken_over:
                continue
            if best is None or entry.action > best.action:
                best = entry
        return best

    # ---- arbitration ------------------------------------------------------------------------------
    def _arbitrate(self, inp: FailsafeInputs, selected: _Entry | None, dt_s: float,
                   present: dict[Condition, FailsafeAction], events: list[FailsafeEvent]) -> FailsafeOutput:
        action = selected.action if selected is not None else FailsafeAction.NONE
        cause = selected.cause if selected is not None else None
        if inp.armed and not inp.in_air and action in _CANCELLABLE:
            action = FailsafeAction.DISARM
        delayed = FailsafeAction.NONE
        # The Hold delay is for leaving normal flight (or continuing the delay); a failsafe that escalates an
        # action already taken (RTL, then an emergency Land) acts at once.
        # No Hold delay without a position to hold (PX4 descends at once when the position is lost).
        delaying = (selected is not None and action in _DELAYED and not selected.activated
                    and selected.cause is not Condition.POSITION
                    and self._delay_left_s > 0.0
                    and (self._effective <= FailsafeAction.WARN or self._effective_delayed is not FailsafeAction.NONE))
        if delaying:
            self._delay_left_s = max(0.0, self._delay_left_s - dt_s)
            if self._delay_left_s > 0.0:
                delayed, action = action, FailsafeAction.HOLD
        else:
            self._delay_left_s = min(self._config.delay_s, self._delay_left_s + 0.25 * dt_s)
        if selected is not None and delayed is FailsafeAction.NONE and action > FailsafeAction.WARN:
            selected.activated = True
        return self._output(inp, action, cause, delayed, present, events)

    def _output(self, inp: FailsafeInputs, action: FailsafeAction, cause: Condition | None,
                delayed: FailsafeAction, present: dict[Condition, FailsafeAction],
                events: list[FailsafeEvent]) -> FailsafeOutput:
        before = self._effective
        changed = action != before
        command: FailsafeAction | None = None
        resume = False
        if action > FailsafeAction.WARN and (changed or cause != self._effective_cause
                                              or delayed != self._effective_delayed):
            events.append(self._action_text(action, cause, delayed))
        if changed and action > FailsafeAction.WARN:
            command = action
        elif (changed and before is FailsafeAction.HOLD and self._effective_delayed is not FailsafeAction.NONE
              and inp.armed and not inp.user_mode_change):
            resume = True
            events.append(FailsafeEvent(MavSeverity.INFO, "Failsafe cleared: resuming", None, before))
        self._effective = action
        self._effective_cause = cause
        self._effective_delayed = delayed
        out = FailsafeOutput(
            action=action, command=command, resume_user_mode=resume, cause=cause, delayed_action=delayed,
            delay_left_s=self._delay_left_s if delayed is not FailsafeAction.NONE else 0.0,
            events=tuple(events), heartbeat_now=changed, battery_warning=self._mon.battery,
            active=tuple(c for c in _CONDITIONS if c in present) if present else (),
        )
        self._note_idle(out)
        return out

    def _action_text(self, action: FailsafeAction, cause: Condition | None,
                     delayed: FailsafeAction) -> FailsafeEvent:
        why = cause.value if cause is not None else "Failsafe"
        if delayed is not FailsafeAction.NONE:
            text = f"{why}: Hold {self._delay_left_s:.0f} s, then {delayed.label}"
        else:
            text = f"{why}: switching to {action.label}"
        return FailsafeEvent(MavSeverity.CRITICAL, f"Failsafe: {text}", cause, action)

    # ---- read-outs --------------------------------------------------------------------------------
    @property
    def battery_warning(self) -> BatteryWarning:
        return self._mon.battery

    @property
    def action(self) -> FailsafeAction:
        return self._effective

    @property
    def gcs_link_lost(self) -> bool:
        return self._mon.gcs_lost


_BATTERY_TEXT = {
    BatteryWarning.LOW: "Low battery level, return advised",
    BatteryWarning.CRITICAL: "Critical battery level, land now",
    BatteryWarning.EMERGENCY: "Emergency battery level, land immediately",
}
_BATTERY_CAUSE = {
    BatteryWarning.LOW: Condition.BATTERY_LOW,
    BatteryWarning.CRITICAL: Condition.BATTERY_CRITICAL,
    BatteryWarning.EMERGENCY: Condition.BATTERY_EMERGENCY,
}
_BATTERY_SEVERITY = {
    BatteryWarning.LOW: MavSeverity.WARNING,
    BatteryWarning.CRITICAL: MavSeverity.CRITICAL,
    BatteryWarning.EMERGENCY: MavSeverity.EMERGENCY,
}
