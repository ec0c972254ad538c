"""Mission-protocol and robustness edge cases against the real processes (issue 4; MAVLINK_REQUIREMENTS.md 3, 4, 7).

``python -m sitl`` and ``python -m autopilot`` run on free loopback ports (tests/system/stack.py); a pymavlink
ground station (sysid 255, compid 190) talks to the autopilot's UDP server port. One stack serves the module at
``--speed 2`` (the mission protocol runs on the wall clock: 250 ms per request, 5 retries); each test brings its
own ground-station socket and, where it matters, first installs the "old" mission it later expects to find.

Covered: lost requests (re-requested after the timeout), duplicated and out-of-order items (dropped, the expected
seq re-requested), a stalled upload (given up after the retries with OPERATION_CANCELLED), a GCS-cancelled
upload, NaN/out-of-range coordinates and other invalid items (their specific MISSION_ACK), unsupported commands
(MAV_MISSION_UNSUPPORTED), the old mission kept after every failure, a second ground station denied during an
upload, download exactly as uploaded (frames 0, 3, 5, 6 and 2; INT and legacy float), MISSION_CLEAR_ALL, a
500-item upload; unknown COMMAND_LONG (exactly one UNSUPPORTED ACK), garbage and bad-CRC frames (an ARM among
them does nothing), frames addressed to other systems (ignored).
"""

from __future__ import annotations

import math
import socket
import struct
import time
from collections.abc import Iterator, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from _mav_client import (
    UPLOAD_REPLIES,
    WireItem,
    assert_same_mission,
    differences,
    download,
    download_count,
    download_items,
    expect_to_us,
    install,
    square_mission,
    upload,
    waypoint,
)
from failsafe_helpers import circle, rally_point, same
from failsafe_helpers import download as download_list
from failsafe_helpers import upload as upload_list
from pymavlink.dialects.v20 import common as m2
from stack import GcsClient, Stack, armed

ACCEPTED = m2.MAV_MISSION_ACCEPTED
RETRIES = 5
"""Retries per request the vehicle certainly makes (it makes up to 20, for lossy links, within 8 s)."""
GIVE_UP_S = 12.0
"""The vehicle gives up a stalled upload after 8 s without a new item (plus at most one 1.5 s retry timeout)."""
QUIET_S = 0.6
"""Listening this long (> 2 request timeouts of 250 ms) shows that the vehicle has stopped requesting."""
HOME_LAT_E7 = 473977420
HOME_LON_E7 = 85455940


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    with Stack(tmp_path_factory.mktemp("mission_edge"), speed="2") as st:
        yield st


@pytest.fixture
def gcs(stack: Stack) -> Iterator[GcsClient]:
    """A fresh ground-station socket per test (no replies left over from another test)."""
    with stack.client() as c:
        assert c.recv(timeout_s=5.0) is not None, "no telemetry from the autopilot"
        yield c
    assert stack.autopilot is not None and stack.autopilot.poll() is None, "the autopilot process died"
    assert "Traceback" not in stack.log_text(), "the autopilot logged an exception"


def collapse(seqs: Sequence[int]) -> list[int]:
    """Consecutive repeats merged: [0, 1, 1, 2] -> [0, 1, 2]."""
    return [s for i, s in enumerate(seqs) if i == 0 or seqs[i - 1] != s]


def old_mission() -> list[WireItem]:
    return square_mission(3, alt_m=20.0)


def new_mission(n: int = 4) -> list[WireItem]:
    return square_mission(n, alt_m=35.0, step_e7=1700)


def mission_msgs(gcs: GcsClient, duration_s: float) -> list[Any]:
    return list(gcs.messages(duration_s, UPLOAD_REPLIES))


def wait_armable(gcs: GcsClient, timeout_s: float = 30.0) -> Any:
    """The first SYS_STATUS that reports the pre-arm checks healthy (GPS and home valid)."""
    msg = gcs.recv("SYS_STATUS", timeout_s,
                   cond=lambda m: bool(m.onboard_control_sensors_health & m2.MAV_SYS_STATUS_PREARM_CHECK))
    assert msg is not None, "the vehicle never became armable (GPS/home)"
    return msg


# ---------------------------------------------------------------------------------------------- lost items
@pytest.mark.parametrize(("lost_seq", "drops"), [(0, 1), (2, 1), (3, 1), (1, RETRIES)],
                         ids=["first", "middle", "last", "middle-dropped-5-times"])
