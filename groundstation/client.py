"""The MAVLink client: one vehicle over a pymavlink connection, from the ground station's side of each protocol.

:class:`VehicleClient` connects with a pymavlink connection string, identifies the vehicle by its HEARTBEAT
(component 1, the autopilot; the system id comes from it), sends its own GCS HEARTBEAT at 1 Hz, keeps the
vehicle's telemetry in a :class:`~groundstation.telemetry.TelemetryTracker`, and runs the protocols:

  - commands (COMMAND_LONG / COMMAND_INT): resend after :data:`COMMAND_TIMEOUT_S` with ``confirmation``
    incremented, :data:`COMMAND_ATTEMPTS` sends in all; IN_PROGRESS extends the wait; the COMMAND_ACK's
    MAV_RESULT decides (mavlink.io command protocol);
  - missions (mavlink.io mission protocol): upload answers MISSION_REQUEST_INT (and legacy MISSION_REQUEST) until
    MISSION_ACK, resending MISSION_COUNT or the last item when the vehicle goes quiet; download requests items
    with MISSION_REQUEST_INT, several at once; clear; start;
  - parameters (mavlink.io parameter protocol): list (re-requesting missing indices), get by name, set with
    the echo checked;
  - mission and parameter timeouts follow the link's measured round trip and retries are generous (lossy radio
    links): :mod:`groundstation.transfer`; ``last_transfer`` says how many retries a transfer needed;
  - HOME_POSITION and other messages on request (MAV_CMD_REQUEST_MESSAGE), stream rates (SET_MESSAGE_INTERVAL).

Failures raise :class:`ClientError` subclasses: :class:`LinkError` (no vehicle), :class:`RefusedError` (the
vehicle said no: the MAV_RESULT or MAV_MISSION_RESULT name is in the message), :class:`ProtocolTimeoutError`.
All timeouts are wall-clock (ARCHITECTURE.md, Time: what faces ground stations runs on the wall clock).

This is an I/O shell (sockets and clocks). It speaks MAVLink 2 only (``MAVLINK20`` is set before pymavlink loads)
and imports neither ``autopilot`` nor ``sitl``.
"""

from __future__ import annotations

import math
import os
import struct
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, BinaryIO, TypeVar

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402  (after MAVLINK20 is set)
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

from groundstation import modes  # noqa: E402
from groundstation.missionfile import GLOBAL_FRAMES, LOCAL_FRAMES, MissionItem, from_int_xy, to_int_xy  # noqa: E402
from groundstation.paramfile import (  # noqa: E402
    MAV_PARAM_TYPE_REAL32,
    ParamValue,
    check_name,
    decode_value,
    encode_value,
    values_equal,
)
from groundstation.rtt import RttEstimator  # noqa: E402
from groundstation.telemetry import Home, TelemetryTracker, VehicleSnapshot  # noqa: E402
from groundstation.transfer import TransferStats  # noqa: E402

SERVER_PORT_BASE = 5760
"""The autopilot's server port for instance 0; instance N uses 5760 + 10*N (ARCHITECTURE.md)."""
GCS_SYSID = 255
GCS_COMPID = 190  # MAV_COMP_ID_MISSIONPLANNER
HEARTBEAT_PERIOD_S = 1.0
HEARTBEAT_REQUEST_PERIOD_S = 0.5
COMMAND_TIMEOUT_S = 1.0
COMMAND_ATTEMPTS = 5
IN_PROGRESS_TIMEOUT_S = 10.0
MISSION_ITEM_TIMEOUT_S = 0.25
"""The first retransmission timeout of a link, before any round trip is measured (mavlink.io: 250 ms per item)."""

MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_DO_REPOSITION = 192
MAV_CMD_MISSION_START = 300
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_GET_HOME_POSITION = 410
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
MAV_RESULT_ACCEPTED = 0
MAV_RESULT_IN_PROGRESS = 5
MAV_RESULT_UNSUPPORTED = 3
MAV_MISSION_ACCEPTED = 0
MAV_MISSION_OPERATION_CANCELLED = 15
MAV_MISSION_TYPE_MISSION = 0
MAV_MISSION_TYPE_FENCE = 1
MAV_MISSION_TYPE_RALLY = 2
MAV_DO_REPOSITION_FLAGS_CHANGE_MODE = 1
DISARM_FORCE_MAGIC = 21196
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6


def default_url(instance: int = 0) -> str:
    """The autopilot's server port of instance N: ``udpout:127.0.0.1:5760+10N``."""
    return f"udpout:127.0.0.1:{SERVER_PORT_BASE + 10 * instance}"


def result_name(result: int) -> str:
    entry = mavlink2.enums["MAV_RESULT"].get(result)
    return entry.name if entry is not None else f"MAV_RESULT({result})"


def mission_result_name(result: int) -> str:
    entry = mavlink2.enums["MAV_MISSION_RESULT"].get(result)
    return entry.name if entry is not None else f"MAV_MISSION_RESULT({result})"


def command_name(command: int) -> str:
    entry = mavlink2.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"MAV_CMD({command})"


class ClientError(Exception):
    """A failure the CLI reports with exit code 1 (the vehicle refused, or did not answer)."""


class LinkError(ClientError):
    """No vehicle on the connection."""


class RefusedError(ClientError):
    """The vehicle answered no; ``result`` is its MAV_RESULT / MAV_MISSION_RESULT."""

    def __init__(self, message: str, result: int | None = None, seq: int | None = None) -> None:
        super().__init__(message)
        self.result = result
        self.seq = seq


class ProtocolTimeoutError(ClientError):
    """The vehicle stopped answering within the protocol's retries."""


@dataclass(frozen=True)
class VehicleIdentity:
    sysid: int
    compid: int
    autopilot: int
    vehicle_type: int

    @property
    def is_ardupilot(self) -> bool:
        return self.autopilot == modes.MAV_AUTOPILOT_ARDUPILOTMEGA

    @property
    def is_px4(self) -> bool:
        return self.autopilot == modes.MAV_AUTOPILOT_PX4


@dataclass(frozen=True)
class CommandAck:
    command: int
    result: int
    progress: int = 0
    result_param2: int = 0

    @property
    def accepted(self) -> bool:
        return self.result == MAV_RESULT_ACCEPTED

    @property
    def result_name(self) -> str:
        return result_name(self.result)


def _text_of(statustext: Any) -> str:
    text = statustext.text
    if not isinstance(text, str):
        text = bytes(text).decode("ascii", "replace")
    return text.rstrip("\0")


def ardupilot_mode_table(vehicle_type: int) -> dict[int, str] | None:
    table = mavutil.mode_mapping_bynumber(vehicle_type)
    return dict(table) if table else None


_L = TypeVar("_L", bound="_Link")


