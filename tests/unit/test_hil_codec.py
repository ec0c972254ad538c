"""The hand-written HIL codec against pymavlink: byte-identical frames, same decoded values, robust decode."""

from __future__ import annotations

import dataclasses
import math
import struct
from typing import Any

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.hil import codec as hil_codec
from autopilot.hil.codec import DecodeStats, HilCodecError, decode, encode
from autopilot.hil.records import HilActuatorControls, HilGps, HilSensor, HilStateQuaternion, SimFrame

MESSAGES: list[tuple[type, Any]] = [
    (HilSensor, mavlink2.MAVLink_hil_sensor_message),
    (HilStateQuaternion, mavlink2.MAVLink_hil_state_quaternion_message),
    (HilGps, mavlink2.MAVLink_hil_gps_message),
    (HilActuatorControls, mavlink2.MAVLink_hil_actuator_controls_message),
]
IDS = [r.__name__ for r, _ in MESSAGES]

INT_RANGES = {
    "uint8_t": (0, 2**8 - 1), "int8_t": (-(2**7), 2**7 - 1),
    "uint16_t": (0, 2**16 - 1), "int16_t": (-(2**15), 2**15 - 1),
    "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1),
    "uint64_t": (0, 2**64 - 1), "int64_t": (-(2**63), 2**63 - 1),
}


def random_value(rng: np.random.Generator, ftype: str, specials: bool) -> int | float:
    if ftype == "float":
        pick = rng.integers(0, 10)
        if specials and pick == 0:
            return float(rng.choice([math.inf, -math.inf, math.nan]))
        if pick == 1:
            return 0.0
        if pick == 2:
            return -0.0
        return float(np.float32(rng.normal() * 10.0 ** rng.integers(-6, 7)))
    lo, hi = INT_RANGES[ftype]
    pick = rng.integers(0, 6)
    if pick == 0:
        return 0
    if pick == 1:
        return lo if rng.random() < 0.5 else hi
    return int(rng.integers(lo, hi, endpoint=True, dtype=np.uint64 if lo == 0 else np.int64))


def random_record(rng: np.random.Generator, record_cls: type, msgcls: Any, specials: bool = False) -> Any:
    """A random record; often with the trailing wire fields zero so that MAVLink 2 trims them."""
    types = dict(zip(msgcls.fieldnames, msgcls.fieldtypes, strict=True))
    lengths = dict(zip(msgcls.ordered_fieldnames, msgcls.array_lengths, strict=True))
    wire = list(msgcls.ordered_fieldnames)
    zero_from = len(wire)
    if rng.random() < 0.5:
        zero_from = int(rng.integers(0, len(wire)))
    kwargs: dict[str, Any] = {}
    for j, name in enumerate(wire):
        def value(name: str = name, j: int = j) -> int | float:
            if j >= zero_from:
                return 0.0 if types[name] == "float" else 0
            return random_value(rng, types[name], specials)
        kwargs[name] = tuple(value() for _ in range(lengths[name])) if lengths[name] else value()
    return record_cls(**kwargs)


def pymavlink_frame(record: Any, msgcls: Any, seq: int, sysid: int, compid: int) -> bytes:
    mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    values = {f.name: getattr(record, f.name) for f in dataclasses.fields(record)}
    return bytes(msgcls(**{k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}).pack(mav))


def record_from_pymavlink(msg: Any, record_cls: type) -> Any:
    kwargs = {}
    for f in dataclasses.fields(record_cls):
        v = getattr(msg, f.name)
        kwargs[f.name] = tuple(v) if isinstance(v, list) else v
    return record_cls(**kwargs)


@pytest.mark.parametrize("record_cls,msgcls", MESSAGES, ids=IDS)
def test_encode_is_byte_identical_to_pymavlink(record_cls: type, msgcls: Any) -> None:
    rng = np.random.default_rng(107)
    trimmed = 0
    for _ in range(400):
        rec = random_record(rng, record_cls, msgcls, specials=True)
        seq, sysid, compid = (int(x) for x in rng.integers(0, 256, size=3))
        ours = encode(rec, seq, sysid, compid)
        assert ours == pymavlink_frame(rec, msgcls, seq, sysid, compid), rec
        trimmed += ours[1] < msgcls.unpacker.size
    assert trimmed > 100, "the random messages must exercise MAVLink 2 payload trimming"


@pytest.mark.parametrize("record_cls,msgcls", MESSAGES, ids=IDS)
def test_all_zero_message_keeps_one_payload_byte(record_cls: type, msgcls: Any) -> None:
    types = dict(zip(msgcls.fieldnames, msgcls.fieldtypes, strict=True))
    lengths = dict(zip(msgcls.ordered_fieldnames, msgcls.array_lengths, strict=True))
    zero = {n: 0.0 if types[n] == "float" else 0 for n in msgcls.fieldnames}
    zeroed = record_cls(**{n: (zero[n],) * lengths[n] if lengths[n] else zero[n] for n in msgcls.fieldnames})
    frame = encode(zeroed, 3, 1, 1)
    assert frame[1] == 1
    assert frame == pymavlink_frame(zeroed, msgcls, 3, 1, 1)
    assert decode(frame) == [zeroed]