def test_unanswered_request_is_repeated_and_upload_completes(gcs: GcsClient, lost_seq: int, drops: int) -> None:
    items = new_mission(4)

    def answer(seq: int, nth: int) -> list[WireItem]:
        return [] if seq == lost_seq and nth <= drops else [items[seq]]

    log = upload(gcs, items, answer, linger_s=QUIET_S)
    assert log.ack_type == ACCEPTED, log
    assert log.request_types == {"MISSION_REQUEST_INT"}
    assert collapse(log.requests) == [0, 1, 2, 3], log.requests
    assert log.requests.count(lost_seq) >= drops + 1, log.requests
    # nothing beyond the lost seq was requested before it arrived
    first_after = len(log.requests) - log.requests[::-1].index(lost_seq)
    assert max(log.requests[:first_after]) == lost_seq, log.requests
    assert log.after_ack == [], f"requests after the final ACK: {log.after_ack}"
    assert_same_mission(items, download_items(gcs))


# ------------------------------------------------------------------------------ duplicates, out of order
def test_duplicated_and_out_of_order_items_are_dropped_and_upload_completes(gcs: GcsClient) -> None:
    items = new_mission(6)

    def answer(seq: int, nth: int) -> list[WireItem]:
        """Before the requested item: the previous one again (duplicate) and the next one (ahead of time)."""
        out = []
        if nth == 1 and seq > 0:
            out.append(items[seq - 1])
        if nth == 1 and seq + 1 < len(items):
            out.append(items[seq + 1])
        out.append(items[seq])
        return out

    log = upload(gcs, items, answer, linger_s=QUIET_S)
    assert log.ack_type == ACCEPTED, log
    assert collapse(log.requests) == list(range(len(items))), log.requests
    assert log.after_ack == []
    assert_same_mission(items, download_items(gcs))


@pytest.mark.parametrize("wrong_seq", [1, 2, 7, 65535])
def test_out_of_sequence_item_gets_the_expected_seq_requested_again(gcs: GcsClient, wrong_seq: int) -> None:
    items = new_mission(3)

    def answer(seq: int, nth: int) -> list[WireItem]:
        if seq == 0 and nth == 1:
            return [replace(items[min(wrong_seq, 2)], seq=wrong_seq)]
        return [items[seq]]

    log = upload(gcs, items, answer, linger_s=QUIET_S)
    assert log.requests[:2] == [0, 0], f"the expected seq 0 was not requested again: {log.requests}"
    assert log.ack_type == ACCEPTED, log
    assert collapse(log.requests) == [0, 1, 2], log.requests
    assert_same_mission(items, download_items(gcs))


# ------------------------------------------------------------------------------------ stall and cancel
def test_stalled_upload_is_given_up_after_the_retries_and_the_old_mission_kept(gcs: GcsClient) -> None:
    old = old_mission()
    install(gcs, old)
    items = new_mission(5)
    log = upload(gcs, items, lambda seq, nth: [] if seq == 2 else [items[seq]], timeout_s=GIVE_UP_S,
                 linger_s=QUIET_S)
    assert log.ack_type == m2.MAV_MISSION_OPERATION_CANCELLED, log
    assert log.requests[:2] == [0, 1] and set(log.requests[2:]) == {2}, log.requests
    assert len(log.requests[2:]) >= 1 + RETRIES, log.requests
    assert log.after_ack == [], f"still requesting after giving up: {log.after_ack}"
    assert_same_mission(old, download_items(gcs))
    # the vehicle is free again: the same ground station uploads the new mission
    install(gcs, items)


def test_late_item_after_the_vehicle_gave_up_is_ignored(gcs: GcsClient) -> None:
    old = old_mission()
    install(gcs, old)
    items = new_mission(3)
    log = upload(gcs, items, lambda seq, nth: [] if seq == 1 else [items[seq]], timeout_s=GIVE_UP_S)
    assert log.ack_type == m2.MAV_MISSION_OPERATION_CANCELLED, log
    for it in items[1:]:
        it.send_int(gcs)
    assert mission_msgs(gcs, QUIET_S) == [], "items after the timeout were answered"
    assert_same_mission(old, download_items(gcs))


@pytest.mark.parametrize("cancel_type", [m2.MAV_MISSION_OPERATION_CANCELLED, m2.MAV_MISSION_ERROR])
def test_upload_cancelled_by_the_ground_station_keeps_the_old_mission(gcs: GcsClient, cancel_type: int) -> None:
    old = old_mission()
    install(gcs, old)
    items = new_mission(3)

    def answer(seq: int, nth: int) -> list[WireItem]:
        if seq == 1:
            gcs.mav.mission_ack_send(gcs.target_system, 1, cancel_type, 0)
            return []
        return [items[seq]]

    log = upload(gcs, items, answer, timeout_s=0.2 + QUIET_S)
    assert log.ack is None, f"the vehicle answered our cancel: {log.ack}"
    assert log.requests == [0, 1], f"requests after the cancel: {log.requests}"
    # items arriving after the cancel change nothing and get no answer
    items[1].send_int(gcs)
    items[2].send_int(gcs)
    assert mission_msgs(gcs, QUIET_S) == []
    assert_same_mission(old, download_items(gcs))


