"""The MAVLink parameter protocol, vehicle side, and a MAVLink FTP refusal (MAVLINK_REQUIREMENTS.md §0.4, §5).

:class:`ParamProtocol` serves a :class:`autopilot.model.params.ParamStore` with no sockets and no clock of
its own (wall-clock ``now_s`` passed in, as :mod:`autopilot.shell.mission_protocol`); it returns
``(peer | BROADCAST, message)`` pairs for the shell to send.

  - Every parameter is ``MAV_PARAM_TYPE_REAL32`` (§0.4), index = declaration order in the store
    (stable), ``param_count`` = the store's size.
  - PARAM_REQUEST_LIST starts a paced stream of all PARAM_VALUEs to the requester: a token bucket of
    ``params_per_s`` with at most ``burst`` at once, drained by :meth:`ParamProtocol.poll` (and
    by the request itself), so the loop is never blocked. A new request from the same peer restarts
    its stream; several peers stream side by side.
  - PARAM_REQUEST_READ by ``param_index >= 0`` or by name (``param_index == -1``) -> PARAM_VALUE with
    the real index, to the requester; an unknown name or index -> a STATUSTEXT, no PARAM_VALUE.
  - PARAM_SET: the value is range-checked and stored (ParamStore.set), then PARAM_VALUE with the value
    now stored is broadcast, also when the write failed (then the value is unchanged and a STATUSTEXT
    names the reason). An unknown name creates nothing (STATUSTEXT). After a successful set,
    ``on_changed(name)`` is called (the shell persists the ``--params`` file); it must not raise.
    A value sent with an integer ``param_type`` is decoded bytewise (we advertise
    PARAM_ENCODE_BYTEWISE); 64-bit integer types are refused.
  - ``param_id``: at most 16 characters, NUL-terminated unless exactly 16; incoming ids may arrive as
    str or bytes with trailing NULs; matched exactly, else upper-cased (MAVProxy-style names).
  - FILE_TRANSFER_PROTOCOL: the vehicle serves no files. Every request gets a NAK right away (see
    :func:`ftp_reply`), so MAVProxy's ``@PARAM/param.pck`` download fails fast and it falls back to
    PARAM_REQUEST_LIST.

Messages for another component (target_component not ours nor 0), or another system when ``sysid``
is given, are ignored. Replies come from the vehicle's component (the shell packs them).
"""

from __future__ import annotations

import logging
import math
import struct
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any, Final

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.model.params import ParamError, ParamStore
from autopilot.shell.mission_protocol import (
    BROADCAST,
    MAV_SEVERITY_WARNING,
    Outgoing,
    is_for_us,
    make_mav,
    statustext,
)

__all__ = ["BROADCAST", "ParamProtocol", "ftp_reply", "decode_param_id", "decode_param_value"]

log = logging.getLogger(__name__)

MAV_PARAM_TYPE_REAL32: Final = 9
PARAM_ID_LEN: Final = 16

DEFAULT_PARAMS_PER_S: Final = 1000.0
DEFAULT_BURST: Final = 25

# MAV_PARAM_TYPE -> struct format of the bytewise-encoded integer in the first bytes of the float field
_BYTEWISE_FORMATS: Final = {1: "<B", 2: "<b", 3: "<H", 4: "<h", 5: "<I", 6: "<i"}
_MAV_PARAM_TYPE_REAL64: Final = 10

# MAVLink FTP (SPEC services/ftp.md): header layout and codes
FTP_OP_NONE: Final = 0
FTP_OP_TERMINATE_SESSION: Final = 1
FTP_OP_RESET_SESSIONS: Final = 2
FTP_OP_LIST_DIRECTORY: Final = 3
FTP_OP_OPEN_FILE_RO: Final = 4
FTP_OP_READ_FILE: Final = 5
FTP_OP_WRITE_FILE: Final = 7
FTP_OP_REMOVE_FILE: Final = 8
FTP_OP_REMOVE_DIRECTORY: Final = 10
FTP_OP_TRUNCATE_FILE: Final = 12
FTP_OP_RENAME: Final = 13
FTP_OP_CALC_FILE_CRC32: Final = 14
FTP_OP_BURST_READ_FILE: Final = 15
FTP_OP_ACK: Final = 128
FTP_OP_NAK: Final = 129
FTP_ERR_INVALID_SESSION: Final = 4
FTP_ERR_UNKNOWN_COMMAND: Final = 7
FTP_ERR_FILE_NOT_FOUND: Final = 10
FTP_PAYLOAD_LEN: Final = 251
_FTP_HEADER: Final = struct.Struct("<HBBBBBBI")

