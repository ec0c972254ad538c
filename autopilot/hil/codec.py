"""A fast MAVLink 2 codec for the four lockstep messages, byte-identical to pymavlink.

Messages: HIL_SENSOR (107), HIL_STATE_QUATERNION (115), HIL_GPS (113) and HIL_ACTUATOR_CONTROLS (93),
as the records of :mod:`autopilot.hil.records` (MAVLink wire units: degE7, mm, cm/s, mG, gauss, hPa).

Everything that defines the wire format comes from pymavlink's generated message classes, read once at
import: the message id, ``crc_extra``, the payload ``struct`` (``unpacker``, fields in wire order,
largest type first) and the field names in both orders (``fieldnames`` = the record's order,
``ordered_fieldnames`` = wire order). The CRC is CRC-16/MCRF4XX from fastcrc, as pymavlink uses.

Framing (MAVLink 2): ``0xFD, len, incompat_flags, compat_flags, seq, sysid, compid, msgid (3 bytes LE)``,
the payload with trailing zero bytes removed (at least one byte kept, as pymavlink does), then the CRC
over everything after the magic byte plus ``crc_extra``, little endian. Frames we send are unsigned.
``encode_hil_*`` take a record; ``encode_hil_sensor_values`` / ``encode_hil_state_quaternion_values`` take the
field values in wire order (the simulator's per-frame path, which skips building records).

:func:`decode` takes one datagram, which may hold several frames back to back (the simulator sends
HIL_SENSOR + HIL_STATE_QUATERNION (+ HIL_GPS) in one datagram per frame). It never raises on bad input:
frames with a bad CRC, cut short, with an id we do not decode or with unknown incompatibility flags are
skipped and counted in a :class:`DecodeStats`; bytes that are not a frame are skipped up to the next
magic byte. A trimmed payload is zero-padded and a longer one (newer extensions) cut to the known size,
as pymavlink does. A signature block (incompat flag 0x01) is skipped, not verified: the simulator link
is unsigned.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields
from operator import attrgetter
from typing import Any, Union

from fastcrc import crc16
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.hil.records import HilActuatorControls, HilGps, HilSensor, HilStateQuaternion, SimFrame

HilMessage = Union[HilSensor, HilStateQuaternion, HilGps, HilActuatorControls]

MAGIC_V2 = mavlink2.PROTOCOL_MARKER_V2
HEADER_LEN = mavlink2.HEADER_LEN_V2
CHECKSUM_LEN = 2
SIGNATURE_LEN = mavlink2.MAVLINK_SIGNATURE_BLOCK_LEN
IFLAG_SIGNED = mavlink2.MAVLINK_IFLAG_SIGNED
MIN_FRAME_LEN = HEADER_LEN + CHECKSUM_LEN

_crc = crc16.mcrf4xx
_CRC_INIT = 0xFFFF
_HEADER = struct.Struct("<BBBBBBBHB")
_CHECKSUM = struct.Struct("<H")


class HilCodecError(ValueError):
    """A value cannot be encoded in its MAVLink field; the message names the message, field and value."""


@dataclass(slots=True)
class DecodeStats:
    """Counters of what :func:`decode` kept and skipped (mutable; one per link)."""

    frames: int = 0
    """Frames decoded into records."""
    bad_crc: int = 0
    truncated: int = 0
    """A frame cut short by the end of the datagram."""
    unknown_id: int = 0
    """Well-formed frames of messages this codec does not decode (e.g. HEARTBEAT); skipped."""
    bad_flags: int = 0
    """Frames with incompatibility flags we do not understand."""
    garbage_bytes: int = 0
    """Bytes that were not the start of a frame."""

    @property
    def skipped(self) -> int:
        """Frames or byte runs that were not decoded, for any reason."""
        return self.bad_crc + self.truncated + self.unknown_id + self.bad_flags + (1 if self.garbage_bytes else 0)

    @property
    def malformed(self) -> int:
        """Damaged input: bad CRC, truncated frames, bad flags (garbage bytes counted separately)."""
        return self.bad_crc + self.truncated + self.bad_flags


def _element_formats(fmt: str) -> list[str]:
    """Split a little-endian struct format such as ``<Q4fff`` into one code per packed value."""
    if not fmt.startswith("<"):
        raise ValueError(f"expected a little-endian struct format, got {fmt!r}")
    out: list[str] = []
    count = ""
    for ch in fmt[1:]:
        if ch.isdigit():
            count += ch
            continue
        out.extend([ch] * (int(count) if count else 1))
        count = ""
    return out


@dataclass(frozen=True, slots=True)
class _Spec:
    """One message's wire format, derived from pymavlink's generated class."""

    name: str
    msg_id: int
    crc_extra_byte: bytes
    struct: struct.Struct
    zeros: bytes
    """``struct.size`` zero bytes, to pad trimmed payloads."""
    header_id_low: int
    header_id_high: int
    wire_names: tuple[str, ...]
    """Field names in wire order; an array field stands for its whole array."""
    array_index: int
    """Position of the (single) array field in wire order, -1 if none."""
    array_len: int
    flat_names: tuple[str, ...]
    """One name per packed value, arrays expanded (``controls[3]``); for error messages."""
    flat_formats: tuple[str, ...]
    getter: Callable[[Any], tuple[Any, ...]]
    """Record -> values in wire order (arrays as sequences)."""
    build: Callable[[tuple[Any, ...]], Any]
    """Unpacked flat values -> record."""


def _make_spec(msgcls: Any, record_cls: type) -> _Spec:
    record_names = tuple(f.name for f in fields(record_cls))
    if record_names != tuple(msgcls.fieldnames):
        raise ImportError(f"autopilot.hil.records.{record_cls.__name__} fields {record_names} differ from pymavlink's "
                          f"{msgcls.msgname} fields {tuple(msgcls.fieldnames)}")
    wire_names = tuple(msgcls.ordered_fieldnames)
    lengths = dict(zip(msgcls.ordered_fieldnames, msgcls.array_lengths, strict=True))  # array_lengths is in wire order
    arrays = [i for i, n in enumerate(wire_names) if lengths[n] > 0]
    if len(arrays) > 1:
        raise ImportError(f"{msgcls.msgname}: this codec handles at most one array field, got {len(arrays)}")
    array_index = arrays[0] if arrays else -1
    array_len = lengths[wire_names[array_index]] if arrays else 0
    flat_names: list[str] = []
    for n in wire_names:
        flat_names.extend([f"{n}[{k}]" for k in range(lengths[n])] if lengths[n] else [n])
    flat_formats = _element_formats(msgcls.unpacker.format)
    if len(flat_formats) != len(flat_names):
        raise ImportError(f"{msgcls.msgname}: struct format {msgcls.unpacker.format!r} does not match its fields")

    # Unpacked flat values (wire order, arrays expanded) -> record fields (record order): a function
    # generated from the index map, e.g. for HIL_ACTUATOR_CONTROLS (wire order time_usec, flags, controls[16],
    # mode) ``def build(v): return record(v[0], v[2:18], v[18], v[1])``: one call with plain indexing, the
    # cheapest way to reorder (itemgetter plus star-arguments costs twice as much per frame).
    flat_index = {n: (j if array_index < 0 or j <= array_index else j + array_len - 1)
                  for j, n in enumerate(wire_names)}
    args = [f"v[{flat_index[n]}:{flat_index[n] + array_len}]" if lengths[n] else f"v[{flat_index[n]}]"
            for n in record_names]
    if args == [f"v[{j}]" for j in range(len(args))]:
        args = ["*v"]  # already in record order (HIL_SENSOR, HIL_GPS)
    namespace: dict[str, Any] = {"record": record_cls}
    exec(f"def build(v):\n    return record({', '.join(args)})\n", namespace)  # field indices only
    build: Callable[[tuple[Any, ...]], Any] = namespace["build"]

    return _Spec(
        name=msgcls.msgname,
        msg_id=msgcls.id,
        crc_extra_byte=bytes((msgcls.crc_extra,)),
        struct=msgcls.unpacker,
        zeros=bytes(msgcls.unpacker.size),
        header_id_low=msgcls.id & 0xFFFF,
        header_id_high=msgcls.id >> 16,
        wire_names=wire_names,
        array_index=array_index,
        array_len=array_len,
        flat_names=tuple(flat_names),
        flat_formats=tuple(flat_formats),
        getter=attrgetter(*wire_names),
        build=build,
    )


_SENSOR = _make_spec(mavlink2.MAVLink_hil_sensor_message, HilSensor)
_STATE = _make_spec(mavlink2.MAVLink_hil_state_quaternion_message, HilStateQuaternion)
_GPS = _make_spec(mavlink2.MAVLink_hil_gps_message, HilGps)
_ACTUATORS = _make_spec(mavlink2.MAVLink_hil_actuator_controls_message, HilActuatorControls)
_BY_ID: dict[int, _Spec] = {s.msg_id: s for s in (_SENSOR, _STATE, _GPS, _ACTUATORS)}
_DECODERS: dict[int, tuple[bytes, int, Callable[[bytes, int], tuple[Any, ...]], Callable[[bytes], tuple[Any, ...]],
                           bytes, Callable[[tuple[Any, ...]], Any]]] = {
    s.msg_id: (s.crc_extra_byte, s.struct.size, s.struct.unpack_from, s.struct.unpack, s.zeros, s.build)
    for s in _BY_ID.values()}
"""What :func:`decode` needs per message id, as one tuple (one dict lookup per frame, no attribute lookups)."""

MSG_ID_HIL_SENSOR = _SENSOR.msg_id
MSG_ID_HIL_STATE_QUATERNION = _STATE.msg_id
MSG_ID_HIL_GPS = _GPS.msg_id
MSG_ID_HIL_ACTUATOR_CONTROLS = _ACTUATORS.msg_id


def _encode_error(spec: _Spec, values: tuple[Any, ...], exc: Exception) -> HilCodecError:
    """Find the offending value for a failed pack and describe it."""
    flat: list[Any] = []
    for j, v in enumerate(values):
        if j == spec.array_index:
            try:
                items = list(v)
            except TypeError:
                return HilCodecError(f"{spec.name}.{spec.wire_names[j]} must be a sequence of {spec.array_len} "
                                     f"numbers, got {v!r}")
            if len(items) != spec.array_len:
                return HilCodecError(f"{spec.name}.{spec.wire_names[j]} must have {spec.array_len} items, "
                                     f"got {len(items)}: {v!r}")
            flat.extend(items)
        else:
            flat.append(v)
    for name, fmt, v in zip(spec.flat_names, spec.flat_formats, flat, strict=True):
        try:
            struct.pack("<" + fmt, v)
        except (struct.error, OverflowError, TypeError) as field_exc:
            return HilCodecError(f"{spec.name}.{name} = {v!r} does not fit its MAVLink field ('{fmt}'): {field_exc}")
    return HilCodecError(f"{spec.name}: cannot encode: {exc}")


def _header_error(spec: _Spec, seq: int, sysid: int, compid: int, exc: Exception) -> HilCodecError:
    for name, v in (("seq", seq), ("sysid", sysid), ("compid", compid)):
        if not (isinstance(v, int) and 0 <= v <= 255):
            return HilCodecError(f"{spec.name}: {name} must be an integer 0..255, got {v!r}")
    return HilCodecError(f"{spec.name}: cannot encode the header: {exc}")


def _make_encoder(spec: _Spec, from_values: bool = False) -> Callable[[Any, int, int, int], bytes]:
    """An encoder for one message with everything it needs bound locally (the hot path: ~1 us).

    It takes a record, or with ``from_values`` the field values in wire order (arrays as sequences).
    """
    getter = spec.getter
    pack = spec.struct.pack
    header = _HEADER.pack
    checksum = _CHECKSUM.pack
    crc = _crc
    extra = spec.crc_extra_byte
    id_low, id_high = spec.header_id_low, spec.header_id_high
    # The values to pack, in wire order with the array expanded, from one generated expression, e.g. for
    # HIL_ACTUATOR_CONTROLS records ``(m.time_usec, m.flags, *m.controls, m.mode)`` and for HIL_STATE_QUATERNION
    # values ``(m[0], *m[1], m[2], ...)`` (cheaper than attrgetter plus slicing around the array).
    items = [f"{'*' if j == spec.array_index else ''}{f'm[{j}]' if from_values else f'm.{name}'}"
             for j, name in enumerate(spec.wire_names)]
    if from_values and spec.array_index < 0:
        items = ["*m"]  # the values are already flat (HIL_SENSOR)
    namespace: dict[str, Any] = {}
    exec(f"def flat(m):\n    return ({', '.join(items)},)\n", namespace)  # field names only
    flat: Callable[[Any], tuple[Any, ...]] = namespace["flat"]

    def encode_message(m: Any, seq: int, sysid: int, compid: int) -> bytes:
        try:
            payload = pack(*flat(m))
        except (struct.error, OverflowError, TypeError, IndexError) as exc:
            values = tuple(m) if from_values else getter(m)
            raise _encode_error(spec, values, exc) from exc
        payload = payload.rstrip(b"\x00") or payload[:1]  # MAVLink 2 trims trailing zeros, keeps one byte
        try:
            body = header(MAGIC_V2, len(payload), 0, 0, seq, sysid, compid, id_low, id_high) + payload
        except struct.error as exc:
            raise _header_error(spec, seq, sysid, compid, exc) from exc
        return body + checksum(crc(extra, crc(body[1:], _CRC_INIT)))

    return encode_message


encode_hil_sensor: Callable[[HilSensor, int, int, int], bytes] = _make_encoder(_SENSOR)
"""``encode_hil_sensor(m, seq, sysid, compid)``: one MAVLink 2 HIL_SENSOR frame; seq, sysid, compid 0..255."""
encode_hil_state_quaternion: Callable[[HilStateQuaternion, int, int, int], bytes] = _make_encoder(_STATE)
"""One MAVLink 2 HIL_STATE_QUATERNION frame."""
encode_hil_gps: Callable[[HilGps, int, int, int], bytes] = _make_encoder(_GPS)
"""One MAVLink 2 HIL_GPS frame."""
encode_hil_actuator_controls: Callable[[HilActuatorControls, int, int, int], bytes] = _make_encoder(_ACTUATORS)
"""One MAVLink 2 HIL_ACTUATOR_CONTROLS frame (``controls`` must hold 16 numbers)."""

HIL_SENSOR_WIRE_FIELDS: tuple[str, ...] = _SENSOR.wire_names
"""Field order of :func:`encode_hil_sensor_values` (pymavlink's ``ordered_fieldnames``)."""
HIL_STATE_QUATERNION_WIRE_FIELDS: tuple[str, ...] = _STATE.wire_names
"""Field order of :func:`encode_hil_state_quaternion_values`; ``attitude_quaternion`` as one 4-sequence."""
encode_hil_sensor_values: Callable[[Sequence[Any], int, int, int], bytes] = _make_encoder(_SENSOR, True)
"""HIL_SENSOR from a tuple of field values in :data:`HIL_SENSOR_WIRE_FIELDS` order, without making a record
(the simulator's per-frame path: a frozen record costs more to build than the frame costs to encode)."""
encode_hil_state_quaternion_values: Callable[[Sequence[Any], int, int, int], bytes] = _make_encoder(_STATE, True)
"""HIL_STATE_QUATERNION from field values in :data:`HIL_STATE_QUATERNION_WIRE_FIELDS` order."""


def encode(m: HilMessage, seq: int, sysid: int, compid: int) -> bytes:
    """Encode any of the four records (dispatch on its type)."""
    if isinstance(m, HilSensor):
        return encode_hil_sensor(m, seq, sysid, compid)
    if isinstance(m, HilStateQuaternion):
        return encode_hil_state_quaternion(m, seq, sysid, compid)
    if isinstance(m, HilGps):
        return encode_hil_gps(m, seq, sysid, compid)
    if isinstance(m, HilActuatorControls):
        return encode_hil_actuator_controls(m, seq, sysid, compid)
    raise TypeError(f"not a HIL record: {type(m).__name__}")


def frame_time_usec(datagram: bytes) -> int | None:
    """``time_usec`` of the first frame of a datagram if it is one of the four messages, else None.

    All four start their payload with ``time_usec`` (u64, the largest type first). No CRC check: a cheap
    peek for peers that only echo time (benchmarks); use :func:`decode` for anything else.
    """
    if len(datagram) < MIN_FRAME_LEN or datagram[0] != MAGIC_V2:
        return None
    msg_id = datagram[7] | (datagram[8] << 8) | (datagram[9] << 16)
    if msg_id not in _BY_ID:
        return None
    mlen = datagram[1]
    raw = bytes(datagram[HEADER_LEN:HEADER_LEN + min(mlen, 8)]).ljust(8, b"\x00")
    return int.from_bytes(raw, "little")


def decode(datagram: bytes | bytearray | memoryview, stats: DecodeStats | None = None) -> list[HilMessage]:
    """All HIL records in a datagram, in order; anything else is skipped and counted in ``stats``.

    Never raises on malformed input.
    """
    buf = bytes(datagram) if not isinstance(datagram, bytes) else datagram
    out: list[HilMessage] = []
    n = len(buf)
    off = 0
    bad = stats if stats is not None else DecodeStats()  # where the skipped frames are counted
    while off < n:
        if buf[off] != MAGIC_V2:
            nxt = buf.find(MAGIC_V2, off + 1)
            bad.garbage_bytes += (n if nxt < 0 else nxt) - off
            if nxt < 0:
                break
            off = nxt
            continue
        if n - off < MIN_FRAME_LEN:
            bad.truncated += 1
            break
        mlen = buf[off + 1]
        incompat = buf[off + 2]
        crc_at = off + HEADER_LEN + mlen
        end = crc_at + CHECKSUM_LEN
        if incompat:
            if incompat & ~IFLAG_SIGNED:
                bad.bad_flags += 1
                off += 1
                continue
            end += SIGNATURE_LEN
        if end > n:
            bad.truncated += 1
            off += 1
            continue
        dec = _DECODERS.get(buf[off + 7] | (buf[off + 8] << 8) | (buf[off + 9] << 16))
        if dec is None:
            bad.unknown_id += 1
            off = end
            continue
        crc_extra, size, unpack_from, unpack, zeros, build = dec
        if _crc(crc_extra, _crc(buf[off + 1:crc_at], _CRC_INIT)) != buf[crc_at] | (buf[crc_at + 1] << 8):
            bad.bad_crc += 1
            off += 1
            continue
        if mlen >= size:
            out.append(build(unpack_from(buf, off + HEADER_LEN)))
        else:
            out.append(build(unpack(buf[off + HEADER_LEN:crc_at] + zeros[mlen:])))
        off = end
    if stats is not None:
        stats.frames += len(out)
    return out


def decode_frame(datagram: bytes | bytearray | memoryview, stats: DecodeStats | None = None) -> SimFrame | None:
    """The lockstep frame in one simulator datagram (HIL_SENSOR + HIL_STATE_QUATERNION, HIL_GPS at the GPS
    rate), or None when the datagram lacks either of the first two. Skipped frames are counted in ``stats``.

    The one place that turns the sim's datagram into a :class:`~autopilot.hil.records.SimFrame`: the autopilot's
    sim link and the in-process runner both use it, so both see the same frames.
    """
    msgs = decode(datagram, stats)
    sensor: HilMessage | None = None
    state: HilMessage | None = None
    gps: HilMessage | None = None
    if len(msgs) == 2:  # the usual frame: [HIL_SENSOR, HIL_STATE_QUATERNION]
        sensor, state = msgs
    else:
        for rec in msgs:
            cls = type(rec)
            if cls is HilSensor:
                sensor = rec
            elif cls is HilStateQuaternion:
                state = rec
            elif cls is HilGps:
                gps = rec
    if type(sensor) is not HilSensor or type(state) is not HilStateQuaternion:
        return None
    return SimFrame(sensor, state, gps if type(gps) is HilGps else None)  # type: ignore[arg-type]
