"""Property-based tests (hypothesis; issue 15, item 3): the HIL codec against pymavlink, and the mission and
parameter protocol state machines under arbitrary traffic (duplicates, losses, reordering, garbage values).

Properties:
  - codec: for any field values of the four lockstep messages, our frame is byte-identical to pymavlink's and
    decodes to what pymavlink decodes; any bytes decode without raising;
  - mission protocol: whatever arrives in whatever order, it never raises, every reply packs, the vehicle's
    mission is only ever replaced by a complete upload of valid items (exactly what one upload sent), and a
    clean upload always completes;
  - parameter protocol: whatever PARAM_SET/READ/LIST traffic arrives, it never raises, every stored value stays
    finite and in its declared range, and every PARAM_SET of a known name is answered by its PARAM_VALUE.
"""

from __future__ import annotations

import dataclasses
import math
import os
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.flight.param_table import make_param_store
from autopilot.hil.codec import decode, encode
from autopilot.hil.records import HilActuatorControls, HilGps, HilSensor, HilStateQuaternion
from autopilot.mission.items import MissionItem, MissionResult
from autopilot.shell.mission_protocol import MissionProtocol
from autopilot.shell.param_protocol import ParamProtocol

SETTINGS = settings(max_examples=int(os.environ.get("QUADPILOT_HYPOTHESIS_EXAMPLES", "60")), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
"""60 examples per property in ``make test``; more on demand: ``QUADPILOT_HYPOTHESIS_EXAMPLES=5000``."""
MESSAGES = [(HilSensor, mavlink2.MAVLink_hil_sensor_message),
            (HilStateQuaternion, mavlink2.MAVLink_hil_state_quaternion_message),
            (HilGps, mavlink2.MAVLink_hil_gps_message),
            (HilActuatorControls, mavlink2.MAVLink_hil_actuator_controls_message)]
INT_RANGES = {"uint8_t": (0, 2**8 - 1), "int8_t": (-(2**7), 2**7 - 1), "uint16_t": (0, 2**16 - 1),
              "int16_t": (-(2**15), 2**15 - 1), "uint32_t": (0, 2**32 - 1), "int32_t": (-(2**31), 2**31 - 1),
              "uint64_t": (0, 2**64 - 1), "int64_t": (-(2**63), 2**63 - 1)}
GCS = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)


def field_strategy(ftype: str) -> st.SearchStrategy[Any]:
    if ftype == "float":
        return st.floats(width=32, allow_nan=True, allow_infinity=True)
    lo, hi = INT_RANGES[ftype]
    return st.one_of(st.integers(lo, hi), st.sampled_from([lo, hi, 0]))


@st.composite
def record_and_class(draw: st.DrawFn) -> tuple[Any, Any]:
    record_cls, msgcls = draw(st.sampled_from(MESSAGES))
    types = dict(zip(msgcls.fieldnames, msgcls.fieldtypes, strict=True))
    lengths = dict(zip(msgcls.ordered_fieldnames, msgcls.array_lengths, strict=True))
    kwargs = {}
    for name in msgcls.ordered_fieldnames:
        strat = field_strategy(types[name])
        kwargs[name] = tuple(draw(strat) for _ in range(lengths[name])) if lengths[name] else draw(strat)
    return record_cls(**kwargs), msgcls


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return bool(a == b)


@SETTINGS
@given(record_and_class(), st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))
def test_codec_frames_equal_pymavlinks_and_decode_to_its_values(rc: tuple[Any, Any], seq: int, sysid: int,
                                                                compid: int) -> None:
    record, msgcls = rc
    mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    values = {f.name: getattr(record, f.name) for f in dataclasses.fields(record)}
    theirs = bytes(msgcls(**{k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}).pack(mav))
    ours = encode(record, seq, sysid, compid)
    assert ours == theirs
    (back,) = decode(ours)
    parsed = mavlink2.MAVLink(None).decode(bytearray(theirs))
    for f in dataclasses.fields(record):
        assert _same(getattr(back, f.name), getattr(parsed, f.name)), f.name