# --------------------------------------------------------------------------------------- invalid items
_WP = waypoint(1, HOME_LAT_E7 + 500, HOME_LON_E7 + 500, 15.0, param1=0.0, param2=1.0, param3=0.0)
_TAKEOFF = WireItem(1, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT, m2.MAV_CMD_NAV_TAKEOFF, 0, 0, 10.0)
_LAND = WireItem(1, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, m2.MAV_CMD_NAV_LAND, HOME_LAT_E7, HOME_LON_E7, 0.0)
_LOITER = WireItem(1, m2.MAV_FRAME_GLOBAL_INT, m2.MAV_CMD_NAV_LOITER_TIME, HOME_LAT_E7, HOME_LON_E7, 500.0, 3.0)

INVALID_ITEMS = {
    "lat 123": (replace(_WP, x=1_230_000_000), m2.MAV_MISSION_INVALID_PARAM5_X),
    "lat -90.0000001": (replace(_WP, x=-900_000_001), m2.MAV_MISSION_INVALID_PARAM5_X),
    "land lat 91": (replace(_LAND, x=910_000_000), m2.MAV_MISSION_INVALID_PARAM5_X),
    "lon 200": (replace(_WP, y=2_000_000_000), m2.MAV_MISSION_INVALID_PARAM6_Y),
    "lon -180.5": (replace(_WP, y=-1_805_000_000), m2.MAV_MISSION_INVALID_PARAM6_Y),
    "loiter lon 200": (replace(_LOITER, y=2_000_000_000), m2.MAV_MISSION_INVALID_PARAM6_Y),
    "z NaN": (replace(_WP, z=math.nan), m2.MAV_MISSION_INVALID_PARAM7),
    "takeoff z NaN": (replace(_TAKEOFF, z=math.nan), m2.MAV_MISSION_INVALID_PARAM7),
    "z inf": (replace(_WP, z=math.inf), m2.MAV_MISSION_INVALID_PARAM7),
    "param1 inf": (replace(_WP, param1=math.inf), m2.MAV_MISSION_INVALID_PARAM1),
    "param4 -inf": (replace(_WP, param4=-math.inf), m2.MAV_MISSION_INVALID_PARAM4),
    "waypoint in LOCAL_NED": (replace(_WP, frame=m2.MAV_FRAME_LOCAL_NED), m2.MAV_MISSION_UNSUPPORTED_FRAME),
    "waypoint in MISSION frame": (replace(_WP, frame=m2.MAV_FRAME_MISSION), m2.MAV_MISSION_UNSUPPORTED_FRAME),
    "item of mission_type FENCE": (replace(_WP, mission_type=1), m2.MAV_MISSION_ERROR),
    "gimbal pitch/yaw 1000": (WireItem(1, m2.MAV_FRAME_MISSION, 1000, 0, 0, 0.0, -10.0, 0.0, math.nan, math.nan),
                              m2.MAV_MISSION_UNSUPPORTED),
    "gimbal configure 1001": (WireItem(1, m2.MAV_FRAME_MISSION, 1001, 0, 0, 0.0, -1.0, -1.0),
                              m2.MAV_MISSION_UNSUPPORTED),
    "loiter unlimited 17": (replace(_WP, command=m2.MAV_CMD_NAV_LOITER_UNLIM), m2.MAV_MISSION_UNSUPPORTED),
    "unknown command 31000": (WireItem(1, m2.MAV_FRAME_MISSION, 31000), m2.MAV_MISSION_UNSUPPORTED),
}


def _expect_rejected(gcs: GcsClient, log: Any, result: int, bad_seq: int) -> None:
    assert log.ack is not None, f"no MISSION_ACK for an invalid item: {log}"
    assert log.ack_type == result, f"MISSION_ACK type {log.ack_type}, expected {result}"
    assert log.ack.mission_type == 0
    assert log.requests == list(range(bad_seq + 1)), f"requests {log.requests}: not ended at the bad item"
    assert log.after_ack == [], f"still requesting after the rejection: {log.after_ack}"