@pytest.mark.parametrize("record_cls,msgcls", MESSAGES, ids=IDS)
def test_decodes_pymavlink_frames_to_pymavlinks_values(record_cls: type, msgcls: Any) -> None:
    rng = np.random.default_rng(115)
    parser = mavlink2.MAVLink(None)
    for _ in range(300):
        rec = random_record(rng, record_cls, msgcls)
        frame = pymavlink_frame(rec, msgcls, int(rng.integers(0, 256)), 1, 1)
        stats = DecodeStats()
        (ours,) = decode(frame, stats)
        theirs = record_from_pymavlink(parser.decode(bytearray(frame)), record_cls)
        assert ours == theirs
        assert type(ours) is record_cls
        assert stats.frames == 1 and stats.skipped == 0


def test_decoded_values_are_the_float32_of_what_was_sent() -> None:
    sent = HilSensor(123, 0.1, -9.80665, 1e-7, 0.0, 0.0, 0.0, 0.21, 0.015, 0.43, 955.3, 0.0, 488.123, 21.5,
                     0b1101111111111, 0)
    (got,) = decode(encode(sent, 0, 1, 1))
    assert isinstance(got, HilSensor)
    assert got.time_usec == 123
    assert got.xacc == struct.unpack("<f", struct.pack("<f", 0.1))[0]
    assert got.pressure_alt == pytest.approx(488.123, abs=1e-4)
    assert got.fields_updated == sent.fields_updated


def test_several_frames_in_one_datagram_decode_in_order() -> None:
    rng = np.random.default_rng(113)
    records = [random_record(rng, r, m) for r, m in MESSAGES for _ in range(3)]
    order = rng.permutation(len(records))
    records = [records[i] for i in order]
    datagram = b"".join(encode(r, i % 256, 1, 1) for i, r in enumerate(records))
    stats = DecodeStats()
    assert decode(datagram, stats) == records
    assert stats.frames == len(records) and stats.skipped == 0


def test_decode_frame_assembles_the_sim_datagram() -> None:
    rng = np.random.default_rng(7)
    by_cls = {r: random_record(rng, r, m) for r, m in MESSAGES}
    sensor, state, gps = by_cls[HilSensor], by_cls[HilStateQuaternion], by_cls[HilGps]
    two = encode(sensor, 0, 1, 1) + encode(state, 1, 1, 1)
    assert hil_codec.decode_frame(two) == SimFrame(sensor, state, None)
    assert hil_codec.decode_frame(two + encode(gps, 2, 1, 1)) == SimFrame(sensor, state, gps)
    # a datagram without HIL_SENSOR or HIL_STATE_QUATERNION is no frame
    assert hil_codec.decode_frame(encode(sensor, 0, 1, 1) + encode(gps, 2, 1, 1)) is None
    assert hil_codec.decode_frame(b"\xfd\x00junk") is None


def _actuators(t: int) -> HilActuatorControls:
    return HilActuatorControls(t, (0.5, 0.25, 0.125, 1.0) + (0.0,) * 12, 129, 1)


def test_bad_crc_is_skipped_and_counted_and_the_next_frame_survives() -> None:
    good, bad = encode(_actuators(1), 0, 1, 1), bytearray(encode(_actuators(2), 1, 1, 1))
    bad[20] ^= 0x40
    stats = DecodeStats()
    assert decode(bytes(bad) + good, stats) == [_actuators(1)]
    assert stats.bad_crc == 1 and stats.frames == 1


def test_a_damaged_checksum_byte_is_a_bad_crc() -> None:
    frame = bytearray(encode(_actuators(1), 0, 1, 1))
    frame[-1] ^= 0xFF
    stats = DecodeStats()
    assert decode(bytes(frame), stats) == []
    assert stats.bad_crc == 1


def test_truncated_frame_is_counted_after_the_complete_ones() -> None:
    a, b = encode(_actuators(1), 0, 1, 1), encode(_actuators(2), 1, 1, 1)
    for cut in (1, 5, 11, len(b) - 1):
        stats = DecodeStats()
        assert decode(a + b[:cut], stats) == [_actuators(1)]
        assert stats.truncated >= 1, cut


def test_unknown_message_id_is_skipped_and_counted() -> None:
    mav = mavlink2.MAVLink(None, 1, 1)
    heartbeat = bytes(mav.heartbeat_encode(2, 12, 0, 0, 0).pack(mav))
    stats = DecodeStats()
    assert decode(heartbeat + encode(_actuators(7), 0, 1, 1), stats) == [_actuators(7)]
    assert stats.unknown_id == 1 and stats.frames == 1


