"""The mission protocol, vehicle side, driven with real pymavlink messages (packed and parsed; no sockets).

Every message a "GCS" sends is packed with the GCS's MAVLink object and parsed by a vehicle-side
parser, and everything the protocol returns is packed and parsed back, so the wire encoding is
exercised in both directions. Time is passed in explicitly.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Hashable
from dataclasses import dataclass
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mission.items import MavCmd, MavFrame, MissionItem, MissionItemError, MissionResult
from autopilot.shell.mission_protocol import (
    BROADCAST,
    DEFAULT_MAX_RETRIES,
    DEFAULT_MAX_RTO_S,
    DEFAULT_MIN_RTO_S,
    DEFAULT_STALL_TIMEOUT_S,
    MissionProtocol,
)

SYSID = 3
LAT_E7 = 473977420
LON_E7 = 85455940


@dataclass
class Verdict:
    accepted: bool
    text: str


class FakeVehicle:
    """Stands in for the core: holds the active mission, records the callbacks."""

    def __init__(self) -> None:
        self.mission: list[MissionItem] = []
        self.replaced = 0
        self.cleared = 0
        self.current: int | None = None
        self.refuse_mission: MissionItemError | None = None
        self.set_current_result: bool | Verdict = True

    def on_mission_replaced(self, items: list[MissionItem]) -> None:
        if self.refuse_mission is not None:
            raise self.refuse_mission
        self.mission = list(items)
        self.replaced += 1

    def on_clear(self) -> None:
        self.mission = []
        self.cleared += 1

    def on_set_current(self, seq: int) -> bool | Verdict:
        if self.set_current_result is True:
            self.current = seq
        return self.set_current_result


class Gcs:
    """One ground station: packs what it sends, parses what the vehicle returns to it."""

    def __init__(self, peer: Hashable, sysid: int = 255, compid: int = 190) -> None:
        self.peer = peer
        self.sysid = sysid
        self.compid = compid
        self.mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)

    def wire(self, msg: mavlink2.MAVLink_message) -> mavlink2.MAVLink_message:
        """``msg`` as the vehicle's parser sees it after the wire."""
        decoded = mavlink2.MAVLink(None).decode(bytearray(msg.pack(self.mav)))
        assert decoded is not None
        return decoded

    def count(self, n: int, mission_type: int = 0) -> mavlink2.MAVLink_message:
        return self.wire(self.mav.mission_count_encode(SYSID, 1, n, mission_type))

    def item(self, item: MissionItem) -> mavlink2.MAVLink_message:
        return self.wire(self.mav.mission_item_int_encode(SYSID, 1, **item.int_fields()))

    def legacy_item(self, item: MissionItem) -> mavlink2.MAVLink_message:
        return self.wire(self.mav.mission_item_encode(SYSID, 1, **item.float_fields()))

    def ack(self, result: int) -> mavlink2.MAVLink_message:
        return self.wire(self.mav.mission_ack_encode(SYSID, 1, result, 0))


VEHICLE_PACKER = mavlink2.MAVLink(None, srcSystem=SYSID, srcComponent=1)


def parsed(out: list[tuple[Hashable, mavlink2.MAVLink_message]]) -> list[tuple[Hashable, Any]]:
    """What the vehicle's replies look like on the wire."""
    result = []
    for peer, msg in out:
        decoded = mavlink2.MAVLink(None).decode(bytearray(msg.pack(VEHICLE_PACKER)))
        result.append((peer, decoded))
    return result


def waypoints(n: int, frame: int = MavFrame.GLOBAL_RELATIVE_ALT_INT) -> list[MissionItem]:
    return [
        MissionItem(
            seq=i, frame=frame, command=MavCmd.NAV_WAYPOINT, current=int(i == 0), param1=0.0, param2=1.5,
            param4=math.nan, x=LAT_E7 + 1000 * i, y=LON_E7 - 700 * i, z=10.0 + i,
        )
        for i in range(n)
    ]


@pytest.fixture
def vehicle() -> FakeVehicle:
    return FakeVehicle()


@pytest.fixture
def proto(vehicle: FakeVehicle) -> MissionProtocol:
    return MissionProtocol(
        SYSID, 1, vehicle.on_mission_replaced, lambda: vehicle.mission, vehicle.on_clear, vehicle.on_set_current
    )


