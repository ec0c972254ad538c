"""Ground-station links and the dispatch of what ground stations send (MAVLINK_REQUIREMENTS.md sections 1-3, 7).

A :class:`Link` is one peer (:class:`~autopilot.shell.endpoints.Peer`: an endpoint and an address) with
its own pymavlink ``MAVLink`` object (the parser, with ``robust_parsing``, and the outgoing sequence
number) and its own :class:`~autopilot.shell.telemetry.StreamSchedule`. Links of UDP-out and serial
endpoints exist from the start (telemetry flows before anyone answers); links of peers that write to
the UDP server (or answer an out endpoint from another address) are learned from their first packet
and forgotten after :data:`PEER_TIMEOUT_S` of silence. Every reply goes back on the link it was asked
on, addressed to the sender's sysid/compid: several ground stations are served at once.

Dropped and counted, never acted on (:class:`LinkStats`): garbage and bad-CRC frames (pymavlink's
BAD_DATA: a bad-CRC ARM does nothing), unknown message ids, our own echoed messages (our sysid), and
messages addressed to another system or component. A message whose handling raises is logged with its
type and peer and counted; the loop goes on.

Message signing (:mod:`autopilot.shell.signing`), optional and per link: a link whose endpoint is signed
while a key is set has a :class:`~autopilot.shell.signing.LinkSigning`; its outgoing frames are signed
(packed with a separate sending ``MAVLink`` object that carries the key, so that pymavlink's parser never
checks signatures itself) and its incoming frames are verified after the cheap filters above; rejected
frames are dropped and counted (``LinkStats.signing_rejected``). SETUP_SIGNING is accepted only on a
secure link and only when addressed to our sysid and compid (:meth:`GcsHub.setup_signing`).

:class:`GcsDispatcher` routes the rest: COMMAND_LONG/COMMAND_INT to :class:`~autopilot.shell.commands.
CommandHandler` (exactly one COMMAND_ACK each, to the sender), the mission and parameter messages to
H5b's :class:`~autopilot.shell.mission_protocol.MissionProtocol` and :class:`~autopilot.shell.
param_protocol.ParamProtocol`, PING (target 0: answered with the same time_usec and seq), TIMESYNC
(tc1 == 0: answered with our time, simulated, in ns), REQUEST_DATA_STREAM (mapped onto the link's
stream rates), SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT (offboard setpoints for the core), SET_MODE.

SET_MODE (the message; QGroundControl's PX4 plugin changes modes with it, ``Vehicle::setFlightMode``): no
COMMAND_ACK (QGC waits for the next HEARTBEAT, which the loop sends at once on a mode change); base_mode must
have CUSTOM_MODE_ENABLED and custom_mode is read in the PX4 layout; its other base_mode bits (QGC copies the
last HEARTBEAT's, SAFETY_ARMED included) are ignored: SET_MODE never arms or disarms. A mode this vehicle
does not fly, or a refusal, is told in a STATUSTEXT to the sender.

Offboard setpoints: LOCAL_NED (1) as is; LOCAL_OFFSET_NED (7) relative to the vehicle's position;
BODY_NED (8) and BODY_OFFSET_NED (9) relative to the vehicle and rotated by its heading; GLOBAL (0, 5:
AMSL; 3, 6: above home). Position and velocity are used when all three of their axes are given
(type_mask bits clear); acceleration and force setpoints are not supported and ignored.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass
from typing import Any, Protocol

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.flight.commands import SetMode
from autopilot.flight.core import AutopilotCore, OffboardTarget
from autopilot.flight.modes import (
    CommandReason,
    CommandResult,
    FlightMode,
    MavSeverity,
    decode_px4_custom_mode,
    mode_from_px4,
)
from autopilot.model.frames import GeoPoint, ned_from_geodetic
from autopilot.shell.commands import Command, CommandHandler
from autopilot.shell.endpoints import Address, Endpoint, Peer
from autopilot.shell.signing import LinkSigning, Rejection, SigningKeyError, SigningManager, SigningStats
from autopilot.shell.telemetry import MessageFactory, Snapshot, StreamSchedule, data_stream_messages

log = logging.getLogger(__name__)
m2 = mavlink2

PEER_TIMEOUT_S = 30.0
"""A learned peer quiet this long (wall clock) is forgotten: no more telemetry to it."""
GCS_QUIET_S = 5.0
"""A ground station quiet this long (wall clock) is reported lost (and found again when it returns)."""
MAX_LEARNED_PEERS = 32
MAX_DATAGRAMS_PER_READ = 16
"""Bounded work per loop iteration and endpoint, so that ground-station traffic never starves the sim."""

_IGNORED = frozenset({
    "COMMAND_ACK", "SYSTEM_TIME", "MANUAL_CONTROL", "RC_CHANNELS_OVERRIDE", "RADIO_STATUS",
    "GPS_GLOBAL_ORIGIN", "SET_GPS_GLOBAL_ORIGIN", "PARAM_VALUE", "STATUSTEXT", "MISSION_CURRENT",
})

# SET_POSITION_TARGET type_mask bits (POSITION_TARGET_TYPEMASK)
_POS_IGNORE = 0b111
_VEL_IGNORE = 0b111000
_YAW_IGNORE = 1024
_YAW_RATE_IGNORE = 2048


@dataclass(slots=True)
class LinkStats:
    messages: int = 0
    """Messages accepted for dispatch."""
    bad_data: int = 0
    """Garbage and bad-CRC frames (pymavlink BAD_DATA)."""
    unknown: int = 0
    own_echo: int = 0
    foreign: int = 0
    """Addressed to another system or component."""
    handler_errors: int = 0
    signing_rejected: int = 0
    """Dropped by message signing: unsigned, bad signature, replayed or stale timestamp."""


class Link:
    """One ground-station peer: parser, outgoing sequence, stream schedule."""

    def __init__(self, peer: Peer, endpoint: Endpoint, sysid: int, compid: int, now: float, learned: bool) -> None:
        self.peer = peer
        self.endpoint = endpoint
        self.learned = learned
        self.created_s = now
        self.mav = self._new_parser(sysid, compid)
        """Parses what the peer sends (never given a key: signatures are checked by :attr:`signing`)."""
        self.tx = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        """Packs (and, with :attr:`signing`, signs) what we send: outgoing sequence number and timestamp."""
        self.signing: LinkSigning | None = None
        self.schedule = StreamSchedule(now)
        self.stats = LinkStats()
        self.last_heard_s: float | None = None
        self.quiet_reported = False
        self.remotes: set[tuple[int, int]] = set()
        self.datagrams = endpoint.kind != "serial"
        """True on UDP (each datagram holds whole frames); False on a serial byte stream."""

    @staticmethod
    def _new_parser(sysid: int, compid: int) -> mavlink2.MAVLink:
        mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        mav.robust_parsing = True
        return mav

    def send(self, msg: mavlink2.MAVLink_message) -> None:
        tx = self.tx
        if self.signing is not None:
            self.signing.before_send()
        buf = msg.pack(tx)
        tx.seq = (tx.seq + 1) & 0xFF
        self.endpoint.send(self.peer.address, buf)

    def parse(self, data: bytes) -> list[Any]:
        """The messages in ``data``. On a datagram transport (UDP) every datagram holds whole frames, so
        what is left of a datagram after its last complete frame is junk: counted and dropped, never
        prepended to the next datagram. A serial port is a byte stream: a frame may span reads."""
        mav = self.mav
        try:
            out = mav.parse_buffer(data) or []
        except Exception:  # a parser bug must not take the link down: count, start a fresh parser
            self.stats.bad_data += 1
            self.mav = self._new_parser(mav.srcSystem, mav.srcComponent)
            log.exception("%s: MAVLink parser failed; restarted it", self.peer)
            return []
        if self.datagrams and mav.buf_len() > 0:
            self.stats.bad_data += 1  # a truncated frame at the end of the datagram
            mav.buf = bytearray()
            mav.buf_index = 0
            mav.expected_length = mavlink2.HEADER_LEN_V1 + 2
            mav.have_prefix_error = False
        return out


class GcsHub:
    """All ground-station links over all endpoints: receive, filter, send, broadcast, expire."""

    def __init__(self, sysid: int, compid: int, endpoints: Iterable[Endpoint], now: float,
                 signing: SigningManager | None = None) -> None:
        self.sysid = sysid
        self.compid = compid
        self.endpoints: list[Endpoint] = list(endpoints)
        self.links: dict[Peer, Link] = {}
        self.last_gcs_heartbeat_s: float | None = None
        """Wall-clock time of the last HEARTBEAT of type GCS (GCS link-loss detection). Only MAV_TYPE_GCS counts:
        a companion script or another vehicle heartbeating on the link must not mask a lost ground station
        (PX4#5804; PX4 Commander counts only GCS heartbeats)."""
        self.signing = signing
        """Message signing (None: none in this process; SETUP_SIGNING is then ignored)."""
        self._reject_logged_s = -1e9
        for ep in self.endpoints:
            for addr in ep.fixed_addresses():
                peer = Peer(ep.name, addr)
                self.links[peer] = Link(peer, ep, sysid, compid, now, learned=False)
        self._attach_all()

    # ---- signing --------------------------------------------------------------------------------
    def set_signing(self, signing: SigningManager | None) -> None:
        """Use ``signing`` from now on (before the first send: the process wires it after building the hub)."""
        self.signing = signing
        self._attach_all()

    def _attach(self, link: Link) -> None:
        old = link.signing
        if old is not None:
            old.disable()
            if self.signing is not None:
                self.signing.retired.add(old.stats)
        link.signing = None
        if self.signing is not None:
            link.signing = self.signing.for_link(link.endpoint.kind, link.endpoint.name, link.tx.signing)

    def _attach_all(self) -> None:
        if self.signing is not None:
            self.signing.note_timestamps(self._link_signings())
        for link in self.links.values():
            self._attach(link)

    def _link_signings(self) -> list[LinkSigning]:
        return [lk.signing for lk in self.links.values() if lk.signing is not None]

    def setup_signing(self, link: Link, msg: Any) -> bool:
        """SETUP_SIGNING: accepted only on a secure link and addressed to us (our sysid and compid, not 0).
        An all-zero key with a zero initial timestamp turns signing off. True if applied."""
        m = self.signing
        who = f"SETUP_SIGNING from sysid {msg.get_srcSystem()} on {link.peer}"
        if m is None:
            log.warning("%s ignored: message signing is not available here", who)
            return False
        if not m.is_secure(link.endpoint.kind, link.endpoint.name):
            log.warning("%s ignored: not a secure link (see --signing-secure-links)", who)
            return False
        if msg.target_system != self.sysid or msg.target_component != self.compid:
            log.warning("%s ignored: not addressed to sysid %d compid %d", who, self.sysid, self.compid)
            return False
        key = bytes(msg.secret_key)
        initial = int(msg.initial_timestamp)
        if not any(key):
            if initial != 0:
                log.warning("%s ignored: an all-zero key with a non-zero timestamp", who)
                return False
            m.set_key(None, 0, who)
            log.info("message signing turned off by %s", who)
        else:
            try:
                m.set_key(key, initial, who)
            except SigningKeyError as exc:
                log.warning("%s ignored: %s", who, exc)
                return False
            log.info("message signing key set by %s", who)
        self._attach_all()
        return True

    def save_signing(self) -> None:
        """Persist the signing timestamp now (at exit)."""
        if self.signing is not None:
            self.signing.save(self._link_signings())

    def signing_totals(self) -> SigningStats:
        """Signing counts over all links, current and retired."""
        t = SigningStats()
        if self.signing is not None:
            t.add(self.signing.retired)
        for lk in self._link_signings():
            t.add(lk.stats)
        return t

    def _reject(self, link: Link, msg: Any, reason: Rejection, now: float) -> None:
        """Count; log the first rejection of each reason on each link, at most one line a second (a peer that
        changes its source port on every datagram gets a new link each time)."""
        link.stats.signing_rejected += 1
        sig = link.signing
        if sig is not None and reason not in sig.reported and now - self._reject_logged_s >= 1.0:
            self._reject_logged_s = now
            sig.reported.add(reason)
            log.warning("signing: dropped %s from sysid %d compid %d on %s: %s (further drops counted)",
                        msg.get_type(), msg.get_srcSystem(), msg.get_srcComponent(), link.peer, reason.value)

    def _link_for(self, ep: Endpoint, addr: Address, now: float) -> Link:
        peer = Peer(ep.name, addr)
        link = self.links.get(peer)
        if link is None:
            learned = [lk for lk in self.links.values() if lk.learned]
            if len(learned) >= MAX_LEARNED_PEERS:
                oldest = min(learned, key=lambda lk: lk.last_heard_s or 0.0)
                log.warning("too many ground-station peers: forgetting %s", oldest.peer)
                self._forget(oldest.peer)
            link = Link(peer, ep, self.sysid, self.compid, now, learned=True)
            self._attach(link)
            self.links[peer] = link
            log.info("new ground-station peer %s", peer)
        return link

    def receive(self, ep: Endpoint, now: float) -> list[tuple[Link, Any]]:
        """Read (bounded) from ``ep``; the messages to dispatch, with their links."""
        out: list[tuple[Link, Any]] = []
        sysid, compid = self.sysid, self.compid
        for addr, data in ep.receive(MAX_DATAGRAMS_PER_READ):
            link = self._link_for(ep, addr, now)
            stats = link.stats
            for msg in link.parse(data):
                mtype = msg.get_type()
                if mtype == "BAD_DATA":
                    stats.bad_data += 1
                    continue
                if mtype.startswith("UNKNOWN"):
                    stats.unknown += 1
                    continue
                src = msg.get_srcSystem()
                if src == sysid:
                    stats.own_echo += 1
                    continue
                ts = getattr(msg, "target_system", None)
                tc = getattr(msg, "target_component", None)
                if (ts is not None and ts not in (0, sysid)) or (tc is not None and tc not in (0, compid)):
                    stats.foreign += 1
                    continue
                signing = link.signing
                if signing is not None:
                    reason = signing.check(msg.get_msgbuf(), msg.get_msgId(), src, msg.get_srcComponent())
                    if reason is not None:
                        self._reject(link, msg, reason, now)
                        continue
                link.last_heard_s = now
                if link.quiet_reported:
                    link.quiet_reported = False
                    log.info("ground station on %s is back", link.peer)
                if mtype == "HEARTBEAT":
                    if getattr(msg, "type", None) == mavlink2.MAV_TYPE_GCS:
                        self.last_gcs_heartbeat_s = now
                    ident = (src, msg.get_srcComponent())
                    if ident not in link.remotes:
                        link.remotes.add(ident)
                        log.info("ground station sysid %d compid %d on %s", ident[0], ident[1], link.peer)
                stats.messages += 1
                out.append((link, msg))
        return out

    def send(self, peer: Hashable, msg: mavlink2.MAVLink_message) -> None:
        """To one peer (a :class:`Peer`); a peer that has gone is skipped."""
        link = self.links.get(peer) if isinstance(peer, Peer) else None
        if link is not None:
            link.send(msg)

    def broadcast(self, msg: mavlink2.MAVLink_message) -> None:
        for link in self.links.values():
            link.send(msg)

    def expire(self, now: float) -> None:
        """Report quiet ground stations; forget learned peers quiet for PEER_TIMEOUT_S."""
        gone: list[Peer] = []
        for peer, link in self.links.items():
            heard = link.last_heard_s
            if heard is None:
                if link.learned and now - link.created_s > PEER_TIMEOUT_S:
                    gone.append(peer)
                continue
            quiet = now - heard
            if quiet > GCS_QUIET_S and not link.quiet_reported:
                link.quiet_reported = True
                log.info("ground station on %s quiet for %.0f s", peer, quiet)
            if link.learned and quiet > PEER_TIMEOUT_S:
                gone.append(peer)
        for peer in gone:
            log.info("forgetting ground-station peer %s (quiet for %.0f s)", peer, PEER_TIMEOUT_S)
            self._forget(peer)
        if self.signing is not None:
            self.signing.poll(now, self._link_signings())

    def _forget(self, peer: Peer) -> None:
        link = self.links.pop(peer)
        if link.signing is not None and self.signing is not None:
            self.signing.retired.add(link.signing.stats)
            self.signing.note_timestamps((link.signing,))

    def totals(self) -> LinkStats:
        t = LinkStats()
        for link in self.links.values():
            s = link.stats
            t.messages += s.messages
            t.bad_data += s.bad_data
            t.unknown += s.unknown
            t.own_echo += s.own_echo
            t.foreign += s.foreign
            t.handler_errors += s.handler_errors
            t.signing_rejected += s.signing_rejected
        return t


class GcsProtocol(Protocol):
    """What the dispatcher needs of a micro-service (H5b's MissionProtocol and ParamProtocol)."""

    @property
    def MESSAGE_TYPES(self) -> frozenset[str]: ...

    def handle(self, msg: Any, peer: Hashable, now_s: float) -> list[tuple[Hashable, Any]]: ...

    def poll(self, now_s: float) -> list[tuple[Hashable, Any]]: ...


class GcsDispatcher:
    """Acts on one message from a ground station (see the module docstring)."""

    def __init__(self, hub: GcsHub, factory: MessageFactory, commands: CommandHandler, core: AutopilotCore,
                 snapshot: Callable[[], Snapshot], protocols: Iterable[GcsProtocol], broadcast_marker: object) -> None:
        self._hub = hub
        self._factory = factory
        self._commands = commands
        self._core = core
        self._snapshot = snapshot
        self._protocols = list(protocols)
        self._routes: dict[str, GcsProtocol] = {}
        for proto in self._protocols:
            for mtype in proto.MESSAGE_TYPES:
                self._routes[mtype] = proto
        self._broadcast = broadcast_marker
        self._offboard_warned_s = -1e9
        self.commands_acked = 0
        self.last_offboard_s: float | None = None
        """Wall-clock time of the last accepted offboard setpoint (offboard link-loss detection)."""
        self.on_command: Callable[[], None] | None = None
        """Called after each executed command (the loop refreshes its status cache)."""

    def send_all(self, out: Iterable[tuple[Hashable, Any]]) -> None:
        """Send a protocol's (peer | BROADCAST, message) list."""
        for peer, msg in out:
            if peer is self._broadcast:
                self._hub.broadcast(msg)
            else:
                self._hub.send(peer, msg)

    def poll(self, now: float) -> None:
        for proto in self._protocols:
            try:
                self.send_all(proto.poll(now))
            except Exception:
                log.exception("%s.poll failed", type(proto).__name__)

    def handle(self, link: Link, msg: Any, now: float) -> None:
        try:
            self._handle(link, msg, now)
        except Exception:
            link.stats.handler_errors += 1
            log.exception("error handling %s from %s (sysid %d)", msg.get_type(), link.peer, msg.get_srcSystem())

    def _handle(self, link: Link, msg: Any, now: float) -> None:
        mtype = msg.get_type()
        proto = self._routes.get(mtype)
        if proto is not None:
            self.send_all(proto.handle(msg, link.peer, now))
            if self.on_command is not None:
                self.on_command()
            return
        if mtype == "HEARTBEAT" or mtype in _IGNORED:
            return
        if mtype in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(link, msg, now)
        elif mtype == "SETUP_SIGNING":
            self._hub.setup_signing(link, msg)
        elif mtype == "PING":
            if msg.target_system == 0 and msg.target_component == 0:
                link.send(self._factory.mav.ping_encode(msg.time_usec, msg.seq, msg.get_srcSystem(),
                                                        msg.get_srcComponent()))
        elif mtype == "TIMESYNC":
            if msg.tc1 == 0:
                st = self._snapshot().status
                ours_ns = st.time_usec * 1000 if st is not None else 0
                link.send(self._factory.mav.timesync_encode(max(ours_ns, 1), msg.ts1))
        elif mtype == "REQUEST_DATA_STREAM":
            rate = float(msg.req_message_rate) if msg.start_stop else 0.0
            for msg_id in data_stream_messages(int(msg.req_stream_id)):
                link.schedule.set_rate_hz(msg_id, rate, now)
        elif mtype == "SET_POSITION_TARGET_LOCAL_NED":
            self._offboard_local(msg, now)
        elif mtype == "SET_POSITION_TARGET_GLOBAL_INT":
            self._offboard_global(msg, now)
        elif mtype == "SET_MODE":
            self._set_mode(link, msg)

    def _command(self, link: Link, msg: Any, now: float) -> None:
        cmd = Command.from_message(msg)
        reply = self._commands.handle(cmd, link.peer, link.schedule, now)
        link.send(self._factory.command_ack(cmd.command, int(reply.result.result), cmd.src_system,
                                            cmd.src_component))
        self.commands_acked += 1
        for m in reply.to_sender:
            link.send(m)
        for m in reply.broadcast:
            self._hub.broadcast(m)
        if not reply.duplicate and self.on_command is not None:
            self.on_command()

    def _set_mode(self, link: Link, msg: Any) -> None:
        """SET_MODE (see the module docstring): the mode through the core's SetMode, no ACK."""
        mode = decode_set_mode(int(msg.base_mode), int(msg.custom_mode))
        if mode is None:
            result = CommandResult.unsupported(CommandReason.UNSUPPORTED_MODE,
                                               f"SET_MODE: mode {msg.base_mode}/{msg.custom_mode} not supported")
        else:
            result = self._core.apply(SetMode(mode))
            if self.on_command is not None:
                self.on_command()
        log.info("SET_MODE %s from sysid %d: %s", mode.name if mode else msg.custom_mode, msg.get_srcSystem(),
                 result.result.name)
        if not result.accepted and result.text:
            for m in self._factory.statustext(MavSeverity.WARNING, result.text):
                link.send(m)

    # ---- offboard ---------------------------------------------------------------------------------
    def _warn_offboard(self, text: str, now: float) -> None:
        if now - self._offboard_warned_s >= 5.0:
            self._offboard_warned_s = now
            log.warning("%s", text)
            for m in self._factory.statustext(MavSeverity.WARNING, text):
                self._hub.broadcast(m)

    def _offboard_local(self, msg: Any, now: float) -> None:
        mask = int(msg.type_mask)
        frame = int(msg.coordinate_frame)
        pos = None if mask & _POS_IGNORE else (float(msg.x), float(msg.y), float(msg.z))
        vel = None if mask & _VEL_IGNORE else (float(msg.vx), float(msg.vy), float(msg.vz))
        if frame in (m2.MAV_FRAME_LOCAL_OFFSET_NED, m2.MAV_FRAME_BODY_NED, m2.MAV_FRAME_BODY_OFFSET_NED):
            st = self._snapshot().status
            if st is None:
                return
            if frame != m2.MAV_FRAME_LOCAL_OFFSET_NED:
                c, s = math.cos(st.heading_rad), math.sin(st.heading_rad)
                if pos is not None:
                    pos = (c * pos[0] - s * pos[1], s * pos[0] + c * pos[1], pos[2])
                if vel is not None:
                    vel = (c * vel[0] - s * vel[1], s * vel[0] + c * vel[1], vel[2])
            if pos is not None:
                px, py, pz = st.pos_ned_m
                pos = (px + pos[0], py + pos[1], pz + pos[2])
        elif frame != m2.MAV_FRAME_LOCAL_NED:
            self._warn_offboard(f"SET_POSITION_TARGET_LOCAL_NED: frame {frame} not supported", now)
            return
        result = self._core.set_offboard_target(OffboardTarget(
            pos_ned_m=pos, vel_ned_m_s=vel,
            yaw_rad=None if mask & _YAW_IGNORE else float(msg.yaw),
            yaw_rate_rad_s=None if mask & _YAW_RATE_IGNORE else float(msg.yaw_rate)))
        if result.accepted:
            self.last_offboard_s = now
        else:
            self._warn_offboard(result.text, now)

    def _offboard_global(self, msg: Any, now: float) -> None:
        mask = int(msg.type_mask)
        frame = int(msg.coordinate_frame)
        st = self._snapshot().status
        if st is None:
            return
        pos = None
        if not mask & _POS_IGNORE:
            alt = float(msg.alt)
            if frame in (m2.MAV_FRAME_GLOBAL_RELATIVE_ALT, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT):
                if st.home is None:
                    self._warn_offboard("SET_POSITION_TARGET_GLOBAL_INT: no home yet for a relative altitude", now)
                    return
                alt += st.home.alt_m
            elif frame not in (m2.MAV_FRAME_GLOBAL, m2.MAV_FRAME_GLOBAL_INT):
                self._warn_offboard(f"SET_POSITION_TARGET_GLOBAL_INT: frame {frame} not supported", now)
                return
            here = GeoPoint(st.lat_deg, st.lon_deg, st.alt_amsl_m)
            dn, de, dd = ned_from_geodetic(here, msg.lat_int * 1e-7, msg.lon_int * 1e-7, alt)
            px, py, pz = st.pos_ned_m
            pos = (px + dn, py + de, pz + dd)
        vel = None if mask & _VEL_IGNORE else (float(msg.vx), float(msg.vy), float(msg.vz))
        result = self._core.set_offboard_target(OffboardTarget(
            pos_ned_m=pos, vel_ned_m_s=vel,
            yaw_rad=None if mask & _YAW_IGNORE else float(msg.yaw),
            yaw_rate_rad_s=None if mask & _YAW_RATE_IGNORE else float(msg.yaw_rate)))
        if result.accepted:
            self.last_offboard_s = now
        else:
            self._warn_offboard(result.text, now)


def decode_set_mode(base_mode: int, custom_mode: int) -> FlightMode | None:
    """The mode a SET_MODE message asks for (PX4 layout), or None: no CUSTOM_MODE_ENABLED, or a mode this
    vehicle does not fly."""
    if not base_mode & m2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED or not 0 <= custom_mode <= 0xFFFFFFFF:
        return None
    return mode_from_px4(*decode_px4_custom_mode(custom_mode))