@pytest.mark.parametrize("case", list(INVALID_ITEMS))
def test_invalid_item_gets_its_specific_ack_and_the_old_mission_is_kept(gcs: GcsClient, case: str) -> None:
    bad, result = INVALID_ITEMS[case]
    old = old_mission()
    install(gcs, old)
    items = new_mission(3)
    items[1] = bad
    _expect_rejected(gcs, upload(gcs, items, linger_s=QUIET_S), result, bad_seq=1)
    assert_same_mission(old, download_items(gcs))


@pytest.mark.parametrize(("x", "y", "z", "result"), [
    (math.nan, 8.5, 10.0, m2.MAV_MISSION_INVALID_PARAM5_X),
    (123.0, 8.5, 10.0, m2.MAV_MISSION_INVALID_PARAM5_X),
    (47.4, math.inf, 10.0, m2.MAV_MISSION_INVALID_PARAM6_Y),
    (47.4, -200.0, 10.0, m2.MAV_MISSION_INVALID_PARAM6_Y),
    (47.4, 8.5, math.nan, m2.MAV_MISSION_INVALID_PARAM7),
], ids=["lat NaN", "lat 123", "lon inf", "lon -200", "z NaN"])
def test_invalid_legacy_float_item_gets_its_specific_ack(gcs: GcsClient, x: float, y: float, z: float,
                                                        result: int) -> None:
    old = old_mission()
    install(gcs, old)
    good = new_mission(2)

    def answer(seq: int, nth: int) -> list[WireItem]:
        if seq == 0:
            good[0].send_float(gcs)
        else:
            gcs.mav.mission_item_send(gcs.target_system, 1, 1, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                      m2.MAV_CMD_NAV_WAYPOINT, 0, 1, 0.0, 1.0, 0.0, math.nan, x, y, z, 0)
        return []

    _expect_rejected(gcs, upload(gcs, good, answer, linger_s=QUIET_S), result, bad_seq=1)
    assert_same_mission(old, download_items(gcs))


def test_boundary_coordinates_are_accepted(gcs: GcsClient) -> None:
    items = [
        waypoint(0, 900_000_000, 1_800_000_000, 10.0, frame=m2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT),
        waypoint(1, -900_000_000, -1_800_000_000, -5.0, frame=m2.MAV_FRAME_GLOBAL_INT),
        waypoint(2, 0, 0, 0.0, frame=m2.MAV_FRAME_GLOBAL),
    ]
    install(gcs, items)


def test_too_many_items_no_space_and_old_mission_kept(gcs: GcsClient) -> None:
    old = old_mission()
    install(gcs, old)
    log = upload(gcs, [], count=65535, linger_s=QUIET_S)
    assert log.ack_type == m2.MAV_MISSION_NO_SPACE, log
    assert log.requests == [] and log.after_ack == []
    assert_same_mission(old, download_items(gcs))


def test_fence_and_rally_lists_are_stored_apart_from_the_mission(gcs: GcsClient) -> None:
    old = old_mission()
    install(gcs, old)
    lists = {m2.MAV_MISSION_TYPE_FENCE: [circle(0.0, 0.0, 500.0), circle(10.0, 10.0, 5.0, inclusion=False)],
             m2.MAV_MISSION_TYPE_RALLY: [rally_point(20.0, 0.0, 10.0), rally_point(0.0, 20.0, 12.0)]}
    for mission_type, items in lists.items():
        assert download_count(gcs, mission_type) == 0
        assert upload_list(gcs, items, mission_type) == ACCEPTED
        assert same(download_list(gcs, mission_type), items)
    assert_same_mission(old, download_items(gcs))
    for mission_type in lists:   # MISSION_CLEAR_ALL per type; the mission stays
        gcs.mav.mission_clear_all_send(gcs.target_system, 1, mission_type)
        ack = gcs.recv("MISSION_ACK", 2.0, cond=lambda m, t=mission_type: m.mission_type == t)
        assert ack is not None and ack.type == ACCEPTED
        assert download_count(gcs, mission_type) == 0
    assert_same_mission(old, download_items(gcs))
    gcs.mav.mission_count_send(gcs.target_system, 1, 2, 3)   # a list type MAVLink does not define
    ack = gcs.recv(UPLOAD_REPLIES, 2.0)
    assert ack is not None and ack.get_type() == "MISSION_ACK" and ack.type == m2.MAV_MISSION_UNSUPPORTED


