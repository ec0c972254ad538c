"""What the flight core tells the shell to broadcast, and the log the stages append it to (pure).

Events are taken with :meth:`EventLog.pop` (the core's ``pop_events``): MISSION_ITEM_REACHED
(:class:`~autopilot.mission.sequencer.MissionItemReached`), STATUSTEXT (:class:`StatusText`) and mode changes
(:class:`ModeChanged`; the shell sends the next HEARTBEAT at once). One log is shared by the commander, the
mission bridge and the core, so the events keep the order in which they happened.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.flight.modes import FlightMode, MavSeverity
from autopilot.mission.sequencer import MissionItemReached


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


class EventLog:
    """Events since the last :meth:`pop`, oldest first."""

    __slots__ = ("_events",)

    def __init__(self) -> None:
        self._events: list[Event] = []

    def emit(self, event: Event) -> None:
        self._events.append(event)

    def text(self, severity: MavSeverity, text: str) -> None:
        self._events.append(StatusText(int(severity), text))

    def pop(self) -> list[Event]:
        events, self._events = self._events, []
        return events


__all__ = ["Event", "EventLog", "MissionItemReached", "ModeChanged", "StatusText"]
