"""The lockstep protocol, both ends, without I/O (ARCHITECTURE.md, "The lockstep link").

One implementation of the rules, used by the simulator's UDP server (:mod:`sitl.lockstep`), the in-process
runner (:mod:`sitl.runner`) and the autopilot's simulator link (:mod:`autopilot.shell.sim_link`), so that a
flight in-process is the flight over UDP, bit for bit:

- :class:`SimSide`, the simulator's end: encodes each frame (HIL_SENSOR + HIL_STATE_QUATERNION, + HIL_GPS
  when a fix is due) from field values already in wire units, with its own sequence numbers; flags the
  first frame after a reset with FIELDS_RESET (bit 31 of ``fields_updated``); keeps the current frame's
  datagram (a resend is the same bytes) and picks, among the messages that come back, the reply to the
  current frame: a reply to an older frame (a duplicate, a late answer) is dropped, one to a later frame
  ignored, both counted.
- :class:`AutopilotSide`, the autopilot's end: tells a new frame from a repeated one (same ``time_usec``:
  answered with the previous reply's bytes, control not run again) and from a reset (time went backwards,
  or FIELDS_RESET); stamps each reply with the frame's time and the lockstep flag (``flags`` bit 0) and
  encodes it.
- :func:`plant_commands`: the motor commands and armed bit a reply carries, as the plant is stepped with
  them (non-finite commands, as PX4 sends for a stopped motor, read as 0).

Wall-clock matters (timeouts, resends, stall reports, pacing) stay with the I/O shells.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from autopilot.hil.codec import (
    HilMessage,
    encode_hil_actuator_controls,
    encode_hil_gps,
    encode_hil_sensor_values,
    encode_hil_state_quaternion_values,
)
from autopilot.hil.records import (
    FIELDS_RESET,
    FLAG_LOCKSTEP,
    MODE_FLAG_SAFETY_ARMED,
    HilActuatorControls,
    HilGps,
)
from autopilot.model.frames import Quat

SIM_SYSID = 1
SIM_COMPID = 200
"""MAVLink ids the simulator sends with (MAV_COMP_ID_IMU)."""

SensorValues = tuple[int, float, float, float, float, float, float, float, float, float, float, float, float, float,
                     int, int]
"""HIL_SENSOR's fields in :class:`~autopilot.hil.records.HilSensor`'s order (= the wire order)."""
StateValues = tuple[int, Quat, float, float, float, int, int, int, int, int, int, int, int, int, int, int]
"""HIL_STATE_QUATERNION's fields in :class:`~autopilot.hil.records.HilStateQuaternion`'s order (= the wire
order), the quaternion as one 4-tuple."""

_ZERO_CONTROLS = (0.0,) * 16
_INF = math.inf


def stamp_reply(reply: HilActuatorControls, time_usec: int) -> HilActuatorControls:
    """``reply`` answering the frame at ``time_usec``: that time echoed, the lockstep flag set."""
    if reply.time_usec != time_usec or not reply.flags & FLAG_LOCKSTEP:
        return HilActuatorControls(time_usec, reply.controls, reply.mode, reply.flags | FLAG_LOCKSTEP)
    return reply


def plant_commands(reply: HilActuatorControls) -> tuple[tuple[float, ...], bool, bool]:
    """``(commands, armed, finite)``: ``controls[0..3]`` with any NaN or infinity read as 0 (motor stopped),
    the armed bit (``mode & 128``), and whether all four were finite."""
    commands = reply.controls[:4]
    armed = bool(reply.mode & MODE_FLAG_SAFETY_ARMED)
    a, b, c, d = commands
    if -_INF < a + b + c + d < _INF:  # one comparison instead of four isfinite() calls (the hot path)
        return commands, armed, True
    finite = tuple(x if math.isfinite(x) else 0.0 for x in commands)
    return finite, armed, finite == commands


@dataclass(slots=True)
class ReplyCounts:
    """What :meth:`SimSide.reply_to_current` did not take (mutable)."""

    old_replies: int = 0
    """HIL_ACTUATOR_CONTROLS for an earlier frame (duplicates, late answers): dropped."""
    future_replies: int = 0
    """HIL_ACTUATOR_CONTROLS with a time after the current frame's: ignored."""
    unexpected: int = 0
    """Decoded HIL messages that are not HIL_ACTUATOR_CONTROLS: ignored."""