class _Link:
    """The link part of :class:`VehicleClient`: connection, receive loop, identity."""

    def __init__(self, url: str, *, sysid: int | None = None, tlog: str | os.PathLike[str] | None = None,
                 source_system: int = GCS_SYSID, source_component: int = GCS_COMPID) -> None:
        self.url = url
        try:
            self.conn = mavutil.mavlink_connection(url, source_system=source_system,
                                                   source_component=source_component, dialect="common")
        except (OSError, ValueError) as exc:
            raise LinkError(f"cannot open {url}: {exc}") from exc
        self.mav = self.conn.mav
        self.sysid: int | None = sysid
        self.compid = 1
        self.identity: VehicleIdentity | None = None
        self.tracker = TelemetryTracker(sysid=None, mode_table=ardupilot_mode_table)
        self._last_heartbeat_sent = -math.inf
        self._tlog: BinaryIO | None = open(tlog, "wb") if tlog is not None else None  # noqa: SIM115
        self.message_hooks: list[Callable[[Any], None]] = []
        self.rtt = RttEstimator(initial_rto_s=MISSION_ITEM_TIMEOUT_S)
        """The link's round-trip estimate, shared by the mission and parameter transfers."""
        self.last_rx_s = time.monotonic()
        """When the last message from the vehicle arrived (wall clock)."""
        self.last_transfer: TransferStats | None = None
        """How the last mission or parameter transfer went (retries, RTT), for the CLI to print."""

    # ---------------------------------------------------------------- link

    def close(self) -> None:
        if self._tlog is not None:
            self._tlog.close()
            self._tlog = None
        self.conn.close()

    def __enter__(self: _L) -> _L:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _send_heartbeat_if_due(self) -> None:
        now = time.monotonic()
        if now - self._last_heartbeat_sent >= HEARTBEAT_PERIOD_S:
            self._last_heartbeat_sent = now
            self.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                    mavlink2.MAV_STATE_ACTIVE)

    def recv(self, timeout_s: float) -> Any | None:
        """The next message from the vehicle (other systems' messages are dropped), or None after ``timeout_s``.

        Every message is logged to the tlog, fed to the telemetry tracker and the :attr:`message_hooks`.
        """
        deadline = time.monotonic() + max(0.0, timeout_s)
        while True:
            self._send_heartbeat_if_due()
            msg = self.conn.recv_msg()
            if msg is None:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                wait = min(remaining, HEARTBEAT_PERIOD_S - (time.monotonic() - self._last_heartbeat_sent), 0.5)
                self.conn.select(max(wait, 0.0))
                continue
            if msg.get_type() == "BAD_DATA":
                continue
            if self._tlog is not None:
                usec = int(time.time() * 1e6) & ~3
                self._tlog.write(struct.pack(">Q", usec) + msg.get_msgbuf())
            if self.sysid is not None:
                if msg.get_srcSystem() != self.sysid:
                    continue
                self.last_rx_s = time.monotonic()
                self.tracker.update(msg, time.monotonic())
                for hook in self.message_hooks:
                    hook(msg)
            return msg

    def wait_for(self, match: Callable[[Any], bool], timeout_s: float) -> Any | None:
        """The first message for which ``match`` is true within ``timeout_s``, or None."""
        deadline = time.monotonic() + timeout_s
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            msg = self.recv(remaining)
            if msg is not None and match(msg):
                return msg

    def pump(self, duration_s: float) -> None:
        """Receive (and keep telemetry current) for ``duration_s``."""
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline:
            self.recv(deadline - time.monotonic())

    def connect(self, timeout_s: float = 5.0) -> VehicleIdentity:
        """Wait for the vehicle's HEARTBEAT (component 1, not a GCS); our heartbeat goes out first, so a
        ``udpout`` server learns this peer. LinkError after ``timeout_s``."""

        sysid_filter = self.sysid
        self.sysid = None  # accept every system while looking; is_vehicle filters

        def is_vehicle(m: Any) -> bool:
            return (m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1
                    and m.type != mavlink2.MAV_TYPE_GCS and m.autopilot != mavlink2.MAV_AUTOPILOT_INVALID
                    and (sysid_filter is None or m.get_srcSystem() == sysid_filter))

        deadline = time.monotonic() + timeout_s
        hb = None
        next_request = time.monotonic()
        while hb is None:
            now = time.monotonic()
            if now >= next_request:
                # our heartbeat (so a server endpoint learns this peer), then REQUEST_MESSAGE(HEARTBEAT) to all:
                # a vehicle that implements it answers at once instead of at its next 1 Hz heartbeat
                self._send_heartbeat_if_due()
                self.mav.command_long_send(sysid_filter or 0, 0, MAV_CMD_REQUEST_MESSAGE, 0,
                                           float(mavlink2.MAVLINK_MSG_ID_HEARTBEAT), 0, 0, 0, 0, 0, 0)
                next_request = now + HEARTBEAT_REQUEST_PERIOD_S
            remaining = deadline - now
            if remaining <= 0:
                which = f"system {sysid_filter}" if sysid_filter is not None else "a vehicle"
                raise LinkError(f"no heartbeat from {which} on {self.url} within {timeout_s:g} s "
                                "(is the autopilot running? see `python -m groundstation launch`)")
            msg = self.recv(min(remaining, max(0.0, next_request - time.monotonic())))
            if msg is not None and is_vehicle(msg):
                hb = msg
        self.sysid = hb.get_srcSystem()
        self.compid = hb.get_srcComponent()
        self.tracker.sysid = self.sysid
        self.tracker.update(hb, time.monotonic())
        self.identity = VehicleIdentity(self.sysid, self.compid, hb.autopilot, hb.type)
        return self.identity

    @property
    def snapshot(self) -> VehicleSnapshot:
        return self.tracker.snapshot(time.monotonic())

    def _require_identity(self) -> VehicleIdentity:
        if self.identity is None or self.sysid is None:
            raise LinkError("not connected: call connect() first")
        return self.identity

    def _addressed_to_us(self, msg: Any) -> bool:
        target = getattr(msg, "target_system", 0)
        return target in (0, self.mav.srcSystem)


