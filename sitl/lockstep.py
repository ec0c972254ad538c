"""The lockstep server: the plant behind PX4's Simulator MAVLink API, over UDP (ARCHITECTURE.md, "The lockstep link").

One thread, one UDP socket bound to ``127.0.0.1:4560 + N``. The server talks to the first autopilot that
sends it any datagram (a HEARTBEAT will do) and learns its address. Per frame it sends ONE datagram:
HIL_SENSOR + HIL_STATE_QUATERNION (+ HIL_GPS when a fix is due), then waits for the HIL_ACTUATOR_CONTROLS
whose ``time_usec`` equals the frame's time. Only then is the plant stepped by one frame period with
``controls[0..3]`` and the armed bit (``mode & 128``), and the next frame is built.

- A reply to an older frame (a duplicate, a late answer) is dropped and counted: no double step.
- No reply within the wall-clock timeout (``--timeout-ms``): the same datagram is sent again, byte for
  byte, without stepping (counted as a resend). Before the autopilot's first reply (PX4's
  "freewheeling" phase) this means frame 0 is sent at the timeout rate until it answers.
- A stalled autopilot is reported on stderr by address, with how long it has been quiet (after 1 s,
  then every 2 s); its return is reported too. Before any autopilot has sent a packet, the server says
  every 5 s that it is still waiting.
- Restarted autopilot: a datagram from a new address, once the current autopilot has been silent for
  at least ``peer_switch_s`` (1 s), makes the new address the autopilot. The sim owns time (PX4
  semantics); what happens to the flight is ``on_new_peer``: ``"reset"`` (default) puts the plant
  back on the ground at t = 0 and flags the next frame with FIELDS_RESET (bit 31), so the new autopilot
  starts a fresh flight; ``"continue"`` keeps the flight and time and resends the current frame to the
  new address. (A reset is skipped while still at t = 0: nothing has happened yet.) Datagrams from
  other addresses while the autopilot is alive are counted and ignored. An autopilot restarted on
  the *same* address cannot be told apart: it gets the current frame again and the flight goes on.
- Pacing: ``speed`` K paces frames to K x real time (``None``: as fast as the autopilot answers). Pacing
  only delays sends; the flight depends on the replies alone, so a run is bit-identical at any speed.
  After a stall the pace is re-anchored instead of rushing to catch up.
- Malformed or unexpected datagrams are counted and ignored; nothing a peer sends can stop the server.
- :meth:`LockstepServer.request_stop` (from a SIGINT/SIGTERM handler) ends the loop within about two
  timeouts; the socket is closed and the log flushed by :meth:`close`.
"""

from __future__ import annotations

import errno
import logging
import os
import socket
import struct
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

from autopilot.hil.codec import DecodeStats, HilMessage, decode
from autopilot.hil.lockstep import SIM_COMPID, SIM_SYSID, SimSide, plant_commands
from autopilot.hil.records import HilActuatorControls
from autopilot.model.frames import GeoPoint
from sitl.framelog import FrameLog
from sitl.hil_frames import gps_message, sensor_values, state_values
from sitl.physics.plant import PlantState
from sitl.physics.sensors import SensorReadings

log = logging.getLogger("sitl.lockstep")

SIM_PORT_BASE = 4560
"""PX4's simulator port: the server listens on 4560 + instance."""
RECV_BUFFER_BYTES = 65535
STALL_FIRST_REPORT_S = 1.0
STALL_REPORT_INTERVAL_S = 2.0
WAITING_REPORT_INTERVAL_S = 5.0
MAX_PACE_LAG_S = 0.25
"""Behind the paced schedule by more than this (a stall): re-anchor the pace instead of catching up."""

OnNewPeer = Literal["reset", "continue"]
ON_NEW_PEER_CHOICES: tuple[str, ...] = ("reset", "continue")


class PortInUseError(OSError):
    """The UDP port is taken (another simulator instance?)."""

    def __init__(self, host: str, port: int) -> None:
        super().__init__(errno.EADDRINUSE, f"UDP port {port} on {host} is already in use "
                                           f"(another sitl instance? choose --instance N or --port P)")
        self.host = host
        self.port = port


class SteppablePlant(Protocol):
    """What the server needs of :class:`sitl.physics.plant.Plant`."""

    @property
    def time_usec(self) -> int: ...

    @property
    def state(self) -> PlantState: ...

    def sensors(self) -> SensorReadings: ...

    def step(self, commands: Sequence[float], armed: bool, duration_usec: int) -> None: ...

    def reset(self) -> None: ...