class SimSide:
    """The simulator's end of the lockstep protocol: frames out, the reply to the current frame in."""

    def __init__(self, sysid: int = SIM_SYSID, compid: int = SIM_COMPID) -> None:
        self.sysid = sysid
        self.compid = compid
        self.counts = ReplyCounts()
        self.time_usec = -1
        """The current frame's time (-1 before the first frame)."""
        self.datagram = b""
        """The current frame's bytes (a resend sends them again)."""
        self.frame_is_reset = False
        """The current frame carries FIELDS_RESET."""
        self._seq = 0
        self._reset_pending = False

    def request_reset(self) -> None:
        """The simulator was reset: the next frame built carries FIELDS_RESET."""
        self._reset_pending = True

    def take_reset(self) -> bool:
        """Whether the frame being built is the first after a reset (consumes the pending reset).

        For callers that build the frame's records themselves (:meth:`encode_frame` calls it)."""
        reset = self._reset_pending
        self._reset_pending = False
        self.frame_is_reset = reset
        return reset

    def encode_frame(self, sensor: SensorValues, state: StateValues, gps: HilGps | None) -> bytes:
        """The next frame's datagram from its field values (``sensor``'s FIELDS_RESET bit is set here)."""
        if self.take_reset():
            sensor = (*sensor[:14], sensor[14] | FIELDS_RESET, sensor[15])  # type: ignore[assignment]
        seq, sysid, compid = self._seq, self.sysid, self.compid
        data = (encode_hil_sensor_values(sensor, seq, sysid, compid)
                + encode_hil_state_quaternion_values(state, (seq + 1) & 0xFF, sysid, compid))
        if gps is not None:
            data += encode_hil_gps(gps, (seq + 2) & 0xFF, sysid, compid)
            self._seq = (seq + 3) & 0xFF
        else:
            self._seq = (seq + 2) & 0xFF
        self.time_usec = sensor[0]
        self.datagram = data
        return data

    def reply_to_current(self, msgs: list[HilMessage]) -> HilActuatorControls | None:
        """The first reply among ``msgs`` to the current frame; the others are counted in :attr:`counts`."""
        reply = None
        counts = self.counts
        current = self.time_usec
        for m in msgs:
            if type(m) is HilActuatorControls:
                t = m.time_usec
                if t == current and reply is None:
                    reply = m
                elif t <= current:
                    counts.old_replies += 1
                else:
                    counts.future_replies += 1
            else:
                counts.unexpected += 1
        return reply


class FrameKind(enum.Enum):
    """How :meth:`AutopilotSide.receive` classed a frame."""

    NEW = "new"
    """Later than the last one: run control once and answer."""
    REPEAT = "repeat"
    """The same time as the last one (the simulator timed out and resent it): send the previous reply."""
    RESET = "reset"
    """Time went backwards, or FIELDS_RESET: the simulator was reset; a new frame of a new flight."""


class AutopilotSide:
    """The autopilot's end of the lockstep protocol: frames classed, replies stamped and encoded."""

    def __init__(self, sysid: int, compid: int) -> None:
        self.sysid = sysid
        self.compid = compid
        self.time_usec = -1
        """The last new frame's time (-1 before the first)."""
        self.previous_time_usec = -1
        """The time of the frame before it (what a reset went back from)."""
        self.last_reply: HilActuatorControls | None = None
        self.last_reply_bytes = b""
        self._seq = 0

    def receive(self, time_usec: int, is_reset: bool) -> FrameKind:
        """Class the frame at ``time_usec`` (with FIELDS_RESET when ``is_reset``); a new one becomes current."""
        last = self.time_usec
        if time_usec == last and self.last_reply_bytes:
            return FrameKind.REPEAT
        self.previous_time_usec = last
        self.time_usec = time_usec
        if last >= 0 and (time_usec < last or is_reset):
            return FrameKind.RESET
        return FrameKind.NEW

    def answer(self, reply: HilActuatorControls) -> bytes:
        """Stamp ``reply`` for the current frame, encode it (the next sequence number) and keep both for a
        repeated frame. A reply that cannot be encoded raises the codec's ValueError and is not kept."""
        reply = stamp_reply(reply, self.time_usec)
        seq = self._seq
        buf = encode_hil_actuator_controls(reply, seq, self.sysid, self.compid)
        self._seq = (seq + 1) & 0xFF
        self.last_reply = reply
        self.last_reply_bytes = buf
        return buf

    def fallback(self) -> HilActuatorControls:
        """The previous reply's controls for the current frame (motors off before any): when control failed."""
        prev = self.last_reply
        if prev is None:
            return HilActuatorControls(self.time_usec, _ZERO_CONTROLS, 0, FLAG_LOCKSTEP)
        return HilActuatorControls(self.time_usec, prev.controls, prev.mode, prev.flags | FLAG_LOCKSTEP)
