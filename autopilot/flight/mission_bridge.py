"""The mission bridge: the mission sequencer to guidance (pure, time passed in; issue 8).

:class:`MissionBridge` owns the :class:`~autopilot.mission.sequencer.MissionSequencer` and knows which of its
targets guidance is flying (``planned_target_id``). Each frame in MISSION mode the commander calls
:meth:`MissionBridge.step`, which

1. asks the sequencer whether the current item is reached (the plan of its target flown out counts);
2. turns the sequencer's events into what the shell broadcasts (MISSION_ITEM_REACHED and a STATUSTEXT) and its
   DO items into command records applied through the commander's ``apply`` with source
   :attr:`~autopilot.flight.commands.CommandSource.MISSION` (DO_CHANGE_SPEED: :class:`~.commands.ChangeSpeed`);
3. plans a new target (a leg, a climb, a landing, the return, a hold) in guidance once, when it changes.

It also starts the sequencer (fresh: mission speeds reset), sets the current item, and gives the mission
state for the status (``sequencer.current_seq``, ``total``, ``state``). What mode the vehicle is in is the
commander's decision, never the bridge's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Protocol

from autopilot.flight.commands import ChangeSpeed, Command, CommandSource
from autopilot.flight.events import EventLog
from autopilot.flight.modes import CommandResult, MavSeverity, MissionState
from autopilot.flight.preflight import Preflight
from autopilot.guidance.planner import Guidance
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
from autopilot.model.frames import Vec3
from autopilot.model.types import VehicleState

_MISSION_ACTIVE = MissionState.ACTIVE
_MISSION_COMPLETE = MissionState.COMPLETE


class MissionHost(Protocol):
    """What the bridge needs of the commander: the flying flag, handing the motors over, commands, plans."""

    flying: bool

    def start_flying(self) -> None: ...

    def note_climb_target(self, down_m: float | None) -> None: ...

    def apply(self, command: Command, t_s: float | None = None) -> CommandResult: ...

    def plan(self, what: str, plan: Callable[[], None]) -> CommandResult: ...

    def rtl_target_ned(self) -> Vec3: ...


class MissionBridge:
    """The sequencer and the target guidance flies (see the module docstring)."""

    def __init__(self, config: SequencerConfig, guidance: Guidance, pre: Preflight, events: EventLog) -> None:
        self.sequencer = MissionSequencer((), config)
        self.planned_target_id: int | None = None
        """The ``target_id`` of the sequencer target guidance was last given (None: plan it on the next step)."""
        self._guidance = guidance
        self._pre = pre
        self._events = events

    def configure(self, config: SequencerConfig) -> None:
        """New parameters (MIS_*, NAV_ACC_RAD, ...)."""
        self.sequencer.config = config

    @property
    def items(self) -> tuple[MissionItem, ...]:
        return self.sequencer.items

    def replan(self) -> None:
        """Plan the current target again on the next step (a mode change, a new speed, a new current item)."""
        self.planned_target_id = None

    def set_items(self, items: Sequence[MissionItem]) -> None:
        """A new mission (NOT_STARTED at item 0); also after a simulator reset, with the same items."""
        self.sequencer.set_items(items)
        self.planned_target_id = None

    def clear(self) -> None:
        self.sequencer.clear()
        self.planned_target_id = None

    def pause_if_active(self) -> None:
        if self.sequencer.state is MissionState.ACTIVE:
            self.sequencer.pause()

    def start(self, first_seq: int | None) -> bool:
        """Start (or resume) the sequencer; a fresh start (or one from a given item) resets the mission speeds."""
        seq = self.sequencer
        fresh = seq.state in (MissionState.NOT_STARTED, MissionState.COMPLETE) or first_seq is not None
        if not seq.start(first_seq):
            return False
        if fresh:
            self._guidance.reset_speeds()
        self.planned_target_id = None
        return True

    def set_current(self, seq: int) -> bool:
        """MISSION_SET_CURRENT: False when there is no such item."""
        if not self.sequencer.set_current(seq):
            return False
        self.planned_target_id = None
        return True

    def restart_target(self) -> None:
        """Fly the current target again from here (a speed changed by a command)."""
        self.sequencer.restart_target()
        self.planned_target_id = None

    def step(self, t: float, state: VehicleState, on_ground: bool, host: MissionHost) -> None:
        """One frame of the mission (MISSION mode, armed): item reached, DO items, a new target planned."""
        seq = self.sequencer
        if seq.state is not _MISSION_ACTIVE:
            return
        pre = self._pre
        assert pre.origin is not None and pre.home is not None
        planned, target = self.planned_target_id, seq.target
        flown = planned is not None and target is not None and target.target_id == planned \
            and self._guidance.finished(t)
        events = self._events
        for ev in seq.update(t, state.pos_ned_m, on_ground, pre.origin, pre.home, flown):
            if isinstance(ev, MissionItemReached):
                events.emit(ev)
                events.text(MavSeverity.INFO, f"Reached mission item {ev.seq}")
            elif isinstance(ev, SpeedChange):
                result = host.apply(ChangeSpeed(ev.speed_m_s, ev.kind, CommandSource.MISSION), t)
                events.text(MavSeverity.INFO, f"Mission item {ev.seq}: {result.text}")
        if seq.state is _MISSION_COMPLETE:
            events.text(MavSeverity.INFO, "Mission complete")
        target = seq.target
        if target is not None and target.target_id != self.planned_target_id:
            self.planned_target_id = target.target_id
            host.plan(f"mission item {seq.current_seq}", lambda: self._fly(t, state, target, host))

    def _fly(self, t: float, state: VehicleState, target: NavTarget, host: MissionHost) -> None:
        g = self._guidance
        home_ned = self._pre.home_ned
        assert home_ned is not None
        radius = self.sequencer.config.acc_radius_m
        if isinstance(target, FlyLeg):
            host.start_flying()
            g.plan_leg(t, state, [w.pos_ned_m for w in target.waypoints], [w.yaw_rad for w in target.waypoints])
        elif isinstance(target, Climb):
            host.start_flying()
            host.note_climb_target(target.down_m)
            g.plan_climb(t, state, target.down_m, target.yaw_rad)
        elif isinstance(target, LandTarget):
            if host.flying:
                g.plan_land(t, state, home_ned[2], target.pos_ned_m, target.yaw_rad)
        elif isinstance(target, ReturnHome):
            if host.flying:
                g.plan_rtl(t, state, host.rtl_target_ned(), radius)  # the nearest of home and the rally points
        elif isinstance(target, HoldHere) and host.flying and g.final_point() is None:
            g.plan_hold(t, state)
        elif isinstance(target, HoldHere) and host.flying:
            fp = g.final_point()
            if fp is not None and math.dist(fp.pos_ned_m, state.pos_ned_m) > radius:
                g.plan_hold(t, state)


__all__ = ["MissionBridge", "MissionHost"]