@dataclass(frozen=True, slots=True)
class LockstepConfig:
    """How the server runs. Times in wall-clock seconds unless named ``_usec`` (simulated)."""

    host: str = "127.0.0.1"
    port: int = SIM_PORT_BASE
    """0 picks a free port (see :attr:`LockstepServer.address`)."""
    frame_period_usec: int = 2000
    """Simulated time per frame (500 Hz); a whole multiple of the plant's physics period."""
    timeout_s: float = 0.1
    """Resend the current frame when no reply came within this long."""
    speed: float | None = 1.0
    """Pace to this many times real time; None = as fast as possible."""
    max_time_usec: int | None = None
    """Stop once the plant reaches this simulated time."""
    on_new_peer: OnNewPeer = "reset"
    peer_switch_s: float = 1.0
    """A new address takes over once the current autopilot has been silent this long."""

    def __post_init__(self) -> None:
        if not 0 <= self.port <= 65535:
            raise ValueError(f"port must be 0..65535, got {self.port!r}")
        if self.frame_period_usec <= 0:
            raise ValueError(f"frame_period_usec must be > 0, got {self.frame_period_usec!r}")
        if not self.timeout_s > 0.0:
            raise ValueError(f"timeout_s must be > 0, got {self.timeout_s!r}")
        if self.speed is not None and not self.speed > 0.0:
            raise ValueError(f"speed must be > 0 (or None for max), got {self.speed!r}")
        if self.max_time_usec is not None and self.max_time_usec <= 0:
            raise ValueError(f"max_time_usec must be > 0, got {self.max_time_usec!r}")
        if self.on_new_peer not in ON_NEW_PEER_CHOICES:
            raise ValueError(f"on_new_peer must be one of {ON_NEW_PEER_CHOICES}, got {self.on_new_peer!r}")
        if not self.peer_switch_s >= 0.0:
            raise ValueError(f"peer_switch_s must be >= 0, got {self.peer_switch_s!r}")


@dataclass(slots=True)
class LockstepStats:
    """Counters of one run (mutable). Replies not taken (old, future, other messages) are counted in the
    protocol's :class:`~autopilot.hil.lockstep.ReplyCounts`; malformed frames, other message ids and garbage
    in the server's :class:`~autopilot.hil.codec.DecodeStats`."""

    frames: int = 0
    """Frames stepped (replies accepted)."""
    sends: int = 0
    """Datagrams sent, resends included."""
    resends: int = 0
    foreign: int = 0
    """Datagrams from an address other than the autopilot's: ignored."""
    bad_commands: int = 0
    """Replies whose controls[0..3] held NaN or infinity (read as 0: motor stopped)."""
    peer_changes: int = 0
    resets: int = 0
    send_errors: int = 0


def _fmt_addr(addr: tuple[str, int] | None) -> str:
    return "nobody" if addr is None else f"{addr[0]}:{addr[1]}"


def pin_to_cpu(cpu: int) -> None:
    """Pin this process to one CPU (``os.sched_setaffinity``); raises ValueError naming the CPU."""
    available = sorted(os.sched_getaffinity(0))
    if cpu not in available:
        raise ValueError(f"--pin-cpu {cpu}: not one of the CPUs this process may use {available}")
    os.sched_setaffinity(0, {cpu})