# ------------------------------------------------------------------------------ repeats, lost final ACK
def test_repeated_mission_count_restarts_the_upload(gcs: GcsClient) -> None:
    first = new_mission(4)
    second = old_mission()[:2]
    restarted = False

    def answer(seq: int, nth: int) -> list[WireItem]:
        nonlocal restarted
        if seq == 2 and not restarted:
            restarted = True
            gcs.mav.mission_count_send(gcs.target_system, 1, len(second), 0)
            return []
        return [second[seq]] if restarted else [first[seq]]

    log = upload(gcs, first, answer, linger_s=QUIET_S)
    assert log.ack_type == ACCEPTED, log
    assert collapse(log.requests) == [0, 1, 2, 0, 1], log.requests
    assert_same_mission(second, download_items(gcs))


def test_last_item_resent_after_a_lost_ack_is_acked_again(gcs: GcsClient) -> None:
    items = new_mission(3)
    install(gcs, items)
    items[-1].send_int(gcs)
    ack = gcs.recv(UPLOAD_REPLIES, 2.0)
    assert ack is not None and ack.get_type() == "MISSION_ACK" and ack.type == ACCEPTED, f"{ack}"
    expect_to_us(gcs, ack)
    assert mission_msgs(gcs, QUIET_S) == []
    assert_same_mission(items, download_items(gcs))


# ------------------------------------------------------------------------------ second ground station
@pytest.mark.parametrize(("sysid", "compid"), [(255, 190), (254, 0)], ids=["same-ids-other-port", "sysid-254"])
def test_second_ground_station_is_denied_while_an_upload_runs(stack: Stack, gcs: GcsClient, sysid: int,
                                                              compid: int) -> None:
    items = new_mission(3)
    theirs = old_mission()
    with stack.client(source_system=sysid, source_component=compid) as other:
        assert other.wait_heartbeat() is not None
        denied: list[Any] = []

        def answer(seq: int, nth: int) -> list[WireItem]:
            if seq == 1 and not denied:
                other.mav.mission_count_send(other.target_system, 1, len(theirs), 0)
                reply = other.recv(UPLOAD_REPLIES, 2.0)
                assert reply is not None, "the second ground station got no answer"
                denied.append(reply)
                # its cancel and its stray item must not disturb our upload
                other.mav.mission_ack_send(other.target_system, 1, m2.MAV_MISSION_OPERATION_CANCELLED, 0)
                theirs[0].send_int(other)
            return [items[seq]]

        log = upload(gcs, items, answer, linger_s=QUIET_S)
        assert denied and denied[0].get_type() == "MISSION_ACK", denied
        expect_to_us(other, denied[0])
        assert (denied[0].type, denied[0].mission_type) == (m2.MAV_MISSION_DENIED, 0)
        assert log.ack_type == ACCEPTED, log
        assert collapse(log.requests) == [0, 1, 2], log.requests
        assert log.after_ack == []
        assert mission_msgs(other, 0.2) == [], "the second station got more than its DENIED"
        assert_same_mission(items, download_items(gcs))
        # once our upload is over, the other station may upload
        install(other, theirs)
        assert_same_mission(theirs, download_items(gcs))


# ------------------------------------------------------------------------------ download as uploaded
def mixed_mission() -> list[WireItem]:
    """Every supported command, frames 0, 3, 5, 6 and 2, negative coordinates, NaN and non-NaN params."""
    f = m2
    return [
        WireItem(0, f.MAV_FRAME_GLOBAL_RELATIVE_ALT, f.MAV_CMD_NAV_TAKEOFF, 0, 0, 10.0,
                 math.nan, math.nan, math.nan, math.nan, current=1),
        WireItem(1, f.MAV_FRAME_GLOBAL, f.MAV_CMD_NAV_WAYPOINT, 473977420, 85455940, 498.5, 2.5, 1.5, 0.0, 90.0),
        WireItem(2, f.MAV_FRAME_GLOBAL_RELATIVE_ALT, f.MAV_CMD_NAV_WAYPOINT, 473979001, 85458003, 12.25,
                 0.0, 2.0, 0.0, math.nan),
        WireItem(3, f.MAV_FRAME_MISSION, f.MAV_CMD_DO_CHANGE_SPEED, 0, 0, 0.0, 1.0, 3.5, -1.0, 0.0),
        WireItem(4, f.MAV_FRAME_GLOBAL_INT, f.MAV_CMD_NAV_WAYPOINT, 473981234, 85451111, 505.125,
                 1.0, 0.5, 0.0, -45.0, autocontinue=0),
        WireItem(5, f.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, f.MAV_CMD_NAV_WAYPOINT, -335000001, -1790000000, 7.75,
                 0.0, 1.0, 0.0, math.nan),
        WireItem(6, f.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, f.MAV_CMD_NAV_LOITER_TIME, 473977999, 85455555, 15.0,
                 5.0, 0.0, 0.0, 0.0),
        WireItem(7, f.MAV_FRAME_MISSION, f.MAV_CMD_NAV_DELAY, 0, 0, 0.0, 2.0, -1.0, -1.0, -1.0),
        WireItem(8, f.MAV_FRAME_GLOBAL_INT, f.MAV_CMD_NAV_LAND, 473977420, 85455940, 488.0, 0.0, 0.0, 0.0, math.nan),
        WireItem(9, f.MAV_FRAME_MISSION, f.MAV_CMD_NAV_RETURN_TO_LAUNCH),
    ]