def only(out: list[tuple[Hashable, mavlink2.MAVLink_message]]) -> tuple[Hashable, Any]:
    msgs = parsed(out)
    assert len(msgs) == 1, [m.get_type() for _, m in msgs]
    return msgs[0]


def expect_request(out: list[tuple[Hashable, mavlink2.MAVLink_message]], gcs: Gcs, seq: int) -> None:
    peer, msg = only(out)
    assert peer == gcs.peer
    assert msg.get_type() == "MISSION_REQUEST_INT"
    assert (msg.seq, msg.target_system, msg.target_component, msg.mission_type) == (seq, gcs.sysid, gcs.compid, 0)


def expect_ack(
    out: list[tuple[Hashable, mavlink2.MAVLink_message]], gcs: Gcs, result: int, mission_type: int = 0
) -> None:
    acks = [(p, m) for p, m in parsed(out) if m.get_type() == "MISSION_ACK"]
    assert len(acks) == 1, [m.get_type() for _, m in parsed(out)]
    peer, msg = acks[0]
    assert peer == gcs.peer
    assert (msg.type, msg.target_system, msg.target_component, msg.mission_type) == (
        result, gcs.sysid, gcs.compid, mission_type
    )


def upload(proto: MissionProtocol, gcs: Gcs, items: list[MissionItem], t0_s: float = 0.0) -> None:
    """A complete, loss-free upload that must end in ACCEPTED."""
    expect_request(proto.handle(gcs.count(len(items)), gcs.peer, t0_s), gcs, 0)
    for i, item in enumerate(items):
        out = proto.handle(gcs.item(item), gcs.peer, t0_s + 0.01 * (i + 1))
        if i + 1 < len(items):
            expect_request(out, gcs, i + 1)
        else:
            expect_ack(out, gcs, MissionResult.ACCEPTED)


def same(a: MissionItem, b: MissionItem) -> bool:
    fa, fb = a.int_fields(), b.int_fields()
    return all(fa[k] == fb[k] or (math.isnan(fa[k]) and math.isnan(fb[k])) for k in fa)


# ---------------------------------------------------------------------------------------------- upload