class LockstepServer:
    """Serves one plant to one autopilot in lockstep. Create, :meth:`run`, :meth:`close` (or ``with``)."""

    def __init__(self, plant: SteppablePlant, home: GeoPoint, config: LockstepConfig,
                 frame_log: FrameLog | None = None) -> None:
        self.plant = plant
        self.home = home
        self.config = config
        self.frame_log = frame_log
        self.stats = LockstepStats()
        self.decode_stats = DecodeStats()
        self.peer: tuple[str, int] | None = None
        self.protocol = SimSide(SIM_SYSID, SIM_COMPID)
        """The lockstep protocol's simulator end: frame encoding, the reset flag, reply matching."""
        self._stop = False
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((config.host, config.port))
        except OSError as exc:
            self._sock.close()
            if exc.errno == errno.EADDRINUSE:
                raise PortInUseError(config.host, config.port) from exc
            raise OSError(exc.errno, f"cannot listen on UDP {config.host}:{config.port}: {exc.strerror}") from exc
        sec, frac = divmod(config.timeout_s, 1.0)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                              struct.pack("ll", int(sec), max(1, int(round(frac * 1e6)))))
        self.address: tuple[str, int] = self._sock.getsockname()
        # the current frame (its time and bytes are the protocol's)
        self._readings: SensorReadings | None = None
        self._state: PlantState | None = None
        # wall-clock bookkeeping of the loop (time.monotonic seconds)
        self._last_heard = 0.0
        """Last datagram from the autopilot."""
        self._frame_started = 0.0
        """First send of the current frame."""
        self._sent_at = 0.0
        """Last send of the current frame."""
        self._next_report = 0.0
        self._stalled = False
        self._answered_once = False
        """The current autopilot has answered at least one frame."""
        self._pace_anchor = (0.0, 0)
        """(wall time, frame time in us) that pacing counts from."""

    # ---- control ------------------------------------------------------------------------------------
    def request_stop(self) -> None:
        """Ask :meth:`run` to return (safe from a signal handler)."""
        self._stop = True

    def close(self) -> None:
        """Close the socket and the frame log (idempotent)."""
        self._sock.close()
        if self.frame_log is not None:
            self.frame_log.close()

    def __enter__(self) -> LockstepServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- frames -------------------------------------------------------------------------------------
    @property
    def _frame_time_usec(self) -> int:
        return self.protocol.time_usec

    def _build_frame(self) -> None:
        """Sample the sensors (once per frame) and encode the frame's datagram.

        Encoded straight from :mod:`sitl.hil_frames`' field values (the same conversion as
        :func:`~sitl.hil_frames.build_frame`, without building the frozen records: the same bytes, faster).
        """
        plant = self.plant
        readings = plant.sensors()
        state = plant.state
        gps = readings.gps
        self.protocol.encode_frame(sensor_values(readings, False), state_values(state, readings.time_usec, self.home),
                                   gps_message(gps) if gps is not None else None)
        self._readings = readings
        self._state = state

    def _reset_plant(self) -> None:
        self.plant.reset()
        self.stats.resets += 1
        self.protocol.request_reset()
        self._build_frame()
        log.info("plant reset: simulated time starts again at 0 (next frame flagged FIELDS_RESET)")

    def _send(self) -> None:
        assert self.peer is not None
        try:
            self._sock.sendto(self.protocol.datagram, self.peer)
        except OSError as exc:
            self.stats.send_errors += 1
            log.debug("send to %s failed: %s", _fmt_addr(self.peer), exc)
        self.stats.sends += 1

    # ---- the loop -----------------------------------------------------------------------------------
    def _wait_for_peer(self) -> bool:
        """Block until some address sends a datagram; it becomes the autopilot. False if stopped."""
        log.info("listening on UDP %s; waiting for an autopilot", _fmt_addr(self.address))
        started = time.monotonic()
        next_report = started + WAITING_REPORT_INTERVAL_S
        while not self._stop:
            try:
                data, addr = self._sock.recvfrom(RECV_BUFFER_BYTES)
            except (BlockingIOError, TimeoutError):
                now = time.monotonic()
                if now >= next_report:
                    log.warning("still waiting for an autopilot on UDP %s (nothing received for %.0f s)",
                                _fmt_addr(self.address), now - started)
                    next_report = now + WAITING_REPORT_INTERVAL_S
                continue
            self.peer = addr
            log.info("autopilot at %s", _fmt_addr(addr))
            self.protocol.reply_to_current(decode(data, self.decode_stats))
            return True
        return False

    def run(self) -> str:
        """Serve until stopped or ``max_time_usec``; returns why it stopped ("stopped" or "max-time")."""
        if not self._wait_for_peer():
            return "stopped"
        sock = self._sock
        ds = self.decode_stats
        monotonic = time.monotonic
        self._build_frame()
        now = monotonic()
        self._last_heard = now
        self._pace_anchor = (now, self._frame_time_usec)
        self._start_frame(now)
        while not self._stop:
            try:
                data, addr = sock.recvfrom(RECV_BUFFER_BYTES)
            except (BlockingIOError, TimeoutError):  # SO_RCVTIMEO expired: nothing for timeout_s
                self._on_no_reply(monotonic())
                continue
            now = monotonic()
            if addr != self.peer:
                self._on_foreign(addr, data, now)
                continue
            self._last_heard = now
            reply = self.protocol.reply_to_current(decode(data, ds))
            if reply is None:
                self._on_no_reply(now)
                continue
            if self._step(reply, now):
                return "max-time"
            self._build_frame()
            self._start_frame(self._pace())
        return "stopped"

    def _start_frame(self, now: float) -> None:
        """First send of a new frame (or of the current one to a new autopilot)."""
        self._frame_started = self._sent_at = now
        self._next_report = now + STALL_FIRST_REPORT_S
        self._send()

    def _on_no_reply(self, now: float) -> None:
        """No reply to the current frame yet: resend it once the timeout has passed; report a stall."""
        if now - self._sent_at < self.config.timeout_s:
            return
        if now >= self._next_report:
            self._report_stall(now - self._last_heard, now - self._frame_started)
            self._stalled = True
            self._next_report = now + STALL_REPORT_INTERVAL_S
        self.stats.resends += 1
        self._sent_at = now
        self._send()

    def _on_foreign(self, addr: tuple[str, int], data: bytes, now: float) -> None:
        """A datagram from another address: a restarted autopilot once ours has been silent, else ignored."""
        if now - self._last_heard < self.config.peer_switch_s:
            self.stats.foreign += 1
            self._on_no_reply(now)
            return
        self._switch_peer(addr, decode(data, self.decode_stats))
        now = time.monotonic()
        self._last_heard = now
        self._pace_anchor = (now, self._frame_time_usec)
        self._stalled = False
        self._answered_once = False
        self._start_frame(now)

    def _step(self, reply: HilActuatorControls, now: float) -> bool:
        """Log the frame and step the plant with the reply's commands; True when max_time is reached."""
        if self._stalled:
            log.warning("autopilot at %s answered again after %.1f s; going on from t=%.3f s",
                        _fmt_addr(self.peer), now - self._frame_started, self._frame_time_usec / 1e6)
            self._stalled = False
        self._answered_once = True
        commands, armed, finite = plant_commands(reply)
        if self.frame_log is not None:
            assert self._state is not None and self._readings is not None
            self.frame_log.write(self._state, self._readings, reply.controls, armed, self.protocol.frame_is_reset)
        if not finite:  # NaN/inf commands (PX4 sends NaN for a stopped motor): read as 0
            self.stats.bad_commands += 1
        plant = self.plant
        plant.step(commands, armed, self.config.frame_period_usec)
        self.stats.frames += 1
        max_time = self.config.max_time_usec
        return max_time is not None and plant.time_usec >= max_time

    def _pace(self) -> float:
        """Wait until the current frame is due at ``speed`` x real time; returns the wall time now."""
        now = time.monotonic()
        speed = self.config.speed
        if speed is None:
            return now
        anchor_wall, anchor_usec = self._pace_anchor
        target = anchor_wall + (self._frame_time_usec - anchor_usec) / (speed * 1e6)
        if target > now:
            time.sleep(target - now)
            return time.monotonic()
        if now - target > MAX_PACE_LAG_S:  # after a stall: re-anchor rather than rush to catch up
            self._pace_anchor = (now, self._frame_time_usec)
        return now

    def _switch_peer(self, addr: tuple[str, int], msgs: list[HilMessage]) -> None:
        old = self.peer
        self.peer = addr
        self.stats.peer_changes += 1
        self.protocol.counts.unexpected += sum(1 for m in msgs if type(m) is not HilActuatorControls)
        if self.config.on_new_peer == "reset" and self.plant.time_usec > 0:
            log.warning("new autopilot at %s (%s went silent): resetting the plant", _fmt_addr(addr), _fmt_addr(old))
            self._reset_plant()
        else:
            log.warning("new autopilot at %s (%s went silent): continuing at t=%.3f s", _fmt_addr(addr),
                        _fmt_addr(old), self._frame_time_usec / 1e6)

    def _report_stall(self, silent_s: float, unanswered_s: float) -> None:
        peer = _fmt_addr(self.peer)
        t = self._frame_time_usec / 1e6
        if not self._answered_once:
            log.warning("autopilot at %s has not answered the first frame for %.1f s (silent for %.1f s), "
                        "resending frame t=%.3f s", peer, unanswered_s, silent_s, t)
        elif silent_s >= self.config.timeout_s:
            log.warning("autopilot at %s silent for %.1f s, resending frame t=%.3f s", peer, silent_s, t)
        else:
            log.warning("autopilot at %s sends but has not answered frame t=%.3f s for %.1f s, resending", peer, t,
                        unanswered_s)

    def summary(self) -> str:
        """One line of counters for the end of a run."""
        st, ds, rc = self.stats, self.decode_stats, self.protocol.counts
        return (f"t={self.plant.time_usec / 1e6:.3f} s, {st.frames} frames, {st.resends} resends, "
                f"{rc.old_replies} old replies dropped, {rc.future_replies} future replies ignored, "
                f"{ds.malformed + (1 if ds.garbage_bytes else 0)} malformed, {ds.unknown_id + rc.unexpected} other "
                f"messages ignored, {st.foreign} foreign datagrams, {st.peer_changes} autopilot changes, "
                f"{st.resets} resets")