def test_download_returns_every_item_exactly_as_uploaded(gcs: GcsClient) -> None:
    items = mixed_mission()
    install(gcs, items)  # uploads, downloads one request at a time and compares every field
    assert_same_mission(items, download_items(gcs, batch=len(items)))  # all requests outstanding at once
    # legacy MISSION_REQUEST -> MISSION_ITEM: float degrees for global frames, raw values for frame 2
    legacy = download(gcs, legacy=True, batch=4)
    for it, msg in zip(items, legacy, strict=True):
        scale = 1e-7 if it.frame != m2.MAV_FRAME_MISSION else 1.0
        got = WireItem(msg.seq, msg.frame, msg.command, 0, 0, msg.z, msg.param1, msg.param2, msg.param3,
                       msg.param4, msg.current, msg.autocontinue, msg.mission_type)
        assert differences(replace(it, x=0, y=0), got) == [], (it, msg)
        assert np.float32(msg.x) == np.float32(it.x * scale) and np.float32(msg.y) == np.float32(it.y * scale), (
            it, msg)
    # a request beyond the end
    gcs.mav.mission_request_int_send(gcs.target_system, 1, len(items), 0)
    ack = gcs.recv(["MISSION_ACK", "MISSION_ITEM_INT"], 2.0)
    assert ack is not None and ack.get_type() == "MISSION_ACK", f"{ack}"
    expect_to_us(gcs, ack)
    assert ack.type == m2.MAV_MISSION_INVALID_SEQUENCE


def test_legacy_float_upload_is_stored_at_float32_precision(gcs: GcsClient) -> None:
    items = [it for it in mixed_mission() if it.frame in (m2.MAV_FRAME_GLOBAL, m2.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                                          m2.MAV_FRAME_MISSION)]
    items = [it.with_seq(i) for i, it in enumerate(items)]
    log = upload(gcs, items, legacy=True)
    assert log.ack_type == ACCEPTED, log
    assert log.request_types == {"MISSION_REQUEST_INT"}, "the vehicle must always request MISSION_ITEM_INT"
    expected = [replace(it, x=_via_float32(it.x, it.frame), y=_via_float32(it.y, it.frame)) for it in items]
    assert_same_mission(expected, download_items(gcs))


def _via_float32(value: int, frame: int) -> int:
    """What a degE7 coordinate becomes after a trip through MISSION_ITEM's float32 degrees."""
    if frame == m2.MAV_FRAME_MISSION:
        return int(np.float32(value))
    return int(round(float(np.float32(value * 1e-7)) * 1e7))


# --------------------------------------------------------------------------------------------- clearing
def test_mission_clear_all(gcs: GcsClient) -> None:
    install(gcs, old_mission())
    gcs.mav.mission_clear_all_send(gcs.target_system, 1, 0)
    ack = gcs.recv("MISSION_ACK", 2.0)
    assert ack is not None, "no MISSION_ACK for MISSION_CLEAR_ALL"
    expect_to_us(gcs, ack)
    assert (ack.type, ack.mission_type) == (ACCEPTED, 0)
    current = gcs.recv("MISSION_CURRENT", 3.0, cond=lambda m: m.total == 0)
    assert current is not None, "no MISSION_CURRENT with total 0 after the clear"
    assert current.mission_state == m2.MISSION_STATE_NO_MISSION
    assert download_count(gcs) == 0
    gcs.mav.mission_request_int_send(gcs.target_system, 1, 0, 0)
    ack = gcs.recv(["MISSION_ACK", "MISSION_ITEM_INT"], 2.0)
    assert ack is not None and ack.get_type() == "MISSION_ACK" and ack.type == m2.MAV_MISSION_INVALID_SEQUENCE
    # an upload of 0 items clears too
    install(gcs, old_mission())
    log = upload(gcs, [], linger_s=QUIET_S)
    assert log.ack_type == ACCEPTED and log.requests == [] and log.after_ack == [], log
    assert download_count(gcs) == 0