@SETTINGS
@given(st.binary(max_size=600), st.lists(st.integers(0, 599), max_size=5))
def test_codec_decodes_any_bytes_without_raising(data: bytes, flips: list[int]) -> None:
    frame = bytearray(encode(HilActuatorControls(1, tuple([0.5] * 16), 0, 0), 0, 1, 1)) + bytearray(data)
    for i in flips:
        if i < len(frame):
            frame[i] ^= 0xFF
    for cut in (len(frame), len(frame) // 2, 7):
        decode(bytes(frame[:cut]))


# ------------------------------------------------------------------------------------------ mission protocol
def _wire(msg: Any) -> Any:
    out = mavlink2.MAVLink(None).decode(bytearray(msg.pack(GCS)))
    assert out is not None
    return out


def _item_msg(seq: int, x: int, z: float, command: int = 16, frame: int = 6) -> Any:
    return _wire(GCS.mission_item_int_encode(3, 1, seq, frame, command, 0, 1, 0.0, 1.0, 0.0, math.nan,
                                             x, 85455940, z, 0))


@st.composite
def mission_traffic(draw: st.DrawFn) -> list[tuple[str, Any]]:
    """A stream of (peer, message) a GCS (or two) might produce on a bad link, with bogus values."""
    events: list[tuple[str, Any]] = []
    for _ in range(draw(st.integers(1, 40))):
        peer = draw(st.sampled_from(["a", "a", "a", "b"]))
        kind = draw(st.sampled_from(["count", "item", "item", "item", "ack", "list", "req", "clear", "poll",
                                     "current"]))
        seq = draw(st.integers(0, 12))
        if kind == "count":
            msg = _wire(GCS.mission_count_encode(3, 1, draw(st.integers(0, 12)),
                                                 draw(st.sampled_from([0, 0, 1, 2, 255]))))
        elif kind == "item":
            z = draw(st.one_of(st.floats(-1e4, 1e4), st.sampled_from([math.nan, math.inf, -math.inf])))
            x = draw(st.one_of(st.integers(473000000, 474000000), st.integers(-(2**31), 2**31 - 1)))
            command = draw(st.sampled_from([16, 16, 22, 21, 20, 9999]))
            msg = _item_msg(seq, x, z, command, draw(st.sampled_from([6, 6, 3, 0, 1, 99])))
        elif kind == "ack":
            msg = _wire(GCS.mission_ack_encode(3, 1, draw(st.sampled_from([0, 1, 15])), 0))
        elif kind == "list":
            msg = _wire(GCS.mission_request_list_encode(3, 1, 0))
        elif kind == "req":
            msg = _wire(GCS.mission_request_int_encode(3, 1, seq, 0))
        elif kind == "clear":
            msg = _wire(GCS.mission_clear_all_encode(3, 1, draw(st.sampled_from([0, 1, 255]))))
        elif kind == "current":
            msg = _wire(GCS.mission_set_current_encode(3, 1, seq))
        else:
            msg = draw(st.floats(0.0, 3.0))
        events.append((peer, msg))
    return events


@SETTINGS
@given(mission_traffic())
def test_mission_protocol_never_raises_and_replaces_the_mission_only_with_a_complete_valid_upload(
        events: list[tuple[str, Any]]) -> None:
    mission: list[MissionItem] = []
    replaced: list[list[MissionItem]] = []

    def on_replaced(items: list[MissionItem]) -> None:
        assert [it.seq for it in items] == list(range(len(items)))
        replaced.append(list(items))
        mission[:] = items

    proto = MissionProtocol(3, 1, on_replaced, lambda: mission, lambda: mission.clear(), lambda s: True)
    now = 0.0
    for peer, msg in events:
        if isinstance(msg, float):
            now += msg
            out = proto.poll(now)
        else:
            now += 0.001
            out = proto.handle(msg, peer, now)
        for _, reply in out:
            reply.pack(mavlink2.MAVLink(None, srcSystem=3, srcComponent=1))  # every reply is a valid frame
    for items in replaced:
        assert all(math.isfinite(it.z) and it.command in (16, 22, 21, 20) for it in items)


@SETTINGS
@given(st.integers(1, 30), st.data())
def test_mission_upload_completes_despite_duplicates_and_reordered_items(n: int, data: st.DataObject) -> None:
    mission: list[MissionItem] = []
    proto = MissionProtocol(3, 1, lambda items: mission.__setitem__(slice(None), items), lambda: mission,
                            mission.clear, lambda s: True)
    out = proto.handle(_wire(GCS.mission_count_encode(3, 1, n, 0)), "a", 0.0)
    now = 0.0
    drops = 0
    for _ in range(20 * n):
        requested = [m.seq for _, m in out if m.get_type() == "MISSION_REQUEST_INT"]
        if any(m.get_type() == "MISSION_ACK" for _, m in out):
            break
        now += 0.01
        if requested:  # answer the request, sometimes with a stale duplicate first
            if requested[-1] > 0 and data.draw(st.booleans()):
                proto.handle(_item_msg(requested[-1] - 1, 473977420, 10.0), "a", now)
            drops = drops + 1 if drops < 3 and data.draw(st.integers(0, 4)) == 0 else 0  # lost: at most 3 in a row
            out = [] if drops else proto.handle(_item_msg(requested[-1], 473977420 + requested[-1], 10.0), "a", now)
        else:
            out = proto.poll(now + 2.0)
            now += 2.0
    acks = [m for _, m in out if m.get_type() == "MISSION_ACK"]
    assert acks and acks[0].type == MissionResult.ACCEPTED
    assert [it.x for it in mission] == [473977420 + i for i in range(n)]


# ------------------------------------------------------------------------------------------ parameter protocol
@SETTINGS
@given(st.lists(st.tuples(st.sampled_from(["set", "set", "read", "list", "poll"]),
                          st.integers(-2, 200),
                          st.one_of(st.floats(width=32), st.sampled_from([1e38, -1e38, 0.0])),
                          st.sampled_from([0, 9, 1, 2, 3, 4, 5, 6, 8, 10, 77]),
                          st.booleans()),
                max_size=40))
def test_param_protocol_never_raises_and_keeps_every_value_in_range(ops: list[tuple[str, int, float, int, bool]]
                                                                    ) -> None:
    store = make_param_store()
    names = list(store)
    proto = ParamProtocol(store, lambda name: None, sysid=3, compid=1)
    now = 0.0
    for kind, index, value, ptype, known in ops:
        now += 0.01
        name = names[index % len(names)] if known else f"NOPE_{index}"
        if kind == "set":
            out = proto.handle(_wire(GCS.param_set_encode(3, 1, name.encode(), value, ptype)), "a", now)
            if known:
                assert any(m.get_type() == "PARAM_VALUE" for _, m in out)
        elif kind == "read":
            out = proto.handle(_wire(GCS.param_request_read_encode(3, 1, name.encode(), index)), "a", now)
        elif kind == "list":
            out = proto.handle(_wire(GCS.param_request_list_encode(3, 1)), "a", now)
        else:
            out = proto.poll(now + 1.0)
        for _, reply in out:
            reply.pack(mavlink2.MAVLink(None, srcSystem=3, srcComponent=1))
    for name in names:
        spec, v = store.spec(name), store.get(name)
        assert math.isfinite(v) and spec.min <= v <= spec.max, name