_FTP_NOT_FOUND_OPS: Final = frozenset(
    {
        FTP_OP_LIST_DIRECTORY,
        FTP_OP_OPEN_FILE_RO,
        FTP_OP_REMOVE_FILE,
        FTP_OP_REMOVE_DIRECTORY,
        FTP_OP_TRUNCATE_FILE,
        FTP_OP_RENAME,
        FTP_OP_CALC_FILE_CRC32,
    }
)
_FTP_SESSION_OPS: Final = frozenset({FTP_OP_READ_FILE, FTP_OP_BURST_READ_FILE, FTP_OP_WRITE_FILE})
_FTP_ACK_OPS: Final = frozenset({FTP_OP_TERMINATE_SESSION, FTP_OP_RESET_SESSIONS})


def decode_param_id(raw: str | bytes | bytearray) -> str:
    """A received param_id as text: bytes decoded as ASCII, cut at the first NUL."""
    text = bytes(raw).decode("ascii", errors="replace") if isinstance(raw, (bytes, bytearray)) else str(raw)
    return text.split("\x00", 1)[0]


def decode_param_value(value: float, param_type: int) -> float:
    """The number a PARAM_SET carries: REAL32 (or 0/REAL64) as is, integer types decoded bytewise.

    Raises :class:`autopilot.model.params.ParamError` for the 64-bit integer types and unknown types.
    """
    if param_type in (0, MAV_PARAM_TYPE_REAL32, _MAV_PARAM_TYPE_REAL64):
        return float(value)
    fmt = _BYTEWISE_FORMATS.get(param_type)
    if fmt is None:
        raise ParamError(f"param_type {param_type} not supported (parameters are REAL32)")
    raw = struct.pack("<f", value)
    return float(struct.unpack_from(fmt, raw)[0])


def ftp_reply(mav: mavlink2.MAVLink, msg: Any) -> mavlink2.MAVLink_message | None:
    """The answer to a FILE_TRANSFER_PROTOCOL request on a vehicle that serves no files.

    Path operations (OpenFileRO, ListDirectory, CalcFileCRC32, Remove*, Rename, TruncateFile) ->
    NAK FileNotFound; reads/writes on a session -> NAK InvalidSession; TerminateSession and
    ResetSessions -> ACK (nothing to end); any other opcode -> NAK UnknownCommand. ACK/NAK messages
    (replies) get no answer. The reply's seq is the request's + 1, its session and req_opcode echo the
    request, and it is addressed to the sender (MAVProxy drops FTP replies addressed elsewhere).
    """
    payload = bytes(bytearray(int(b) & 0xFF for b in msg.payload))
    if len(payload) < _FTP_HEADER.size:
        return None
    seq, session, opcode, _size, _req, _burst, _pad, _offset = _FTP_HEADER.unpack_from(payload)
    if opcode in (FTP_OP_ACK, FTP_OP_NAK):
        return None
    if opcode in _FTP_ACK_OPS:
        reply_op, data = FTP_OP_ACK, b""
    elif opcode in _FTP_NOT_FOUND_OPS:
        reply_op, data = FTP_OP_NAK, bytes([FTP_ERR_FILE_NOT_FOUND])
    elif opcode in _FTP_SESSION_OPS:
        reply_op, data = FTP_OP_NAK, bytes([FTP_ERR_INVALID_SESSION])
    else:
        reply_op, data = FTP_OP_NAK, bytes([FTP_ERR_UNKNOWN_COMMAND])
    header = _FTP_HEADER.pack((seq + 1) & 0xFFFF, session, reply_op, len(data), opcode, 0, 0, 0)
    body = (header + data).ljust(FTP_PAYLOAD_LEN, b"\x00")
    return mav.file_transfer_protocol_encode(0, msg.get_srcSystem(), msg.get_srcComponent(), list(body))


@dataclass(slots=True)
class _Stream:
    next_index: int = 0