# ------------------------------------------------------------------------------------------- big mission
def test_500_item_upload_and_download(gcs: GcsClient) -> None:
    n = 500
    items = [waypoint(i, HOME_LAT_E7 + 37 * i, HOME_LON_E7 - 53 * i, 10.0 + 0.25 * i, param1=0.0, param2=1.0,
                      param3=0.0, current=1 if i == 0 else 0) for i in range(n)]
    log = upload(gcs, items, timeout_s=60.0)
    assert log.ack_type == ACCEPTED, f"{log.ack}, requests up to {max(log.requests, default=None)}"
    assert collapse(log.requests) == list(range(n))
    assert_same_mission(items, download_items(gcs, batch=25))


# ------------------------------------------------------------------------------------------- commands
def test_unknown_command_long_gets_exactly_one_unsupported_ack(gcs: GcsClient) -> None:
    gcs.command_long(31000, [1, 2, 3, 4, 5, 6, 7])
    acks = list(gcs.messages(1.2, "COMMAND_ACK"))  # a duplicate ACK would come within ms
    assert len(acks) == 1, f"{len(acks)} ACKs: {acks}"
    expect_to_us(gcs, acks[0])
    assert (acks[0].command, acks[0].result) == (31000, m2.MAV_RESULT_UNSUPPORTED)
    gcs.mav.command_int_send(gcs.target_system, 1, m2.MAV_FRAME_GLOBAL_INT, 31000, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    acks = list(gcs.messages(1.2, "COMMAND_ACK"))
    assert len(acks) == 1 and (acks[0].command, acks[0].result) == (31000, m2.MAV_RESULT_UNSUPPORTED), acks


def _arm_frame(arm: bool = True, mavlink1: bool = False) -> bytes:
    msg = m2.MAVLink_command_long_message(1, 1, m2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1.0 if arm else 0.0,
                                          0, 0, 0, 0, 0, 0)
    return bytes(msg.pack(m2.MAVLink(None, 255, 190), force_mavlink1=mavlink1))


def _flip(frame: bytes, index: int) -> bytes:
    b = bytearray(frame)
    b[index] ^= 0xFF
    return bytes(b)


def _unknown_message_frame() -> bytes:
    """A MAVLink 2 frame with a message id that no dialect knows (CRC unverifiable)."""
    payload = bytes(range(12))
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, 9, 255, 190, 0xC350, 0x0B)
    return header + payload + b"\x12\x34"


def _disarm(gcs: GcsClient) -> None:
    gcs.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [0, 21196])
    hb = gcs.wait_heartbeat(cond=lambda m: not armed(m))
    assert hb is not None, "could not disarm"


def test_garbage_and_bad_crc_arm_are_ignored(gcs: GcsClient) -> None:
    errors_before = wait_armable(gcs).errors_comm  # armable: an ARM acted on would arm
    good = _arm_frame()
    v1 = _arm_frame(mavlink1=True)
    bad_frames = [
        _flip(good, len(good) - 1),  # last CRC byte
        _flip(good, len(good) - 2),  # first CRC byte
        _flip(good, 10),  # a payload byte (param1): the CRC no longer matches
        _flip(v1, len(v1) - 1),  # MAVLink 1, bad CRC
    ]
    # self-contained junk: nothing that ends in the middle of a frame header (that case: the test below)
    garbage = [b"", b"\x00", bytes(range(253)), b"hello vehicle\r\n", bytes(2000), _unknown_message_frame()]
    try:
        for data in bad_frames + garbage:
            gcs.conn.write(data)
        gcs.conn.write(b"".join(bad_frames) + b"\x01\x02\x03")  # the bad frames glued into one datagram
        # a valid command right after the junk is answered, and only it; heartbeats go on, disarmed
        gcs.command_long(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION])
        got = list(gcs.messages(2.5, ["COMMAND_ACK", "HEARTBEAT", "SYS_STATUS"]))
        acks = [(m.command, m.result) for m in got if m.get_type() == "COMMAND_ACK"]
        assert acks == [(m2.MAV_CMD_REQUEST_MESSAGE, m2.MAV_RESULT_ACCEPTED)], f"expected only this ACK: {acks}"
        beats = [m for m in got if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
        assert len(beats) >= 2, "heartbeats stopped"
        assert not any(armed(hb) for hb in beats), "a bad-CRC ARM armed the vehicle"
        statuses = [m for m in got if m.get_type() == "SYS_STATUS"]
        assert statuses and statuses[-1].errors_comm >= errors_before + 2 * len(bad_frames), (
            errors_before, statuses[-1:])
        # the very frame we corrupted, sent intact, does arm: the bad copies were refused for their CRC only
        gcs.conn.write(good)
        arm_acks = [(a.command, a.result) for a in gcs.messages(1.0, "COMMAND_ACK")]
        assert arm_acks == [(m2.MAV_CMD_COMPONENT_ARM_DISARM, m2.MAV_RESULT_ACCEPTED)], arm_acks
        assert gcs.wait_heartbeat(cond=armed, timeout_s=3.0) is not None
    finally:
        _disarm(gcs)


@pytest.mark.parametrize("junk", [b"\xfd\xff", b"\xfd" * 300, bytes(range(256)), _arm_frame()[:9]],
                         ids=["fd-ff", "fd-x300", "bytes-0-255", "truncated-arm"])
def test_a_datagram_ending_in_a_partial_frame_does_not_swallow_the_next_one(gcs: GcsClient, junk: bytes) -> None:
    """Over UDP every datagram holds whole frames (MAVLink UDP transport): junk in one datagram must not cost
    the valid command in the next (MAVLINK_REQUIREMENTS.md 7: truncated frames ignored)."""
    gcs.conn.write(junk)
    gcs.command_long(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION])
    acks = [(a.command, a.result) for a in gcs.messages(1.0, "COMMAND_ACK")]
    assert acks == [(m2.MAV_CMD_REQUEST_MESSAGE, m2.MAV_RESULT_ACCEPTED)], acks