def test_upload_happy_path_replaces_mission_once_at_the_end(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    items = waypoints(4)
    expect_request(proto.handle(gcs.count(4), gcs.peer, 0.0), gcs, 0)
    for i in range(3):
        expect_request(proto.handle(gcs.item(items[i]), gcs.peer, 0.1 * (i + 1)), gcs, i + 1)
        assert vehicle.replaced == 0  # staged, not yet active
    expect_ack(proto.handle(gcs.item(items[3]), gcs.peer, 0.4), gcs, MissionResult.ACCEPTED)
    assert vehicle.replaced == 1
    assert all(same(a, b) for a, b in zip(vehicle.mission, items, strict=True))
    assert not proto.upload_in_progress
    assert proto.poll(10.0) == []


def test_lost_item_is_re_requested_after_the_timeout_and_the_upload_completes(
    proto: MissionProtocol, vehicle: FakeVehicle
) -> None:
    gcs = Gcs("udp:a")
    items = waypoints(3)
    proto.handle(gcs.count(3), gcs.peer, 0.0)
    assert proto.rtts.rto_s((gcs.peer, gcs.sysid, gcs.compid)) == 0.25  # not measured yet: the spec's 250 ms
    expect_request(proto.handle(gcs.item(items[0]), gcs.peer, 0.05), gcs, 1)
    # the 50 ms round trip was measured: RTO = SRTT + 4 RTTVAR = 0.05 + 4 * 0.025 (RFC 6298)
    rto = proto.rtts.rto_s((gcs.peer, gcs.sysid, gcs.compid))
    assert rto == pytest.approx(0.15)
    # GIVEN the answer to request 1 is lost
    assert proto.poll(0.05 + rto - 0.001) == []
    expect_request(proto.poll(0.05 + rto + 0.001), gcs, 1)  # WHEN the timeout passes THEN the seq is asked again
    backed_off = proto.rtts.rto_s((gcs.peer, gcs.sysid, gcs.compid))
    assert backed_off == pytest.approx(1.5 * rto)  # AND the next wait is longer
    assert proto.poll(0.05 + rto + backed_off) == []  # the retry restarted the timer
    expect_request(proto.handle(gcs.item(items[1]), gcs.peer, 0.45), gcs, 2)
    expect_ack(proto.handle(gcs.item(items[2]), gcs.peer, 0.50), gcs, MissionResult.ACCEPTED)
    assert vehicle.replaced == 1 and len(vehicle.mission) == 3


def test_lost_request_for_item_zero_is_retried(proto: MissionProtocol) -> None:
    gcs = Gcs("udp:a")
    proto.handle(gcs.count(2), gcs.peer, 0.0)
    expect_request(proto.poll(0.3), gcs, 0)


def test_duplicate_and_out_of_order_items_are_dropped_and_the_expected_seq_re_requested(
    proto: MissionProtocol, vehicle: FakeVehicle
) -> None:
    gcs = Gcs("udp:a")
    items = waypoints(4)
    proto.handle(gcs.count(4), gcs.peer, 0.0)
    proto.handle(gcs.item(items[0]), gcs.peer, 0.01)
    expect_request(proto.handle(gcs.item(items[1]), gcs.peer, 0.02), gcs, 2)
    # a duplicate of item 1 arriving at once (the GCS answered a retry too): dropped, request 2 already in flight
    assert proto.handle(gcs.item(items[1]), gcs.peer, 0.021) == []
    # a duplicate later: dropped, 2 re-requested
    expect_request(proto.handle(gcs.item(items[1]), gcs.peer, 0.10), gcs, 2)
    # out of order: item 3 while 2 is expected -> dropped, 2 re-requested
    bogus3 = MissionItem(seq=3, frame=MavFrame.GLOBAL_INT, command=MavCmd.NAV_LAND, x=1, y=2, z=3.0)
    expect_request(proto.handle(gcs.item(bogus3), gcs.peer, 0.20), gcs, 2)
    expect_request(proto.handle(gcs.item(items[2]), gcs.peer, 0.21), gcs, 3)
    expect_ack(proto.handle(gcs.item(items[3]), gcs.peer, 0.22), gcs, MissionResult.ACCEPTED)
    assert vehicle.replaced == 1
    assert all(same(a, b) for a, b in zip(vehicle.mission, items, strict=True))


def test_stalled_upload_gives_up_after_the_stall_timeout_with_backed_off_retries_and_keeps_the_old_mission(
    proto: MissionProtocol, vehicle: FakeVehicle
) -> None:
    gcs = Gcs("udp:a")
    old = waypoints(2)
    upload(proto, gcs, old)
    new = waypoints(3, frame=MavFrame.GLOBAL_INT)
    proto.handle(gcs.count(3), gcs.peer, 10.0)
    proto.handle(gcs.item(new[0]), gcs.peer, 10.0)
    sent_at = [10.0]
    t = 10.0
    result: list[tuple[Hashable, Any]] = []
    while t < 100.0 and not result:
        t += 0.005
        for peer, msg in parsed(proto.poll(t)):
            if msg.get_type() == "MISSION_REQUEST_INT":
                assert msg.seq == 1 and peer == gcs.peer
                sent_at.append(t)
            elif msg.get_type() == "MISSION_ACK":
                result.append((peer, msg))
    assert 5 <= len(sent_at) - 1 <= DEFAULT_MAX_RETRIES
    assert result and result[0][1].type == MissionResult.OPERATION_CANCELLED
    # given up at the first retry due after 8 s without a new item
    assert DEFAULT_STALL_TIMEOUT_S <= t - 10.0 <= DEFAULT_STALL_TIMEOUT_S + DEFAULT_MAX_RTO_S + 0.01
    waits = [b - a for a, b in itertools.pairwise(sent_at)]
    assert all(b >= a - 0.006 for a, b in itertools.pairwise(waits))  # backed off, never shorter
    assert max(waits) <= DEFAULT_MAX_RTO_S + 0.006 and min(waits) >= DEFAULT_MIN_RTO_S
    assert vehicle.replaced == 1 and all(same(a, b) for a, b in zip(vehicle.mission, old, strict=True))
    assert not proto.upload_in_progress and proto.poll(30.0) == []
    # a late item of the abandoned upload does nothing
    assert proto.handle(gcs.item(new[1]), gcs.peer, 30.0) == []


def test_stalled_upload_does_not_block_another_peer_after_giving_up(proto: MissionProtocol) -> None:
    a, b = Gcs("udp:a"), Gcs("udp:b", sysid=245)
    proto.handle(a.count(3), a.peer, 0.0)
    # b arrives while a's upload is stalled but not yet given up: denied
    expect_ack(proto.handle(b.count(1), b.peer, 1.0), b, MissionResult.DENIED)
    # b arrives after a's upload would have been given up, poll() not having run: a is told, b may upload
    out = proto.handle(b.count(1), b.peer, 1.0 + DEFAULT_STALL_TIMEOUT_S + DEFAULT_MAX_RTO_S)
    expect_ack([o for o in out if o[0] == a.peer], a, MissionResult.OPERATION_CANCELLED)
    expect_request([o for o in out if o[0] == b.peer], b, 0)


def test_cancelled_upload_keeps_the_old_mission(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    old = waypoints(2)
    upload(proto, gcs, old)
    new = waypoints(3, frame=MavFrame.GLOBAL)
    proto.handle(gcs.count(3), gcs.peer, 1.0)
    proto.handle(gcs.item(new[0]), gcs.peer, 1.1)
    assert proto.handle(gcs.ack(MissionResult.OPERATION_CANCELLED), gcs.peer, 1.2) == []
    assert not proto.upload_in_progress
    assert proto.poll(5.0) == []  # no more requests
    assert proto.handle(gcs.item(new[1]), gcs.peer, 5.1) == []
    assert vehicle.replaced == 1 and all(same(a, b) for a, b in zip(vehicle.mission, old, strict=True))


def test_ack_from_another_peer_does_not_cancel(proto: MissionProtocol) -> None:
    a, b = Gcs("udp:a"), Gcs("udp:b")
    proto.handle(a.count(2), a.peer, 0.0)
    proto.handle(b.ack(MissionResult.OPERATION_CANCELLED), b.peer, 0.1)
    assert proto.upload_in_progress


@pytest.mark.parametrize(
    "bad,result",
    [
        (dict(x=910000000), MissionResult.INVALID_PARAM5_X),
        (dict(y=-1810000000), MissionResult.INVALID_PARAM6_Y),
        (dict(z=math.nan), MissionResult.INVALID_PARAM7),
        (dict(param1=math.inf), MissionResult.INVALID_PARAM1),
        (dict(param3=-math.inf), MissionResult.INVALID_PARAM3),
        (dict(command=1001), MissionResult.UNSUPPORTED),  # DO_GIMBAL_MANAGER_CONFIGURE from MAVSDK
        (dict(frame=MavFrame.LOCAL_NED), MissionResult.UNSUPPORTED_FRAME),
        (dict(mission_type=2), MissionResult.ERROR),
    ],
)
def test_invalid_item_is_refused_with_the_specific_ack_and_old_mission_kept(
    proto: MissionProtocol, vehicle: FakeVehicle, bad: dict[str, Any], result: int
) -> None:
    gcs = Gcs("udp:a")
    old = waypoints(1)
    upload(proto, gcs, old)
    new = waypoints(3)
    proto.handle(gcs.count(3), gcs.peer, 1.0)
    proto.handle(gcs.item(new[0]), gcs.peer, 1.1)
    broken = MissionItem(**{**new[1].int_fields(), **bad})
    out = parsed(proto.handle(gcs.item(broken), gcs.peer, 1.2))
    expect_ack([(p, m) for p, m in out if m.get_type() == "MISSION_ACK"], gcs, result)
    assert any(m.get_type() == "STATUSTEXT" for _, m in out)
    assert not proto.upload_in_progress and proto.poll(5.0) == []
    assert vehicle.replaced == 1 and all(same(a, b) for a, b in zip(vehicle.mission, old, strict=True))


def test_legacy_item_with_nan_latitude_is_refused(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    proto.handle(gcs.count(1), gcs.peer, 0.0)
    msg = gcs.wire(gcs.mav.mission_item_encode(SYSID, 1, 0, 3, 16, 0, 1, 0, 0, 0, 0, math.nan, 8.5, 10.0, 0))
    out = proto.handle(msg, gcs.peer, 0.1)
    expect_ack([o for o in out if o[1].get_type() == "MISSION_ACK"], gcs, MissionResult.INVALID_PARAM5_X)
    assert vehicle.replaced == 0


def test_nan_params_are_accepted_as_default(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    takeoff = MissionItem(seq=0, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=MavCmd.NAV_TAKEOFF, x=0, y=0, z=5.0)
    upload(proto, gcs, [takeoff])  # MAVSDK style: p1..p4 NaN
    assert math.isnan(vehicle.mission[0].param1)


def test_second_peer_is_denied_while_an_upload_runs(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    a = Gcs("udp:a")
    b = Gcs("udp:b", sysid=245, compid=190)
    same_link_other_sysid = Gcs("udp:a", sysid=254)
    items = waypoints(2)
    proto.handle(a.count(2), a.peer, 0.0)
    expect_ack(proto.handle(b.count(5), b.peer, 0.05), b, MissionResult.DENIED)
    expect_ack(proto.handle(same_link_other_sysid.count(0), a.peer, 0.06), same_link_other_sysid, MissionResult.DENIED)
    assert proto.handle(b.item(items[0]), b.peer, 0.07) == []  # b's items are ignored
    expect_request(proto.handle(a.item(items[0]), a.peer, 0.1), a, 1)
    expect_ack(proto.handle(a.item(items[1]), a.peer, 0.2), a, MissionResult.ACCEPTED)
    assert vehicle.cleared == 0 and vehicle.replaced == 1
    # now b may upload
    expect_request(proto.handle(b.count(1), b.peer, 0.3), b, 0)


def test_repeated_count_from_the_same_peer_restarts_the_upload(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    items = waypoints(2)
    proto.handle(gcs.count(5), gcs.peer, 0.0)
    proto.handle(gcs.item(waypoints(5)[0]), gcs.peer, 0.1)
    expect_request(proto.handle(gcs.count(2), gcs.peer, 0.5), gcs, 0)
    proto.handle(gcs.item(items[0]), gcs.peer, 0.6)
    expect_ack(proto.handle(gcs.item(items[1]), gcs.peer, 0.7), gcs, MissionResult.ACCEPTED)
    assert len(vehicle.mission) == 2


def test_final_item_resent_after_completion_is_acked_again(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    items = waypoints(3)
    upload(proto, gcs, items)
    expect_ack(proto.handle(gcs.item(items[2]), gcs.peer, 1.0), gcs, MissionResult.ACCEPTED)
    assert vehicle.replaced == 1
    assert proto.handle(gcs.item(items[1]), gcs.peer, 1.1) == []  # other strays are ignored
    assert proto.handle(Gcs("udp:b").item(items[2]), "udp:b", 1.2) == []  # only for the uploader


def test_count_zero_clears_the_mission(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    upload(proto, gcs, waypoints(2))
    expect_ack(proto.handle(gcs.count(0), gcs.peer, 1.0), gcs, MissionResult.ACCEPTED)
    assert vehicle.cleared == 1 and vehicle.mission == []


def test_too_many_items_no_space(proto: MissionProtocol) -> None:
    gcs = Gcs("udp:a")
    expect_ack([o for o in proto.handle(gcs.count(10001), gcs.peer, 0.0) if o[1].get_type() == "MISSION_ACK"],
               gcs, MissionResult.NO_SPACE)
    assert not proto.upload_in_progress


def test_a_500_waypoint_upload_fits(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    upload(proto, gcs, waypoints(500))
    assert len(vehicle.mission) == 500


def test_upload_with_legacy_items_is_requested_with_request_int(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    items = waypoints(2, frame=MavFrame.GLOBAL_RELATIVE_ALT)
    proto.handle(gcs.count(2), gcs.peer, 0.0)
    expect_request(proto.handle(gcs.legacy_item(items[0]), gcs.peer, 0.1), gcs, 1)
    expect_ack(proto.handle(gcs.legacy_item(items[1]), gcs.peer, 0.2), gcs, MissionResult.ACCEPTED)
    # float32 degrees on the wire: within half a float32 ulp at 47 deg (1.9e-6 deg, 0.2 m)
    for got, sent in zip(vehicle.mission, items, strict=True):
        assert abs(got.x - sent.x) <= 20 and abs(got.y - sent.y) <= 20 and got.frame == sent.frame


def test_mission_refused_by_the_core_keeps_the_old_one(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    vehicle.refuse_mission = MissionItemError(MissionResult.DENIED, "mission", "cannot replace now")
    proto.handle(gcs.count(1), gcs.peer, 0.0)
    out = proto.handle(gcs.item(waypoints(1)[0]), gcs.peer, 0.1)
    expect_ack([o for o in out if o[1].get_type() == "MISSION_ACK"], gcs, MissionResult.DENIED)
    assert vehicle.mission == []


@pytest.mark.parametrize("mission_type", [1, 2])
def test_fence_and_rally_uploads_are_unsupported(proto: MissionProtocol, mission_type: int) -> None:
    gcs = Gcs("udp:a")
    expect_ack(proto.handle(gcs.count(3, mission_type), gcs.peer, 0.0), gcs, MissionResult.UNSUPPORTED, mission_type)
    assert not proto.upload_in_progress


def test_messages_for_other_systems_or_components_are_ignored(proto: MissionProtocol) -> None:
    gcs = Gcs("udp:a")
    assert proto.handle(gcs.wire(gcs.mav.mission_count_encode(SYSID + 1, 1, 3, 0)), gcs.peer, 0.0) == []
    assert proto.handle(gcs.wire(gcs.mav.mission_count_encode(SYSID, 2, 3, 0)), gcs.peer, 0.0) == []
    assert proto.handle(gcs.wire(gcs.mav.heartbeat_encode(6, 8, 0, 0, 4)), gcs.peer, 0.0) == []
    expect_request(proto.handle(gcs.wire(gcs.mav.mission_count_encode(0, 0, 3, 0)), gcs.peer, 0.0), gcs, 0)


# ---------------------------------------------------------------------------------------------- download


def mixed_mission() -> list[MissionItem]:
    return [
        MissionItem(seq=0, frame=MavFrame.GLOBAL, command=MavCmd.NAV_WAYPOINT, current=1, param1=0.0, param2=0.0,
                    param3=0.0, param4=0.0, x=LAT_E7, y=LON_E7, z=488.0),  # MAVProxy's home line
        MissionItem(seq=1, frame=MavFrame.GLOBAL_RELATIVE_ALT, command=MavCmd.NAV_TAKEOFF, x=0, y=0, z=5.0),
        MissionItem(seq=2, frame=MavFrame.MISSION, command=MavCmd.DO_CHANGE_SPEED, param1=1.0, param2=3.5,
                    param3=-1.0, param4=0.0),
        MissionItem(seq=3, frame=MavFrame.GLOBAL_INT, command=MavCmd.NAV_LOITER_TIME, param1=2.0, param3=3.0,
                    x=LAT_E7 + 5, y=LON_E7 - 3, z=500.25),
        MissionItem(seq=4, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=MavCmd.NAV_WAYPOINT, autocontinue=0,
                    param1=1.0, param2=0.5, param4=-90.0, x=-LAT_E7, y=-LON_E7 * 20, z=-2.0),
        MissionItem(seq=5, frame=MavFrame.MISSION, command=MavCmd.NAV_DELAY, param1=4.0, param2=-1.0, param3=-1.0,
                    param4=-1.0),
        MissionItem(seq=6, frame=MavFrame.MISSION, command=MavCmd.NAV_RETURN_TO_LAUNCH),
    ]


def test_download_returns_exactly_what_was_uploaded(proto: MissionProtocol) -> None:
    up, down = Gcs("udp:a"), Gcs("udp:b", sysid=245)
    items = mixed_mission()
    upload(proto, up, items)
    peer, count = only(proto.handle(down.wire(down.mav.mission_request_list_encode(SYSID, 1, 0)), down.peer, 1.0))
    assert (peer, count.get_type(), count.count, count.target_system, count.target_component) == (
        down.peer, "MISSION_COUNT", len(items), down.sysid, down.compid
    )
    got = []
    for seq in range(len(items)):
        peer, msg = only(proto.handle(down.wire(down.mav.mission_request_int_encode(SYSID, 1, seq, 0)), down.peer, 1.1))
        assert msg.get_type() == "MISSION_ITEM_INT" and peer == down.peer
        assert (msg.target_system, msg.target_component) == (down.sysid, down.compid)
        got.append(MissionItem.from_int_message(msg))
    assert all(same(a, b) for a, b in zip(got, items, strict=True))
    # the final ACK of the download is ignored
    assert proto.handle(down.ack(MissionResult.ACCEPTED), down.peer, 1.2) == []


def test_download_is_stateless_and_any_seq_can_be_asked_again(proto: MissionProtocol) -> None:
    gcs = Gcs("udp:a")
    upload(proto, gcs, mixed_mission())
    for seq in (4, 1, 4, 6, 0):
        _, msg = only(proto.handle(gcs.wire(gcs.mav.mission_request_int_encode(SYSID, 1, seq, 0)), gcs.peer, 2.0))
        assert msg.seq == seq and msg.command == mixed_mission()[seq].command


def test_legacy_download_sends_float_degrees(proto: MissionProtocol) -> None:
    gcs = Gcs("udp:a")
    items = mixed_mission()
    upload(proto, gcs, items)
    _, msg = only(proto.handle(gcs.wire(gcs.mav.mission_request_encode(SYSID, 1, 3, 0)), gcs.peer, 1.0))
    assert msg.get_type() == "MISSION_ITEM" and msg.frame == MavFrame.GLOBAL_INT
    assert msg.x == pytest.approx(47.3977425, abs=1e-5) and msg.y == pytest.approx(8.5455937, abs=1e-5)
    assert (msg.z, msg.param1, msg.param3) == (500.25, 2.0, 3.0)
    _, msg = only(proto.handle(gcs.wire(gcs.mav.mission_request_encode(SYSID, 1, 2, 0)), gcs.peer, 1.0))
    assert (msg.frame, msg.x, msg.param2) == (MavFrame.MISSION, 0.0, 3.5)


def test_legacy_upload_then_legacy_download_round_trips_the_float32_values(proto: MissionProtocol) -> None:
    gcs = Gcs("udp:a")
    items = waypoints(3, frame=MavFrame.GLOBAL_RELATIVE_ALT)
    sent = [gcs.legacy_item(it) for it in items]
    proto.handle(gcs.count(3), gcs.peer, 0.0)
    for i, msg in enumerate(sent):
        proto.handle(msg, gcs.peer, 0.1 * (i + 1))
    for i, msg in enumerate(sent):
        _, back = only(proto.handle(gcs.wire(gcs.mav.mission_request_encode(SYSID, 1, i, 0)), gcs.peer, 1.0))
        assert (back.x, back.y, back.z, back.frame) == (msg.x, msg.y, msg.z, msg.frame)


def test_request_beyond_count_is_invalid_sequence(proto: MissionProtocol) -> None:
    gcs = Gcs("udp:a")
    upload(proto, gcs, waypoints(2))
    out = proto.handle(gcs.wire(gcs.mav.mission_request_int_encode(SYSID, 1, 2, 0)), gcs.peer, 1.0)
    expect_ack(out, gcs, MissionResult.INVALID_SEQUENCE)
    out = proto.handle(gcs.wire(gcs.mav.mission_request_encode(SYSID, 1, 7, 0)), gcs.peer, 1.0)
    expect_ack(out, gcs, MissionResult.INVALID_SEQUENCE)


@pytest.mark.parametrize("mission_type", [1, 2])
def test_fence_and_rally_lists_are_empty(proto: MissionProtocol, mission_type: int) -> None:
    gcs = Gcs("udp:a")
    upload(proto, gcs, waypoints(2))
    _, msg = only(proto.handle(gcs.wire(gcs.mav.mission_request_list_encode(SYSID, 1, mission_type)), gcs.peer, 1.0))
    assert (msg.get_type(), msg.count, msg.mission_type) == ("MISSION_COUNT", 0, mission_type)
    out = proto.handle(gcs.wire(gcs.mav.mission_request_int_encode(SYSID, 1, 0, mission_type)), gcs.peer, 1.0)
    expect_ack(out, gcs, MissionResult.INVALID_SEQUENCE, mission_type)


# ---------------------------------------------------------------------------------------------- clear, set current


def test_clear_all_acks_and_clears(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    upload(proto, gcs, waypoints(2))
    expect_ack(proto.handle(gcs.wire(gcs.mav.mission_clear_all_encode(SYSID, 1, 0)), gcs.peer, 1.0), gcs,
               MissionResult.ACCEPTED)
    assert vehicle.cleared == 1 and vehicle.mission == []
    # after a clear the last item of the old upload is not re-acked
    assert proto.handle(gcs.item(waypoints(2)[1]), gcs.peer, 1.1) == []


def test_clear_all_of_fence_is_unsupported(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    expect_ack(proto.handle(gcs.wire(gcs.mav.mission_clear_all_encode(SYSID, 1, 1)), gcs.peer, 1.0), gcs,
               MissionResult.UNSUPPORTED, 1)
    assert vehicle.cleared == 0


def test_set_current_broadcasts_mission_current(vehicle: FakeVehicle) -> None:
    built = mavlink2.MAVLink(None).mission_current_encode(2, 3, 3, 1)
    proto = MissionProtocol(SYSID, 1, vehicle.on_mission_replaced, lambda: vehicle.mission, vehicle.on_clear,
                            vehicle.on_set_current, mission_current=lambda: built)
    gcs = Gcs("udp:a")
    upload(proto, gcs, waypoints(3))
    out = proto.handle(gcs.wire(gcs.mav.mission_set_current_encode(SYSID, 1, 2)), gcs.peer, 1.0)
    peer, msg = only(out)
    assert peer is BROADCAST and msg.get_type() == "MISSION_CURRENT"
    assert (msg.seq, msg.total, msg.mission_state) == (2, 3, 3)
    assert vehicle.current == 2


def test_set_current_default_message_carries_seq_and_total(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    upload(proto, gcs, waypoints(3))
    peer, msg = only(proto.handle(gcs.wire(gcs.mav.mission_set_current_encode(SYSID, 1, 1)), gcs.peer, 1.0))
    assert peer is BROADCAST and (msg.seq, msg.total) == (1, 3)


@pytest.mark.parametrize("seq,verdict,reason", [(5, True, "mission has 3"), (1, False, "refused"),
                                                 (1, Verdict(False, "not in MISSION"), "not in MISSION")])
def test_set_current_failure_sends_statustext(
    proto: MissionProtocol, vehicle: FakeVehicle, seq: int, verdict: bool | Verdict, reason: str
) -> None:
    gcs = Gcs("udp:a")
    upload(proto, gcs, waypoints(3))
    vehicle.set_current_result = verdict
    peer, msg = only(proto.handle(gcs.wire(gcs.mav.mission_set_current_encode(SYSID, 1, seq)), gcs.peer, 1.0))
    assert peer == gcs.peer and msg.get_type() == "STATUSTEXT" and reason in msg.text
    assert vehicle.current is None


def test_constructor_checks_its_settings(vehicle: FakeVehicle) -> None:
    args = (SYSID, 1, vehicle.on_mission_replaced, lambda: vehicle.mission, vehicle.on_clear, vehicle.on_set_current)
    with pytest.raises(ValueError, match="item_timeout_s"):
        MissionProtocol(*args, item_timeout_s=0.0)
    with pytest.raises(ValueError, match="max_items"):
        MissionProtocol(*args, max_items=70000)


def test_max_retries_ends_an_upload_before_the_stall_timeout(vehicle: FakeVehicle) -> None:
    proto = MissionProtocol(SYSID, 1, vehicle.on_mission_replaced, lambda: vehicle.mission, vehicle.on_clear,
                            vehicle.on_set_current, max_retries=3)
    gcs = Gcs("udp:a")
    proto.handle(gcs.count(2), gcs.peer, 0.0)
    t, requests = 0.0, 0
    while proto.upload_in_progress:
        t += 0.005
        requests += sum(m.get_type() == "MISSION_REQUEST_INT" for _, m in parsed(proto.poll(t)))
    assert requests == 3 and t < DEFAULT_STALL_TIMEOUT_S


def test_custom_retry_settings(vehicle: FakeVehicle) -> None:
    proto = MissionProtocol(SYSID, 1, vehicle.on_mission_replaced, lambda: vehicle.mission, vehicle.on_clear,
                            vehicle.on_set_current, item_timeout_s=1.0, max_retries=1)
    gcs = Gcs("udp:a")
    proto.handle(gcs.count(2), gcs.peer, 0.0)
    assert proto.poll(0.5) == []
    expect_request(proto.poll(1.0), gcs, 0)
    assert proto.poll(2.0) == []  # the timeout backed off to 1.5 s
    expect_ack(proto.poll(2.5), gcs, MissionResult.OPERATION_CANCELLED)


def test_partial_write_is_unsupported(proto: MissionProtocol, vehicle: FakeVehicle) -> None:
    gcs = Gcs("udp:a")
    upload(proto, gcs, waypoints(3))
    out = proto.handle(gcs.wire(gcs.mav.mission_write_partial_list_encode(SYSID, 1, 1, 1, 0)), gcs.peer, 1.0)
    expect_ack(out, gcs, MissionResult.UNSUPPORTED)
    assert not proto.upload_in_progress and vehicle.replaced == 1