class ParamProtocol:
    """The vehicle side of the parameter protocol over ``store`` (see the module docstring)."""

    MESSAGE_TYPES: Final = frozenset(
        {"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET", "FILE_TRANSFER_PROTOCOL"}
    )
    """The message types :meth:`handle` acts on (others return [])."""

    def __init__(
        self,
        store: ParamStore,
        on_changed: Callable[[str], None],
        *,
        sysid: int | None = None,
        compid: int = 1,
        mav: mavlink2.MAVLink | None = None,
        params_per_s: float = DEFAULT_PARAMS_PER_S,
        burst: int = DEFAULT_BURST,
    ) -> None:
        if not (math.isfinite(params_per_s) and params_per_s > 0):
            raise ValueError(f"params_per_s must be > 0, got {params_per_s!r}")
        if burst < 1:
            raise ValueError(f"burst must be >= 1, got {burst!r}")
        self.store = store
        self._on_changed = on_changed
        self.sysid = sysid
        self.compid = compid
        self._mav = mav if mav is not None else make_mav(sysid or 1, compid)
        self.params_per_s = params_per_s
        self.burst = burst
        self._streams: dict[Hashable, _Stream] = {}
        self._tokens = float(burst)
        self._last_refill_s: float | None = None

    @property
    def streaming(self) -> bool:
        """True while a PARAM_REQUEST_LIST answer is still being sent."""
        return bool(self._streams)

    def handle(self, msg: Any, peer: Hashable, now_s: float) -> Outgoing:
        """Act on one decoded message from ``peer`` at wall-clock ``now_s``; return what to send."""
        mtype = msg.get_type()
        if mtype not in self.MESSAGE_TYPES:
            return []
        if not is_for_us(msg, self.sysid if self.sysid is not None else 0, self.compid):
            return []
        if mtype == "PARAM_REQUEST_LIST":
            self._streams[peer] = _Stream()
            return self.poll(now_s)
        if mtype == "PARAM_REQUEST_READ":
            return self._handle_read(msg, peer)
        if mtype == "PARAM_SET":
            return self._handle_set(msg, peer)
        reply = ftp_reply(self._mav, msg)
        return [] if reply is None else [(peer, reply)]

    def poll(self, now_s: float) -> Outgoing:
        """The next paced PARAM_VALUEs of running PARAM_REQUEST_LIST answers (round robin over peers)."""
        if self._last_refill_s is not None:
            elapsed = max(0.0, now_s - self._last_refill_s)
            self._tokens = min(float(self.burst), self._tokens + elapsed * self.params_per_s)
        self._last_refill_s = now_s
        out: Outgoing = []
        count = len(self.store)
        while self._streams and self._tokens >= 1.0:
            for peer in list(self._streams):
                if self._tokens < 1.0:
                    break
                stream = self._streams[peer]
                if stream.next_index >= count:
                    del self._streams[peer]
                    continue
                out.append((peer, self._value(stream.next_index)))
                stream.next_index += 1
                self._tokens -= 1.0
                if stream.next_index >= count:
                    del self._streams[peer]
        return out

    # ------------------------------------------------------------------ handlers
    def _handle_read(self, msg: Any, peer: Hashable) -> Outgoing:
        index = int(msg.param_index)
        if index >= 0:
            if index >= len(self.store):
                return [(peer, self._text(f"No parameter with index {index}"))]
            return [(peer, self._value(index))]
        name = self._lookup(decode_param_id(msg.param_id))
        if name is None:
            return [(peer, self._text(f"Unknown parameter {decode_param_id(msg.param_id)[:PARAM_ID_LEN]}"))]
        return [(peer, self._value(self.store.index_of(name)))]

    def _handle_set(self, msg: Any, peer: Hashable) -> Outgoing:
        raw_name = decode_param_id(msg.param_id)
        name = self._lookup(raw_name)
        if name is None:
            log.info("PARAM_SET of unknown parameter %r from %s ignored", raw_name, peer)
            return [(peer, self._text(f"Unknown parameter {raw_name[:PARAM_ID_LEN]}"))]
        out: Outgoing = []
        param_type = int(msg.param_type)
        try:
            value = decode_param_value(float(msg.param_value), param_type)
        except ParamError as e:
            out.append((peer, self._text(f"{name}: param_type {param_type} not supported")))
            log.warning("PARAM_SET %s from %s refused: %s", name, peer, e)
        else:
            try:
                self.store.set(name, value)
            except ParamError as e:
                spec = self.store.spec(name)
                log.warning("PARAM_SET %s from %s refused: %s", name, peer, e)
                out.append((peer, self._text(f"{name}: {value:g} not in [{spec.min:g}, {spec.max:g}]")))
            else:
                log.info("parameter %s set to %g by %s", name, self.store.get(name), peer)
                self._on_changed(name)
        out.insert(0, (BROADCAST, self._value(self.store.index_of(name))))
        return out

    # ------------------------------------------------------------------ helpers
    def _lookup(self, name: str) -> str | None:
        if name in self.store:
            return name
        upper = name.upper()
        return upper if upper in self.store else None

    def _value(self, index: int) -> mavlink2.MAVLink_message:
        name = self.store.name_at(index)
        return self._mav.param_value_encode(
            name.encode("ascii"), self.store.get(name), MAV_PARAM_TYPE_REAL32, len(self.store), index
        )

    def _text(self, text: str) -> mavlink2.MAVLink_message:
        return statustext(self._mav, MAV_SEVERITY_WARNING, text)