class _Commands(_Link):
    """The command part of :class:`VehicleClient`: COMMAND_LONG/COMMAND_INT with retries, modes, home."""


    def _reserved(self) -> float:
        """What an unused command param carries: NaN ("default") for PX4/GENERIC, 0 for ArduPilot (as MAVSDK)."""
        ident = self._require_identity()
        return 0.0 if ident.is_ardupilot else math.nan

    def command_long(self, command: int, params: Sequence[float] = (), *, timeout_s: float = COMMAND_TIMEOUT_S,
                     attempts: int = COMMAND_ATTEMPTS) -> CommandAck:
        """Send COMMAND_LONG until its COMMAND_ACK arrives; unused params are :meth:`_reserved`."""
        ident = self._require_identity()
        full = list(params) + [self._reserved()] * (7 - len(params))

        def send(confirmation: int) -> None:
            self.mav.command_long_send(ident.sysid, ident.compid, command, confirmation, *full)

        return self._command(command, send, timeout_s, attempts)

    def command_int(self, command: int, frame: int, params: Sequence[float], x: int, y: int, z: float, *,
                    timeout_s: float = COMMAND_TIMEOUT_S, attempts: int = COMMAND_ATTEMPTS) -> CommandAck:
        """Send COMMAND_INT (params 1-4, x/y as integers, z) until its COMMAND_ACK arrives.

        COMMAND_INT has no confirmation field, so a resend is the same message (the vehicle must be idempotent).
        """
        ident = self._require_identity()
        full = list(params) + [self._reserved()] * (4 - len(params))

        def send(_confirmation: int) -> None:
            self.mav.command_int_send(ident.sysid, ident.compid, frame, command, 0, 0, *full, x, y, z)

        return self._command(command, send, timeout_s, attempts)

    def _command(self, command: int, send: Callable[[int], None], timeout_s: float, attempts: int) -> CommandAck:
        def is_ack(m: Any) -> bool:
            return m.get_type() == "COMMAND_ACK" and m.command == command and self._addressed_to_us(m)

        for confirmation in range(attempts):
            send(confirmation)
            deadline = time.monotonic() + timeout_s
            while True:
                ack = self.wait_for(is_ack, deadline - time.monotonic())
                if ack is None:
                    break
                if ack.result == MAV_RESULT_IN_PROGRESS:
                    deadline = time.monotonic() + IN_PROGRESS_TIMEOUT_S
                    continue
                return CommandAck(command, ack.result, getattr(ack, "progress", 0), getattr(ack, "result_param2", 0))
        raise ProtocolTimeoutError(f"{command_name(command)}: no COMMAND_ACK after {attempts} attempts "
                              f"({attempts * timeout_s:g} s)")

    @staticmethod
    def require(ack: CommandAck, what: str = "") -> CommandAck:
        """``ack`` if ACCEPTED, else RefusedError naming the command and the MAV_RESULT."""
        if not ack.accepted:
            label = what or command_name(ack.command)
            raise RefusedError(f"{label}: the vehicle answered {ack.result_name}", ack.result)
        return ack

    def arm(self) -> CommandAck:
        return self.require(self.command_long(MAV_CMD_COMPONENT_ARM_DISARM, [1.0]), "arm")

    def disarm(self, force: bool = False) -> CommandAck:
        params = [0.0, float(DISARM_FORCE_MAGIC)] if force else [0.0]
        return self.require(self.command_long(MAV_CMD_COMPONENT_ARM_DISARM, params), "disarm")

    def takeoff(self, alt_rel_m: float | None = None) -> CommandAck:
        """MAV_CMD_NAV_TAKEOFF as COMMAND_LONG: p7 = ``alt_rel_m`` above home in metres (NaN: the vehicle's default);
        for a PX4 autopilot, which reads p7 as AMSL, home's AMSL altitude plus ``alt_rel_m``."""
        r = self._reserved()
        alt = math.nan if alt_rel_m is None else float(alt_rel_m)
        ident = self._require_identity()
        if ident.is_ardupilot and alt_rel_m is None:
            alt = 0.0
        if ident.is_px4 and alt_rel_m is not None:
            home = self.home_position()
            if home is None:
                raise ClientError("takeoff: no HOME_POSITION from the vehicle (a PX4 takeoff altitude is AMSL)")
            alt += home.alt_amsl_m
        return self.require(self.command_long(MAV_CMD_NAV_TAKEOFF, [r, r, r, r, r, r, alt]), "takeoff")

    def land(self) -> CommandAck:
        return self.require(self.command_long(MAV_CMD_NAV_LAND), "land")

    def return_to_launch(self) -> CommandAck:
        return self.require(self.command_long(MAV_CMD_NAV_RETURN_TO_LAUNCH), "rtl")

    def set_mode(self, name: str) -> CommandAck:
        """DO_SET_MODE in the vehicle's layout (see groundstation.modes); ModeError for an unknown name."""
        ident = self._require_identity()
        by_name = None
        if ident.is_ardupilot:
            table = ardupilot_mode_table(ident.vehicle_type) or {}
            by_name = {v: k for k, v in table.items()}
        armed = bool(self.snapshot.armed)
        p = modes.set_mode_params(name, ident.autopilot, armed, by_name)
        ack = self.command_long(MAV_CMD_DO_SET_MODE, [p.base_mode, p.custom_mode, p.custom_sub_mode, 0.0, 0.0, 0.0,
                                                      0.0])
        return self.require(ack, f"mode {name.upper()}")

    def hold(self) -> CommandAck:
        return self.set_mode("HOLD")

    def goto(self, lat_deg: float, lon_deg: float, alt_m: float, relative: bool = False) -> CommandAck:
        """MAV_CMD_DO_REPOSITION as COMMAND_INT: frame GLOBAL_INT (``alt_m`` above mean sea level) or, with
        ``relative``, GLOBAL_RELATIVE_ALT_INT (``alt_m`` above home); default speed, switch to a guided mode."""
        frame = MAV_FRAME_GLOBAL_RELATIVE_ALT_INT if relative else MAV_FRAME_GLOBAL_INT
        ack = self.command_int(MAV_CMD_DO_REPOSITION, frame,
                               [-1.0, float(MAV_DO_REPOSITION_FLAGS_CHANGE_MODE), 0.0, math.nan],
                               round(lat_deg * 1e7), round(lon_deg * 1e7), float(alt_m))
        return self.require(ack, "goto")

    def start_mission(self) -> CommandAck:
        """MAV_CMD_MISSION_START (first item 0, last 0 = to the end); a vehicle without it gets DO_SET_MODE MISSION."""
        ack = self.command_long(MAV_CMD_MISSION_START, [0.0, 0.0])
        if ack.result == MAV_RESULT_UNSUPPORTED:
            return self.set_mode("MISSION")
        return self.require(ack, "mission start")

    def request_message(self, message_id: int, wait_ack: bool = False) -> CommandAck | None:
        """MAV_CMD_REQUEST_MESSAGE; without ``wait_ack`` fire-and-forget (the message and its ACK arrive later)."""
        if wait_ack:
            return self.command_long(MAV_CMD_REQUEST_MESSAGE, [float(message_id), 0, 0, 0, 0, 0, 0])
        ident = self._require_identity()
        self.mav.command_long_send(ident.sysid, ident.compid, MAV_CMD_REQUEST_MESSAGE, 0, float(message_id),
                                   0, 0, 0, 0, 0, 0)
        return None

    def set_message_interval(self, message_id: int, rate_hz: float, wait_ack: bool = True) -> CommandAck | None:
        """MAV_CMD_SET_MESSAGE_INTERVAL (rate in wall-clock Hz)."""
        interval_us = float(round(1e6 / rate_hz)) if rate_hz > 0 else -1.0
        params = [float(message_id), interval_us, 0, 0, 0, 0, 0]
        if wait_ack:
            return self.command_long(MAV_CMD_SET_MESSAGE_INTERVAL, params)
        ident = self._require_identity()
        self.mav.command_long_send(ident.sysid, ident.compid, MAV_CMD_SET_MESSAGE_INTERVAL, 0, *params)
        return None

    def home_position(self, timeout_s: float = 3.0) -> Home | None:
        """HOME_POSITION: the last one received, else requested (REQUEST_MESSAGE 242, then GET_HOME_POSITION)."""
        if self.tracker.snapshot().home is not None:
            return self.tracker.snapshot().home
        deadline = time.monotonic() + timeout_s
        attempt = 0
        while time.monotonic() < deadline:
            if attempt % 2 == 0:
                self.request_message(mavlink2.MAVLINK_MSG_ID_HOME_POSITION)
            else:
                ident = self._require_identity()
                self.mav.command_long_send(ident.sysid, ident.compid, MAV_CMD_GET_HOME_POSITION, 0, 0, 0, 0, 0, 0, 0, 0)
            attempt += 1
            got = self.wait_for(lambda m: m.get_type() == "HOME_POSITION",
                                min(COMMAND_TIMEOUT_S, max(0.0, deadline - time.monotonic())))
            if got is not None:
                return self.tracker.snapshot().home
        return None

    def wait_until(self, predicate: Callable[[VehicleSnapshot], bool], timeout_s: float | None,
                   on_update: Callable[[VehicleSnapshot], None] | None = None) -> bool:
        """Receive until ``predicate(snapshot)`` holds (True) or ``timeout_s`` passes (False; None = no limit)."""
        deadline = math.inf if timeout_s is None else time.monotonic() + timeout_s
        while True:
            snap = self.snapshot
            if predicate(snap):
                return True
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.recv(min(remaining, 0.2))
            if on_update is not None:
                on_update(self.snapshot)