def test_mavlink1_frames_and_garbage_are_skipped_without_raising() -> None:
    mav = mavlink2.MAVLink(None, 1, 1)
    v1 = bytes(mav.hil_actuator_controls_encode(5, [0.5] * 16, 129, 1).pack(mav, force_mavlink1=True))
    stats = DecodeStats()
    assert decode(b"hello" + v1 + encode(_actuators(9), 0, 1, 1), stats) == [_actuators(9)]
    assert stats.garbage_bytes >= 5


def test_signed_frames_are_decoded_with_the_signature_skipped() -> None:
    mav = mavlink2.MAVLink(None, 1, 1)
    mav.signing.secret_key = bytes(range(32))
    mav.signing.link_id = 1
    mav.signing.sign_outgoing = True
    signed = bytes(mav.hil_actuator_controls_encode(11, [0.5] * 16, 129, 1).pack(mav))
    assert signed[2] & 1
    got = decode(signed + encode(_actuators(12), 0, 1, 1))
    assert [m.time_usec for m in got] == [11, 12]


def test_unknown_incompat_flags_are_counted() -> None:
    frame = bytearray(encode(_actuators(1), 0, 1, 1))
    frame[2] = 0x02
    stats = DecodeStats()
    assert decode(bytes(frame), stats) == []
    assert stats.bad_flags == 1


def _frame_with_payload(msgcls: Any, payload: bytes) -> bytes:
    head = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, 0, 1, 1, msgcls.id & 0xFFFF, msgcls.id >> 16)
    crc = mavlink2.x25crc(head[1:] + payload)
    crc.accumulate(bytes((msgcls.crc_extra,)))
    return head + payload + struct.pack("<H", crc.crc)


def test_longer_payload_than_known_is_cut_and_zero_length_is_zero_padded() -> None:
    msgcls = mavlink2.MAVLink_hil_actuator_controls_message
    full = msgcls.unpacker.pack(42, 1, *([0.5] * 16), 129)
    stats = DecodeStats()
    (longer,) = decode(_frame_with_payload(msgcls, full + b"\x07\x07\x07"), stats)
    assert longer == HilActuatorControls(42, (0.5,) * 16, 129, 1)
    (empty,) = decode(_frame_with_payload(msgcls, b""), stats)
    assert empty == HilActuatorControls(0, (0.0,) * 16, 0, 0)
    assert stats.skipped == 0


def test_random_junk_never_raises() -> None:
    rng = np.random.default_rng(93)
    good = encode(_actuators(3), 0, 1, 1)
    for _ in range(3000):
        n = int(rng.integers(0, 200))
        junk = bytearray(rng.integers(0, 256, size=n, dtype=np.uint8).tobytes())
        if n > 12 and rng.random() < 0.5:  # plant plausible headers
            junk[int(rng.integers(0, n - 12))] = 0xFD
        if rng.random() < 0.3:  # mutate a good frame
            junk = bytearray(good)
            junk[int(rng.integers(0, len(junk)))] = int(rng.integers(0, 256))
        stats = DecodeStats()
        out = decode(bytes(junk), stats)
        assert all(isinstance(m, (HilSensor, HilStateQuaternion, HilGps, HilActuatorControls)) for m in out)
    assert decode(b"") == [] and decode(bytearray(good)) == [_actuators(3)] and decode(memoryview(good)) == [
        _actuators(3)]


def test_encode_errors_name_the_field_and_value() -> None:
    with pytest.raises(HilCodecError, match=r"HIL_GPS\.satellites_visible = 300"):
        encode(HilGps(0, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 300), 0, 1, 1)
    with pytest.raises(HilCodecError, match=r"HIL_ACTUATOR_CONTROLS\.controls must have 16 items, got 4"):
        encode(HilActuatorControls(0, (0.5,) * 4, 129, 1), 0, 1, 1)
    with pytest.raises(HilCodecError, match=r"HIL_STATE_QUATERNION\.vx = 40000"):
        encode(HilStateQuaternion(0, (1.0, 0.0, 0.0, 0.0), 0, 0, 0, 0, 0, 0, 40000, 0, 0, 0, 0, 0, 0, 0), 0, 1, 1)
    with pytest.raises(HilCodecError, match=r"HIL_SENSOR\.xacc = 1e\+39"):
        encode(HilSensor(0, 1e39, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0), 0, 1, 1)
    with pytest.raises(HilCodecError, match=r"seq must be an integer 0\.\.255, got 256"):
        encode(_actuators(0), 256, 1, 1)


def test_frame_time_peek() -> None:
    assert hil_codec.frame_time_usec(encode(_actuators(123456789), 0, 1, 1)) == 123456789
    assert hil_codec.frame_time_usec(encode(_actuators(0), 0, 1, 1)) == 0
    assert hil_codec.frame_time_usec(b"\x00" * 20) is None