def test_frames_for_other_systems_and_own_echo_are_ignored(stack: Stack, gcs: GcsClient) -> None:
    old = old_mission()
    install(gcs, old)
    wait_armable(gcs)
    try:
        for target in ((99, 1), (1, 100)):
            gcs.command_long(m2.MAV_CMD_COMPONENT_ARM_DISARM, [1], target_system=target[0],
                             target_component=target[1])
            gcs.mav.mission_clear_all_send(*target, 0)
            gcs.mav.mission_count_send(*target, 2, 0)
            gcs.mav.mission_request_list_send(*target, 0)
            gcs.mav.mission_request_int_send(*target, 0, 0)
        # a frame claiming to come from the vehicle itself (sysid 1): an echo, dropped
        echo = m2.MAVLink(None, 1, 1)
        gcs.conn.write(m2.MAVLink_mission_clear_all_message(1, 1, 0).pack(echo))
        gcs.conn.write(m2.MAVLink_command_long_message(1, 1, m2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0,
                                                       0).pack(echo))
        got = list(gcs.messages(1.2, [*UPLOAD_REPLIES, "COMMAND_ACK", "MISSION_COUNT", "MISSION_ITEM_INT",
                                      "HEARTBEAT"]))
        replies = [m for m in got if m.get_type() != "HEARTBEAT"]
        assert replies == [], f"answered frames not addressed to it: {replies}"
        beats = [m for m in got if m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1]
        assert beats and not any(armed(hb) for hb in beats), "armed by a frame for another system"
        assert_same_mission(old, download_items(gcs))
        # broadcast target (0, 0) is for everyone, this vehicle included
        gcs.mav.mission_request_list_send(0, 0, 0)
        count = gcs.recv("MISSION_COUNT", 2.0)
        assert count is not None and count.count == len(old)
    finally:
        hb = gcs.wait_heartbeat()
        if hb is None or armed(hb):
            _disarm(gcs)


def test_raw_socket_junk_from_a_new_peer_does_not_disturb_an_upload(stack: Stack, gcs: GcsClient) -> None:
    """Garbage from another address while an upload runs: the upload completes, nothing answers the junk."""
    items = new_mission(4)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(0.05)
        target = ("127.0.0.1", stack.gcs_port)

        def answer(seq: int, nth: int) -> list[WireItem]:
            sock.sendto(bytes(range(253)) + _flip(_arm_frame(), 12), target)
            return [items[seq]]

        log = upload(gcs, items, answer, linger_s=QUIET_S)
        assert log.ack_type == ACCEPTED, log
        assert collapse(log.requests) == [0, 1, 2, 3]
        assert_same_mission(items, download_items(gcs))
        time.sleep(0.2)
        got = b""
        try:
            while True:
                data = sock.recv(65535)
                got += data
        except TimeoutError:
            pass
        # the junk peer only ever gets telemetry (if any), never a reply to its frames
        parser = m2.MAVLink(None, 255, 190)
        parser.robust_parsing = True
        msgs = parser.parse_buffer(got) or []
        assert not [m for m in msgs if m.get_type() in ("COMMAND_ACK", "MISSION_ACK")], msgs
    finally:
        sock.close()
