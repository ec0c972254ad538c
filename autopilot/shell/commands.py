"""COMMAND_LONG and COMMAND_INT: what each command does to the flight core (MAVLINK_REQUIREMENTS.md section 3).

Every command addressed to us (target_system ours or 0, target_component ours or 0) gets exactly one
COMMAND_ACK, sent by :mod:`autopilot.shell.gcs` to the sender; what follows the ACK (a requested
message, a STATUSTEXT naming why a command was refused, a MISSION_CURRENT broadcast) is in the
:class:`CommandReply`. NaN in a parameter means "default" (MAVSDK sends NaN for every parameter it does
not set).

Duplicates: a command identical to one from the same sender (same link, sysid, compid, command and
parameters) within :data:`DUPLICATE_WINDOW_S` wall-clock seconds is a retransmission (MAVSDK resends
when an ACK is late; its ``confirmation`` field then counts up, or stays 0): it is ACKed again with the
first result and not executed again. Requests for information (REQUEST_MESSAGE and friends) are
idempotent and always answered in full.

Supported commands and their parameters:

- 400 COMPONENT_ARM_DISARM: p1 1 arm, 0 disarm; p2 21196 forces a disarm in the air. Arming needs live
  simulator frames (else TEMPORARILY_REJECTED) and the core's checks.
- 176 DO_SET_MODE: p1 base mode (CUSTOM_MODE_ENABLED), p2/p3 in the PX4 layout or an ArduCopter number
  in p2 with p3 0/NaN (:func:`autopilot.flight.modes.decode_do_set_mode`); unsupported modes -> UNSUPPORTED.
- 300 MISSION_START: p1 first item (NaN or < 0: from the current item).
- 22 NAV_TAKEOFF: COMMAND_LONG p7 = AMSL altitude on the ``px4`` personality (as PX4 reads it and QGroundControl
  sends it), altitude above home on ``generic`` (what MAVSDK's GENERIC path sends); NaN = the default takeoff
  altitude (MIS_TAKEOFF_ALT); COMMAND_INT z in the frame's altitude (GLOBAL/GLOBAL_INT: AMSL;
  *_RELATIVE_ALT*: above home). Disarmed on the ground it is kept and flown on arming (PX4).
- 21 NAV_LAND (here), 20 NAV_RETURN_TO_LAUNCH.
- 192 DO_REPOSITION: COMMAND_INT in a global frame (x, y degE7, z as for takeoff; z NaN keeps the
  altitude); COMMAND_LONG p5/p6 degrees, p7 AMSL. p1 > 0 also sets the speed (m/s). No position and no
  altitude (NaN, or INT32_MAX for COMMAND_INT x/y): pause, i.e. Hold here (QGroundControl's pause); no
  position but an altitude: climb or descend here (QGroundControl's change altitude); a heading alone
  (p4 with no position, QGroundControl's change heading): UNSUPPORTED, the yaw of a reposition is not flown.
- 178 DO_CHANGE_SPEED: p1 speed type (0 air, 1 ground: horizontal; 2 climb; 3 descent), p2 speed m/s (-1 or
  NaN: no change); the same decoder as the mission item (:func:`autopilot.model.types.speed_kind_from_mav`).
- 224 DO_SET_MISSION_CURRENT: p1 seq -> ACCEPTED (MISSION_CURRENT broadcast) or DENIED (STATUSTEXT).
- 193 DO_PAUSE_CONTINUE: p1 0 hold, 1 continue the mission.
- 511 SET_MESSAGE_INTERVAL (p1 id, p2 µs; -1 off, 0 default; for the sender's link), 510
  GET_MESSAGE_INTERVAL (-> MESSAGE_INTERVAL), 512 REQUEST_MESSAGE (p1 id -> ACCEPTED, then the
  message; AVAILABLE_MODES: p2 the mode index, 0 all; a message this vehicle never sends -> UNSUPPORTED),
  520 REQUEST_AUTOPILOT_CAPABILITIES, 519 REQUEST_PROTOCOL_VERSION, 410 GET_HOME_POSITION.
- Anything else -> UNSUPPORTED. A position frame we do not fly -> COMMAND_UNSUPPORTED_MAV_FRAME.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.flight.commands import (
    Arm,
    ChangeSpeed,
    Disarm,
    EnableGeofence,
    Hold,
    InjectFailure,
    Land,
    Reposition,
    ReturnToLaunch,
    SetCurrentItem,
    SetMode,
    StartMission,
    Takeoff,
)
from autopilot.flight.commands import Command as FlightCommand
from autopilot.flight.modes import (
    CommandReason,
    CommandResult,
    FlightMode,
    MavResult,
    MavSeverity,
    decode_do_set_mode,
)
from autopilot.model.types import speed_kind_from_mav
from autopilot.model.units import DEG_PER_DEG_E7
from autopilot.shell.personality import MSG_ID_AVAILABLE_MODES
from autopilot.shell.telemetry import MSG_ID_PROTOCOL_VERSION, MessageFactory, Snapshot, StreamSchedule

if TYPE_CHECKING:
    from autopilot.flight.core import AutopilotCore

log = logging.getLogger(__name__)

m2 = mavlink2

DUPLICATE_WINDOW_S = 1.5
"""A command repeated within this many wall-clock seconds is a retransmission, not a new command."""
FORCE_MAGIC = 21196.0
"""COMPONENT_ARM_DISARM p2 value that forces (MAVLink common.xml)."""

INT32_UNSET = 2**31 - 1
"""COMMAND_INT x/y INT32_MAX: not given (MAVLink command protocol)."""
GLOBAL_AMSL_FRAMES = frozenset({m2.MAV_FRAME_GLOBAL, m2.MAV_FRAME_GLOBAL_INT})
GLOBAL_RELATIVE_FRAMES = frozenset({m2.MAV_FRAME_GLOBAL_RELATIVE_ALT, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})

_INFO_COMMANDS = frozenset({
    m2.MAV_CMD_SET_MESSAGE_INTERVAL, m2.MAV_CMD_GET_MESSAGE_INTERVAL, m2.MAV_CMD_REQUEST_MESSAGE,
    m2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, m2.MAV_CMD_REQUEST_PROTOCOL_VERSION, m2.MAV_CMD_GET_HOME_POSITION,
})


@dataclass(frozen=True, slots=True)
class Command:
    """A COMMAND_LONG or COMMAND_INT, normalised: params 1-7 as floats; for COMMAND_INT, p5/p6 are x/y
    (integers, degE7 in global frames) and p7 is z; ``frame`` is None for COMMAND_LONG."""

    command: int
    params: tuple[float, float, float, float, float, float, float]
    frame: int | None
    src_system: int
    src_component: int

    @property
    def is_int(self) -> bool:
        return self.frame is not None

    @classmethod
    def from_message(cls, msg: Any) -> Command:
        if msg.get_type() == "COMMAND_INT":
            params = (float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4),
                      float(msg.x), float(msg.y), float(msg.z))
            frame: int | None = int(msg.frame)
        else:
            params = (float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4),
                      float(msg.param5), float(msg.param6), float(msg.param7))
            frame = None
        return cls(int(msg.command), params, frame, msg.get_srcSystem(), msg.get_srcComponent())

    def key(self) -> tuple[Any, ...]:
        """Identity for duplicate detection (NaN compares equal to NaN here)."""
        return (self.command, self.frame, self.src_system, self.src_component,
                tuple("nan" if math.isnan(p) else p for p in self.params))


@dataclass(slots=True)
class CommandReply:
    """The ACK result and what to send after it."""

    result: CommandResult
    to_sender: list[mavlink2.MAVLink_message] = field(default_factory=list)
    broadcast: list[mavlink2.MAVLink_message] = field(default_factory=list)
    duplicate: bool = False


_BAD = CommandReason.INVALID_ARGUMENT


def _nan(v: float) -> bool:
    return math.isnan(v)


class CommandHandler:
    """Executes commands on the core. One instance per vehicle; the duplicate cache is per sender link."""

    def __init__(self, core: AutopilotCore, factory: MessageFactory, snapshot: Callable[[], Snapshot],
                 sim_alive: Callable[[], bool]) -> None:
        self._core = core
        self._factory = factory
        self._snapshot = snapshot
        self._sim_alive = sim_alive
        self._recent: dict[tuple[Any, ...], tuple[float, CommandResult]] = {}
        self.executed = 0
        self.duplicates = 0

    def handle(self, cmd: Command, link_key: object, schedule: StreamSchedule, now: float) -> CommandReply:
        """Run ``cmd`` (from the link ``link_key`` whose streams are ``schedule``) at wall-clock ``now``."""
        if cmd.command not in _INFO_COMMANDS:
            self._forget_old(now)
            key = (link_key,) + cmd.key()
            seen = self._recent.get(key)
            if seen is not None and now - seen[0] <= DUPLICATE_WINDOW_S:
                self.duplicates += 1
                return CommandReply(seen[1], duplicate=True)
        reply = self._execute(cmd, schedule, now)
        self.executed += 1
        if cmd.command not in _INFO_COMMANDS:
            self._recent[(link_key,) + cmd.key()] = (now, reply.result)
        if not reply.result.accepted and reply.result.text:
            reply.to_sender.extend(self._factory.statustext(MavSeverity.WARNING, reply.result.text))
        return reply

    def _forget_old(self, now: float) -> None:
        if len(self._recent) > 64:
            self._recent = {k: v for k, v in self._recent.items() if now - v[0] <= DUPLICATE_WINDOW_S}

    # ---- dispatch -------------------------------------------------------------------------------
    def _execute(self, cmd: Command, schedule: StreamSchedule, now: float) -> CommandReply:
        c = cmd.command
        p = cmd.params
        if c == m2.MAV_CMD_DO_SET_MISSION_CURRENT:
            return self._set_mission_current(p[0])
        if c in _INFO_COMMANDS:
            return self._info(cmd, schedule, now)
        decoded = self._decode(cmd)
        if isinstance(decoded, CommandResult):
            return CommandReply(decoded)
        if isinstance(decoded, Arm) and not self._sim_alive():
            return CommandReply(CommandResult.rejected(CommandReason.NO_FRAME, "Arming denied: no simulator frames"))
        if isinstance(decoded, tuple):  # DO_REPOSITION with a speed: the speed first, then the position
            speed = self._core.apply(decoded[0])
            if not speed.accepted:
                return CommandReply(speed)
            decoded = decoded[1]
        return CommandReply(self._core.apply(decoded))

    def _decode(self, cmd: Command) -> FlightCommand | tuple[ChangeSpeed, Reposition] | CommandResult:
        """The flight command record a COMMAND_LONG/INT asks for, or the result that refuses it undecoded."""
        c = cmd.command
        p = cmd.params
        if c == m2.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] == 1.0:
                return Arm()
            if p[0] == 0.0:
                return Disarm(force=p[1] == FORCE_MAGIC)
            return CommandResult.denied(_BAD, f"ARM_DISARM: param1 must be 0 or 1, got {p[0]:g}")
        if c == m2.MAV_CMD_DO_SET_MODE:
            return self._decode_set_mode(p[0], p[1], p[2])
        if c == m2.MAV_CMD_MISSION_START:
            return StartMission(None if not math.isfinite(p[0]) or p[0] < 0 else int(p[0]))  # NaN, inf: not given
        if c == m2.MAV_CMD_NAV_TAKEOFF:
            return self._decode_takeoff(cmd)
        if c == m2.MAV_CMD_NAV_LAND:
            return Land()
        if c == m2.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return ReturnToLaunch()
        if c == m2.MAV_CMD_DO_REPOSITION:
            return self._decode_reposition(cmd)
        if c == m2.MAV_CMD_DO_CHANGE_SPEED:
            if _nan(p[1]) or p[1] < 0:
                return CommandResult.ok(CommandReason.SPEED_UNCHANGED, "no speed change")
            return ChangeSpeed(p[1], speed_kind_from_mav(p[0]))
        if c == m2.MAV_CMD_INJECT_FAILURE:
            return InjectFailure(int(p[0]), int(p[1]), int(p[2])) if not any(map(_nan, p[:3])) else \
                CommandResult.denied(_BAD, "INJECT_FAILURE: unit, type and instance must be numbers")
        if c == m2.MAV_CMD_DO_FENCE_ENABLE:  # p1: 0 disable, 1 enable, 2 disable the floor only (no floor here)
            if p[0] in (0.0, 1.0):
                return EnableGeofence(p[0] == 1.0)
            if p[0] == 2.0:
                return CommandResult.ok(text="no fence floor to disable")
            return CommandResult.denied(_BAD, f"DO_FENCE_ENABLE: param1 must be 0, 1 or 2, got {p[0]:g}")
        if c == m2.MAV_CMD_DO_PAUSE_CONTINUE:
            if p[0] == 0:
                return Hold()
            if p[0] == 1:
                return SetMode(FlightMode.MISSION)
            return CommandResult.denied(_BAD, f"DO_PAUSE_CONTINUE: param1 must be 0 or 1, got {p[0]:g}")
        log.info("command %d from %d/%d is not supported", c, cmd.src_system, cmd.src_component)
        return CommandResult.unsupported(CommandReason.UNSUPPORTED_COMMAND)

    def _info(self, cmd: Command, schedule: StreamSchedule, now: float) -> CommandReply:
        c = cmd.command
        p = cmd.params
        if c == m2.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_message_interval(p[0], p[1], schedule, now)
        if c == m2.MAV_CMD_GET_MESSAGE_INTERVAL:
            return self._get_message_interval(p[0], schedule)
        if c == m2.MAV_CMD_REQUEST_MESSAGE:
            return self._request_message(p[0], p[1])
        if c == m2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            return self._request_message(float(m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION))
        if c == m2.MAV_CMD_REQUEST_PROTOCOL_VERSION:
            return self._request_message(float(MSG_ID_PROTOCOL_VERSION))
        return self._request_message(float(m2.MAVLINK_MSG_ID_HOME_POSITION))  # GET_HOME_POSITION

    # ---- decoders -------------------------------------------------------------------------------
    def _decode_set_mode(self, p1: float, p2: float, p3: float) -> SetMode | CommandResult:
        snap = self._snapshot()
        live = bool(snap.status.offboard_stream_live) if snap.status is not None else False
        try:
            mode = decode_do_set_mode(p1, p2, p3, offboard_stream_live=live)
        except ValueError as exc:
            return CommandResult.denied(_BAD, f"DO_SET_MODE: {exc}")
        if mode is None:
            return CommandResult.unsupported(CommandReason.UNSUPPORTED_MODE, f"mode {p1:g}/{p2:g}/{p3:g} not supported")
        return SetMode(mode)

    def _home_alt_m(self) -> float | None:
        st = self._snapshot().status
        return None if st is None or st.home is None else st.home.alt_m

    def _decode_takeoff(self, cmd: Command) -> Takeoff | CommandResult:
        z = cmd.params[6]
        if _nan(z):
            return Takeoff(None)
        long_amsl = cmd.frame is None and self._factory.personality.takeoff_long_alt_is_amsl
        if (cmd.frame is None and not long_amsl) or cmd.frame in GLOBAL_RELATIVE_FRAMES:
            return Takeoff(z)
        if long_amsl or cmd.frame in GLOBAL_AMSL_FRAMES:
            home_alt = self._home_alt_m()
            if home_alt is None:
                return CommandResult.rejected(CommandReason.NO_HOME, "Takeoff denied: no home position yet")
            return Takeoff(z - home_alt)
        return CommandResult(MavResult.COMMAND_UNSUPPORTED_MAV_FRAME, CommandReason.UNSUPPORTED_FRAME,
                             f"NAV_TAKEOFF: frame {cmd.frame} not supported")

    def _decode_reposition(self, cmd: Command
                           ) -> Reposition | Hold | tuple[ChangeSpeed, Reposition] | CommandResult:
        p = cmd.params
        unset = math.nan if cmd.frame is None else float(INT32_UNSET)
        no_position = (_nan(p[4]) and _nan(p[5])) or (p[4] == unset and p[5] == unset)
        if no_position and _nan(p[6]):
            if not _nan(p[3]):
                return CommandResult.unsupported(CommandReason.UNSUPPORTED_COMMAND,
                                                 "DO_REPOSITION: a heading change alone is not supported")
            return Hold()  # QGroundControl's pause: stop and hold here
        if cmd.frame is None:
            lat, lon, alt = p[4], p[5], (None if _nan(p[6]) else p[6])
        elif cmd.frame in GLOBAL_AMSL_FRAMES or cmd.frame in GLOBAL_RELATIVE_FRAMES:
            lat, lon = (math.nan, math.nan) if no_position else (p[4] * DEG_PER_DEG_E7, p[5] * DEG_PER_DEG_E7)
            alt = None if _nan(p[6]) else p[6]
            if alt is not None and cmd.frame in GLOBAL_RELATIVE_FRAMES:
                home_alt = self._home_alt_m()
                if home_alt is None:
                    return CommandResult.rejected(CommandReason.NO_HOME, "Reposition denied: no home position yet")
                alt += home_alt
        else:
            return CommandResult(MavResult.COMMAND_UNSUPPORTED_MAV_FRAME, CommandReason.UNSUPPORTED_FRAME,
                                 f"DO_REPOSITION: frame {cmd.frame} not supported (use a global frame)")
        if no_position:  # an altitude change here (the core flies NaN lat/lon as "here")
            lat, lon = math.nan, math.nan
        elif not (math.isfinite(lat) and -90.0 <= lat <= 90.0 and math.isfinite(lon) and -180.0 <= lon <= 180.0):
            return CommandResult.denied(_BAD, f"DO_REPOSITION: invalid position {lat!r}, {lon!r}")
        target = Reposition(lat, lon, alt)
        if math.isfinite(p[0]) and p[0] > 0:
            return ChangeSpeed(p[0]), target
        return target

    def _set_mission_current(self, p1: float) -> CommandReply:
        if not math.isfinite(p1) or p1 < 0 or p1 != int(p1):
            return CommandReply(CommandResult.denied(_BAD, f"DO_SET_MISSION_CURRENT: invalid item {p1!r}"))
        result = self._core.apply(SetCurrentItem(int(p1)))
        reply = CommandReply(result)
        if result.accepted:
            reply.broadcast.append(self._factory.mission_current(self._snapshot()))
        elif not result.text:
            reply.result = CommandResult(result.result, result.reason, f"Cannot set current mission item {int(p1)}")
        return reply

    def _set_message_interval(self, p1: float, p2: float, schedule: StreamSchedule, now: float) -> CommandReply:
        if not (math.isfinite(p1) and math.isfinite(p2)):
            return CommandReply(CommandResult.denied(_BAD, "SET_MESSAGE_INTERVAL: message id and interval required"))
        if not schedule.set_interval_us(int(p1), p2, now):
            log.info("SET_MESSAGE_INTERVAL for message %d denied: not a stream of this vehicle", int(p1))
            return CommandReply(CommandResult.denied(CommandReason.NOT_AVAILABLE))
        log.debug("message %d interval set to %g us on one link", int(p1), p2)
        return CommandReply(CommandResult.ok())

    def _get_message_interval(self, p1: float, schedule: StreamSchedule) -> CommandReply:
        if not math.isfinite(p1):
            return CommandReply(CommandResult.denied(_BAD, "GET_MESSAGE_INTERVAL: message id required"))
        msg_id = int(p1)
        if schedule.knows(msg_id):
            iv = schedule.interval_s(msg_id)
            interval_us = -1 if iv is None else int(round(iv * 1e6))
        else:
            interval_us = 0  # not available
        reply = CommandReply(CommandResult.ok())
        reply.to_sender.append(self._factory.mav.message_interval_encode(msg_id & 0xFFFF, interval_us))
        return reply

    def _request_message(self, p1: float, p2: float = 0.0) -> CommandReply:
        if not math.isfinite(p1) or p1 < 0:
            return CommandReply(CommandResult.denied(_BAD, "REQUEST_MESSAGE: message id required"))
        msg_id = int(p1)
        if not self._factory.can_build(msg_id):
            log.info("REQUEST_MESSAGE for message %d: unsupported, this vehicle never sends it", msg_id)
            return CommandReply(CommandResult.unsupported(CommandReason.NOT_AVAILABLE))
        msgs = self._factory.build_requested(msg_id, p2, self._snapshot())
        if not msgs:
            if msg_id == MSG_ID_AVAILABLE_MODES:
                return CommandReply(CommandResult.denied(_BAD, f"REQUEST_MESSAGE: no mode index {p2!r}"))
            return CommandReply(CommandResult.rejected(CommandReason.NOT_AVAILABLE))
        return CommandReply(CommandResult.ok(), to_sender=msgs)