class MissionClient(_Commands):
    """The mission part of :class:`VehicleClient`: upload, download, clear (the MAVLink mission protocol)."""


    def _is_mission_msg(self, m: Any, kinds: Iterable[str], mission_type: int = MAV_MISSION_TYPE_MISSION) -> bool:
        return (m.get_type() in kinds and self._addressed_to_us(m)
                and getattr(m, "mission_type", MAV_MISSION_TYPE_MISSION) == mission_type)

    def _send_item(self, item: MissionItem, seq: int, legacy: bool,
                   mission_type: int = MAV_MISSION_TYPE_MISSION) -> None:
        ident = self._require_identity()
        if legacy:
            self.mav.mission_item_send(ident.sysid, ident.compid, seq, item.frame, item.command, int(item.current),
                                       int(item.autocontinue), item.param1, item.param2, item.param3, item.param4,
                                       item.x, item.y, item.z, mission_type)
            return
        x, y = to_int_xy(item)
        self.mav.mission_item_int_send(ident.sysid, ident.compid, seq, item.frame, item.command, int(item.current),
                                       int(item.autocontinue), item.param1, item.param2, item.param3, item.param4,
                                       x, y, item.z, mission_type)

    def upload_mission(self, items: Sequence[MissionItem],
                       progress: Callable[[int, int], None] | None = None,
                       mission_type: int = MAV_MISSION_TYPE_MISSION) -> None:
        """Upload ``items`` as the vehicle's mission (seq 0..n-1); an empty list clears it.

        ``mission_type`` picks the list: MISSION (0), FENCE (1) or RALLY (2).

        ``progress(items_sent, total)`` after each item. RefusedError with the MISSION_ACK type name and the seq
        the vehicle stopped at; ProtocolTimeoutError when it stops answering (then MISSION_ACK OPERATION_CANCELLED
        is sent, and the vehicle keeps its old list). Retries adapt to the link (:mod:`groundstation.transfer`).
        """
        from groundstation import transfer

        try:
            transfer.upload_mission(self, items, progress, mission_type)
        except ProtocolTimeoutError as exc:
            ident = self._require_identity()
            self.mav.mission_ack_send(ident.sysid, ident.compid, MAV_MISSION_OPERATION_CANCELLED, mission_type)
            kind = {MAV_MISSION_TYPE_MISSION: "mission", 1: "fence", 2: "rally points"}.get(mission_type, "list")
            raise ProtocolTimeoutError(f"{exc}; the vehicle keeps its old {kind}") from None

    def _item_from_msg(self, m: Any) -> MissionItem:
        if m.get_type() == "MISSION_ITEM_INT":
            x, y = from_int_xy(m.frame, m.x, m.y)
        elif m.frame in GLOBAL_FRAMES or m.frame in LOCAL_FRAMES:
            x, y = float(m.x), float(m.y)
        else:
            x, y = float(round(m.x)), float(round(m.y))
        return MissionItem(command=m.command, frame=m.frame, x=x, y=y, z=float(m.z), param1=m.param1,
                           param2=m.param2, param3=m.param3, param4=m.param4, autocontinue=bool(m.autocontinue),
                           current=bool(m.current))

    def download_mission(self, progress: Callable[[int, int], None] | None = None,
                         mission_type: int = MAV_MISSION_TYPE_MISSION) -> list[MissionItem]:
        """The vehicle's mission (or fence, rally list): MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST_INT
        per seq (several at once), MISSION_ACK (:mod:`groundstation.transfer`)."""
        from groundstation import transfer

        return transfer.download_mission(self, progress, mission_type)

    def clear_mission(self, mission_type: int = MAV_MISSION_TYPE_MISSION) -> None:
        """MISSION_CLEAR_ALL (of ``mission_type``) until MISSION_ACK (RefusedError if its type is not ACCEPTED)."""
        from groundstation import transfer

        ident = self._require_identity()
        ack = transfer.param_exchange(
            self, "mission clear",
            lambda: self.mav.mission_clear_all_send(ident.sysid, ident.compid, mission_type),
            lambda m: self._is_mission_msg(m, ("MISSION_ACK",), mission_type))
        if ack is None:
            raise ProtocolTimeoutError(f"mission clear: no MISSION_ACK after {transfer.MAX_RETRIES} retries")
        if ack.type != MAV_MISSION_ACCEPTED:
            raise RefusedError(f"mission clear refused: {mission_result_name(ack.type)}", ack.type)


