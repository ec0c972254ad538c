"""The lockstep link to the simulator (PX4's Simulator MAVLink API over UDP; ARCHITECTURE.md, lockstep link).

The simulator sends one datagram per frame: HIL_SENSOR + HIL_STATE_QUATERNION (+ HIL_GPS at the GPS
rate). :class:`SimLink` answers every frame with exactly one HIL_ACTUATOR_CONTROLS:

- a new frame (``time_usec`` later than the last one) runs the flight core once (``step(frame)``) and
  sends its reply, with ``time_usec`` echoing the frame and ``flags`` bit 0 (lockstep) set;
- a repeated frame (the same ``time_usec``: the simulator timed out waiting and sent it again) gets the
  previous reply again, byte for byte, without running control;
- a frame whose time goes backwards, or with ``fields_updated`` bit 31, means the simulator was reset:
  it is logged and passed to the core, which resets its flight state (AutopilotCore.step).

Until frames arrive, and whenever the simulator has gone quiet, the link sends a HEARTBEAT to the
simulator's address every ``hello_interval_s`` (wall clock) so that a starting or restarted simulator
learns where the autopilot is (PX4 does the same). A simulator quiet for longer than
``stall_timeout_s`` while frames were flowing is reported through ``report`` (the loop turns it into a
STATUSTEXT and a log line) with how long it has been quiet, again every ``report_interval_s``, and once
more when frames resume.

The lockstep rules (new, repeated and reset frames; the reply stamped with the frame's time and the lockstep
flag, and kept for a repeat) are :class:`autopilot.hil.lockstep.AutopilotSide`'s, the protocol object the
in-process runner uses too; this module adds the socket, the wall clock and the reports. The per-frame path
uses :mod:`autopilot.hil.codec` (no pymavlink) and a connected UDP socket: one ``recv`` and one ``send`` per frame.
"""

from __future__ import annotations

import contextlib
import logging
import socket
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.hil.codec import DecodeStats, decode_frame
from autopilot.hil.lockstep import AutopilotSide, FrameKind
from autopilot.hil.records import HilActuatorControls, HilGps, SimFrame

log = logging.getLogger(__name__)

ReportFn = Callable[[int, str], None]
"""``report(severity, text)``: severity is a MAV_SEVERITY value."""

SEVERITY_CRITICAL = mavlink2.MAV_SEVERITY_CRITICAL
SEVERITY_WARNING = mavlink2.MAV_SEVERITY_WARNING
SEVERITY_NOTICE = mavlink2.MAV_SEVERITY_NOTICE
SEVERITY_INFO = mavlink2.MAV_SEVERITY_INFO

_RECV_BUFFER_BYTES = 1 << 20
_MAX_DATAGRAM = 65535


@dataclass(slots=True)
class SimLinkStats:
    """Counters of the simulator link (mutable; read by telemetry and benchmarks)."""

    datagrams: int = 0
    frames: int = 0
    """New frames: the core ran once for each."""
    repeats: int = 0
    """Repeated frames answered with the previous reply."""
    resets: int = 0
    incomplete: int = 0
    """Datagrams without both HIL_SENSOR and HIL_STATE_QUATERNION (not answered)."""
    send_errors: int = 0
    core_errors: int = 0
    """Frames on which the core raised; answered with the previous controls."""
    decode: DecodeStats = field(default_factory=DecodeStats)


