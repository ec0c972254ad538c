"""The lockstep protocol object (autopilot.hil.lockstep) with synthetic frames: both ends talking through the real
codec, repeats, resets, stale replies, the lockstep flag."""

from __future__ import annotations

import math

import pytest

from autopilot.hil.codec import decode, decode_frame, encode_hil_actuator_controls
from autopilot.hil.lockstep import (
    AutopilotSide,
    FrameKind,
    SensorValues,
    SimSide,
    StateValues,
    plant_commands,
    stamp_reply,
)
from autopilot.hil.records import FIELDS_RESET, FLAG_LOCKSTEP, HilActuatorControls, HilGps

FIELDS = 0b1101111111111
CONTROLS = (0.5, 0.6, 0.7, 0.8) + (0.0,) * 12


def sensor(t: int, fields: int = FIELDS) -> SensorValues:
    return (t, 0.1, -0.2, -9.8, 0.01, 0.02, 0.03, 0.2, 0.0, 0.4, 955.0, 0.0, 488.0, 15.0, fields, 0)


def state(t: int) -> StateValues:
    return (t, (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, 473977420, 85455940, 488000, 1, 2, 3, 4, 4, 0, 0, -1000)


def gps(t: int) -> HilGps:
    return HilGps(t, 3, 473977420, 85455940, 488000, 30, 50, 0, 0, 0, 0, 65535, 10)


def reply(t: int, controls: tuple[float, ...] = CONTROLS, mode: int = 129, flags: int = 1) -> HilActuatorControls:
    return HilActuatorControls(t, controls, mode, flags)


# ---- the simulator's end ---------------------------------------------------------------------------------------

def test_sim_side_encodes_a_frame_the_autopilot_decodes() -> None:
    sim = SimSide()
    data = sim.encode_frame(sensor(2000), state(2000), gps(1900))
    frame = decode_frame(data)
    assert frame is not None and frame.gps is not None
    assert frame.time_usec == sim.time_usec == 2000
    assert sim.datagram == data
    assert frame.gps.time_usec == 1900 and frame.state.lat == 473977420
    assert not frame.is_reset and not sim.frame_is_reset


def test_sim_side_sequence_numbers_count_every_message() -> None:
    sim = SimSide()
    seqs = []
    for k, with_gps in enumerate([True, False, True]):
        data = sim.encode_frame(sensor(k * 2000), state(k * 2000), gps(k * 2000) if with_gps else None)
        i = 0
        while i < len(data):  # MAVLink 2 frames back to back: seq at offset 4, payload length at offset 1
            seqs.append(data[i + 4])
            i += 12 + data[i + 1]
    assert seqs == [0, 1, 2, 3, 4, 5, 6, 7]


def test_reset_flags_exactly_the_next_frame() -> None:
    sim = SimSide()
    sim.encode_frame(sensor(4000), state(4000), None)
    sim.request_reset()
    first = decode_frame(sim.encode_frame(sensor(0), state(0), None))
    assert first is not None and first.is_reset and sim.frame_is_reset
    assert first.sensor.fields_updated == FIELDS | FIELDS_RESET
    second = decode_frame(sim.encode_frame(sensor(2000), state(2000), None))
    assert second is not None and not second.is_reset and not sim.frame_is_reset
    assert second.sensor.fields_updated == FIELDS


def test_take_reset_consumes_the_pending_reset() -> None:
    sim = SimSide()
    assert not sim.take_reset()
    sim.request_reset()
    assert sim.take_reset() and sim.frame_is_reset
    assert not sim.take_reset() and not sim.frame_is_reset


def test_stale_and_future_replies_are_not_taken() -> None:
    sim = SimSide()
    sim.encode_frame(sensor(6000), state(6000), None)
    msgs = [reply(4000), reply(8000), reply(6000, mode=1), reply(6000, mode=129), *decode(sim.datagram)]
    got = sim.reply_to_current(msgs)
    assert got == reply(6000, mode=1)  # the first reply to the current frame
    c = sim.counts
    # the second reply to the current frame counts as old (a duplicate), as does the one to an earlier frame
    assert (c.old_replies, c.future_replies, c.unexpected) == (2, 1, 2)


def test_no_reply_to_the_current_frame() -> None:
    sim = SimSide()
    sim.encode_frame(sensor(2000), state(2000), None)
    assert sim.reply_to_current([reply(0)]) is None
    assert sim.counts.old_replies == 1


# ---- the autopilot's end ----------------------------------------------------------------------------------------

def test_new_repeat_and_reset_frames() -> None:
    ap = AutopilotSide(1, 1)
    assert ap.receive(0, False) is FrameKind.NEW
    ap.answer(reply(0))
    assert ap.receive(0, False) is FrameKind.REPEAT
    assert ap.receive(2000, False) is FrameKind.NEW
    ap.answer(reply(2000))
    assert ap.receive(4000, True) is FrameKind.RESET  # FIELDS_RESET
    ap.answer(reply(4000))
    assert ap.receive(0, False) is FrameKind.RESET  # time went backwards
    assert ap.previous_time_usec == 4000 and ap.time_usec == 0


def test_a_repeat_needs_a_previous_reply() -> None:
    ap = AutopilotSide(1, 1)
    assert ap.receive(0, True) is FrameKind.NEW  # the first frame of a link is not a reset of it
    assert ap.receive(0, False) is FrameKind.NEW  # nothing answered yet: run control


def test_repeat_is_answered_with_the_same_bytes() -> None:
    ap = AutopilotSide(1, 1)
    ap.receive(2000, False)
    buf = ap.answer(reply(2000))
    assert ap.receive(2000, False) is FrameKind.REPEAT
    assert ap.last_reply_bytes == buf
    nxt = ap.answer(reply(2000))  # a new answer takes the next sequence number
    assert nxt[4] == (buf[4] + 1) & 0xFF


def test_answer_stamps_time_and_lockstep_flag() -> None:
    ap = AutopilotSide(7, 1)
    ap.receive(12000, False)
    buf = ap.answer(reply(0, flags=0))
    (decoded,) = decode(buf)
    assert isinstance(decoded, HilActuatorControls)
    assert decoded.time_usec == 12000 and decoded.flags & FLAG_LOCKSTEP
    assert buf[5] == 7  # sysid
    assert buf == encode_hil_actuator_controls(reply(12000, flags=1), 0, 7, 1)


def test_an_unencodable_reply_is_not_kept() -> None:
    ap = AutopilotSide(1, 1)
    ap.receive(2000, False)
    good = ap.answer(reply(2000))
    ap.receive(4000, False)
    with pytest.raises(ValueError):
        ap.answer(reply(4000, controls=(0.5,) * 3))
    assert ap.last_reply_bytes == good
    fallback = ap.fallback()
    assert fallback == reply(4000)  # the previous controls, for the current frame
    assert ap.answer(fallback)[4] == 1  # the failed reply took no sequence number


def test_fallback_before_any_reply_stops_the_motors() -> None:
    ap = AutopilotSide(1, 1)
    ap.receive(2000, False)
    assert ap.fallback() == HilActuatorControls(2000, (0.0,) * 16, 0, FLAG_LOCKSTEP)


def test_stamp_reply_keeps_a_correct_reply() -> None:
    r = reply(2000)
    assert stamp_reply(r, 2000) is r
    assert stamp_reply(r, 4000) == reply(4000)


# ---- the two ends together -----------------------------------------------------------------------------------

def test_one_frame_round_trip_and_a_resend() -> None:
    sim, ap = SimSide(), AutopilotSide(1, 1)
    answers = []
    for t in (0, 2000, 4000):
        frame = decode_frame(sim.encode_frame(sensor(t), state(t), None))
        assert frame is not None
        kind = ap.receive(frame.time_usec, frame.is_reset)
        assert kind is FrameKind.NEW
        buf = ap.answer(reply(0, controls=(t / 1e4,) * 16))
        if t == 2000:  # the reply is lost: the simulator resends the same bytes
            again = decode_frame(sim.datagram)
            assert again is not None and ap.receive(again.time_usec, again.is_reset) is FrameKind.REPEAT
            buf = ap.last_reply_bytes
        got = sim.reply_to_current(decode(buf))
        assert got is not None and got.time_usec == t
        answers.append(got.controls[0])
    assert answers == pytest.approx([0.0, 0.2, 0.4])
    assert sim.counts.old_replies == 0


# ---- commands for the plant -------------------------------------------------------------------------------------

def test_plant_commands() -> None:
    cmds, armed, finite = plant_commands(reply(0, mode=129))
    assert cmds == CONTROLS[:4] and armed and finite
    cmds, armed, finite = plant_commands(reply(0, controls=(math.nan, 0.5, math.inf, -math.inf) + (0.0,) * 12,
                                               mode=0))
    assert cmds == (0.0, 0.5, 0.0, 0.0) and not armed and not finite
    big = (1e308, 1e308, 1e308, 1e308) + (0.0,) * 12  # the sum overflows, the values are finite
    cmds, _, finite = plant_commands(reply(0, controls=big))
    assert cmds == big[:4] and finite