class VehicleClient(MissionClient):
    """One vehicle on one pymavlink connection (see the module docstring).

    ``url``: a pymavlink connection string (``udpout:HOST:PORT``, ``udpin:HOST:PORT``, ``tcp:HOST:PORT``,
    a serial device, ...). ``sysid``: accept only this system id (default: the first vehicle that sends a
    heartbeat). ``tlog``: write every received message there, with the 8-byte big-endian microsecond timestamp
    prefix of a MAVProxy/QGC telemetry log (mavlogdump.py reads it).
    """

    # ---------------------------------------------------------------- parameters

    @property
    def _bytewise(self) -> bool:
        return not self._require_identity().is_ardupilot

    def _param_from_msg(self, m: Any) -> ParamValue:
        name = m.param_id if isinstance(m.param_id, str) else bytes(m.param_id).decode("ascii", "replace")
        name = name.rstrip("\0")
        return ParamValue(name=name, value=decode_value(m.param_value, m.param_type, self._bytewise),
                          param_type=m.param_type, index=m.param_index)

    def _is_param_from_autopilot(self, m: Any) -> bool:
        return m.get_type() == "PARAM_VALUE" and m.get_srcComponent() == self.compid

    def param_list(self, progress: Callable[[int, int], None] | None = None) -> list[ParamValue]:
        """All parameters (PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for the missing ones)."""
        from groundstation import transfer

        return transfer.param_list(self, progress)

    def param_get(self, name: str) -> ParamValue:
        """One parameter by name; RefusedError when the vehicle has no such parameter (no answer after retries)."""
        ident = self._require_identity()
        check_name(name)

        def answer(m: Any) -> bool:
            if m.get_type() == "STATUSTEXT":  # the vehicle says why there is no PARAM_VALUE (unknown name)
                return name in _text_of(m)
            return self._is_param_from_autopilot(m) and self._param_from_msg(m).name == name

        from groundstation import transfer

        msg = transfer.param_exchange(
            self, f"param get {name}",
            lambda: self.mav.param_request_read_send(ident.sysid, ident.compid, name.encode("ascii"), -1), answer)
        if msg is None:
            raise RefusedError(f"param get {name}: no such parameter: no PARAM_VALUE after "
                               f"{transfer.MAX_RETRIES} retries")
        if msg.get_type() == "STATUSTEXT":
            raise RefusedError(f"param get {name}: no such parameter (the vehicle says: {_text_of(msg)})")
        return self._param_from_msg(msg)

    def param_set(self, name: str, value: float, known: ParamValue | None = None) -> ParamValue:
        """Set a parameter and check the vehicle's echo (RefusedError if it kept another value).

        The parameter's type is learnt first (``known``, else a get), and the value encoded for it.
        """
        ident = self._require_identity()
        current = known if known is not None else self.param_get(name)
        try:
            raw = encode_value(value, current.param_type, self._bytewise)
        except ValueError as exc:
            raise RefusedError(f"param set {name}: {exc}") from None
        from groundstation import transfer

        msg = transfer.param_exchange(
            self, f"param set {name}",
            lambda: self.mav.param_set_send(ident.sysid, ident.compid, name.encode("ascii"), raw, current.param_type),
            lambda m: self._is_param_from_autopilot(m) and self._param_from_msg(m).name == name)
        if msg is None:
            raise ProtocolTimeoutError(f"param set {name}: no PARAM_VALUE echo after {transfer.MAX_RETRIES} retries")
        echo = self._param_from_msg(msg)
        if values_equal(echo.value, value, echo.param_type):
            return echo
        self.pump(0.05)  # a STATUSTEXT with the reason follows the echo
        texts = [t.text for t in self.snapshot.status_texts if name in t.text]
        why = f"; the vehicle says: {texts[-1]}" if texts else ""
        raise RefusedError(f"param set {name}: the vehicle kept {echo.value:g} (asked for {value:g}){why}")


__all__ = ["MAV_PARAM_TYPE_REAL32", "ClientError", "CommandAck", "LinkError", "ProtocolTimeoutError", "VehicleClient",
           "VehicleIdentity", "RefusedError", "default_url"]