class SimLink:
    """The autopilot's end of the lockstep link; owned and driven by the loop (one thread).

    ``step`` is :meth:`autopilot.flight.core.AutopilotCore.step`. ``now`` arguments are wall-clock seconds
    (``time.monotonic()``), used only for the hello heartbeat and stall detection.
    """

    def __init__(
        self,
        sim_address: tuple[str, int],
        step: Callable[[SimFrame], HilActuatorControls],
        sysid: int,
        compid: int,
        report: ReportFn,
        now: float,
        stall_timeout_s: float = 1.0,
        hello_interval_s: float = 0.5,
        report_interval_s: float = 5.0,
    ) -> None:
        if stall_timeout_s <= 0.0 or hello_interval_s <= 0.0 or report_interval_s <= 0.0:
            raise ValueError(f"sim link timeouts must be > 0, got stall_timeout_s={stall_timeout_s}, "
                             f"hello_interval_s={hello_interval_s}, report_interval_s={report_interval_s}")
        self.address = sim_address
        self.name = f"simulator {sim_address[0]}:{sim_address[1]}"
        self._step = step
        self._sysid = sysid
        self._compid = compid
        self._report = report
        self.stall_timeout_s = stall_timeout_s
        self.hello_interval_s = hello_interval_s
        self.report_interval_s = report_interval_s
        self.stats = SimLinkStats()

        infos = socket.getaddrinfo(sim_address[0], sim_address[1], type=socket.SOCK_DGRAM)
        family, _, _, _, sockaddr = infos[0]
        self._sock = socket.socket(family, socket.SOCK_DGRAM)
        with contextlib.suppress(OSError):  # some kernels cap it; the default is fine
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _RECV_BUFFER_BYTES)
        self._sock.setblocking(False)
        self._sock.connect(sockaddr)  # frames only from the simulator; one send() per reply

        self.protocol = AutopilotSide(sysid, compid)
        """The lockstep protocol's autopilot end: repeated frames, resets, reply stamping and encoding."""
        self._hello_mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.last_frame: SimFrame | None = None
        """The last new frame (its time is the autopilot's time)."""
        self.last_gps: HilGps | None = None
        """The last HIL_GPS received (GPS_RAW_INT is built from it)."""

        self._started_wall = now
        self._last_frame_wall: float | None = None
        self._next_hello = now
        self._stalled = False
        self._next_report = now + report_interval_s
        self._incomplete_logged = False
        self._core_error_report_wall = -1e9

    # ---- I/O ---------------------------------------------------------------------------------
    def fileno(self) -> int:
        return self._sock.fileno()

    def close(self) -> None:
        self._sock.close()

    @property
    def has_frames(self) -> bool:
        return self.last_frame is not None

    def alive(self, now: float) -> bool:
        """Frames arrived within ``stall_timeout_s`` (wall clock)."""
        return self._last_frame_wall is not None and now - self._last_frame_wall <= self.stall_timeout_s

    def quiet_for_s(self, now: float) -> float:
        """Wall-clock seconds since the last frame (since start if none arrived)."""
        ref = self._last_frame_wall if self._last_frame_wall is not None else self._started_wall
        return now - ref

    def on_readable(self, now: float) -> bool:
        """Read one datagram and answer it; returns True if it was a frame (new or repeated)."""
        try:
            data = self._sock.recv(_MAX_DATAGRAM)
        except (BlockingIOError, InterruptedError):
            return False
        except ConnectionRefusedError:
            return False  # ICMP port unreachable from a hello: no simulator there (yet)
        except OSError as exc:
            log.warning("%s: receive failed: %s", self.name, exc)
            return False
        stats = self.stats
        stats.datagrams += 1
        frame = decode_frame(data, stats.decode)
        if frame is None:
            stats.incomplete += 1
            if not self._incomplete_logged:
                self._incomplete_logged = True
                log.warning("%s: a datagram without both HIL_SENSOR and HIL_STATE_QUATERNION was ignored "
                            "(further ones are only counted)", self.name)
            return False
        self._on_frame(frame, now)
        return True

    def _on_frame(self, frame: SimFrame, now: float) -> None:
        """Answer one frame: the previous reply to a repeat, else run the core once and send its reply."""
        if frame.gps is not None:
            self.last_gps = frame.gps
        self._note_frame_arrival(frame, now)
        protocol = self.protocol
        kind = protocol.receive(frame.time_usec, frame.is_reset)
        if kind is FrameKind.REPEAT:
            self.stats.repeats += 1
            self._send(protocol.last_reply_bytes)
            return
        if kind is FrameKind.RESET:
            self.stats.resets += 1
            why = "FIELDS_RESET" if frame.is_reset else "time went backwards"
            self._report(SEVERITY_NOTICE, f"{self.name} reset ({why}: t {protocol.previous_time_usec * 1e-6:.3f} s "
                                          f"-> {frame.time_usec * 1e-6:.3f} s); flight state reset")
        self.last_frame = frame
        self.stats.frames += 1
        try:
            reply = self._step(frame)
        except Exception:
            reply = self._fallback_reply(now)
        try:
            buf = protocol.answer(reply)
        except Exception:  # a reply the codec cannot carry: never a crash of the flying process
            log.exception("%s: cannot encode the reply %r", self.name, reply)
            buf = protocol.answer(self._fallback_reply(now))
        self._send(buf)

    def _note_frame_arrival(self, frame: SimFrame, now: float) -> None:
        """Wall-clock bookkeeping of a frame's arrival: the first one logged, frames resuming reported."""
        if self._stalled:
            self._stalled = False
            quiet = now - (self._last_frame_wall if self._last_frame_wall is not None else now)
            self._report(SEVERITY_INFO, f"{self.name}: frames resumed after {quiet:.1f} s")
        elif self._last_frame_wall is None:
            log.info("%s: first frame (t=%.3f s)", self.name, frame.time_usec * 1e-6)
        self._last_frame_wall = now

    def _fallback_reply(self, now: float) -> HilActuatorControls:
        """The previous controls re-stamped (or motors off): used when the core raised on a frame."""
        self.stats.core_errors += 1
        t = self.protocol.time_usec
        if now - self._core_error_report_wall >= self.report_interval_s:
            self._core_error_report_wall = now
            log.exception("flight core failed on the frame at t=%.3f s (%d failures so far); holding the "
                          "previous motor commands", t * 1e-6, self.stats.core_errors)
            self._report(SEVERITY_CRITICAL, f"flight core error at t={t * 1e-6:.3f} s")
        return self.protocol.fallback()

    def _send(self, buf: bytes) -> None:
        try:
            self._sock.send(buf)
        except OSError:
            self.stats.send_errors += 1

    # ---- wall-clock housekeeping (called by the loop a few hundred times a second at most) -----
    def poll(self, now: float) -> None:
        """Hello heartbeats while the simulator is quiet; stall reports."""
        last = self._last_frame_wall
        quiet = now - (last if last is not None else self._started_wall)
        if (last is None or quiet >= self.hello_interval_s) and now >= self._next_hello:
            self._next_hello = now + self.hello_interval_s
            self._send_hello()
        if last is None:
            if now >= self._next_report:
                self._next_report = now + self.report_interval_s
                self._report(SEVERITY_WARNING, f"{self.name}: no frames yet, waiting for {quiet:.0f} s")
            return
        if not self._stalled and quiet > self.stall_timeout_s:
            self._stalled = True
            self._next_report = now + self.report_interval_s
            self._report(SEVERITY_WARNING, f"{self.name} quiet for {quiet:.1f} s (last frame t="
                                           f"{self.protocol.time_usec * 1e-6:.3f} s); serving ground stations")
        elif self._stalled and now >= self._next_report:
            self._next_report = now + self.report_interval_s
            self._report(SEVERITY_WARNING, f"{self.name} quiet for {quiet:.0f} s")

    def _send_hello(self) -> None:
        mav = self._hello_mav
        msg = mav.heartbeat_encode(mavlink2.MAV_TYPE_QUADROTOR, mavlink2.MAV_AUTOPILOT_GENERIC,
                                   mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0, mavlink2.MAV_STATE_STANDBY)
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        self._send(buf)
