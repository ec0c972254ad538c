"""Fence and rally lists through the mission protocol: stored apart, validated whole, cleared per type."""

from __future__ import annotations

from collections.abc import Hashable
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.mission.fence import (
    FencePolygon,
    GeoFence,
    RallyPoint,
    fence_from_items,
    fence_to_items,
    rally_from_items,
    rally_to_items,
    validate_fence_item,
    validate_rally_item,
)
from autopilot.mission.items import MissionItem, MissionResult, MissionType
from autopilot.model.frames import DEFAULT_HOME, geodetic_from_ned
from autopilot.shell.mission_protocol import ListHandlers, MissionProtocol

SYSID = 3
FENCE, RALLY, ALL = int(MissionType.FENCE), int(MissionType.RALLY), int(MissionType.ALL)
VEHICLE = mavlink2.MAVLink(None, srcSystem=SYSID, srcComponent=1)


def ll(n: float, e: float) -> tuple[float, float]:
    lat, lon, _ = geodetic_from_ned(DEFAULT_HOME, (n, e, 0.0))
    return lat, lon


SQUARE = list(fence_to_items(GeoFence((FencePolygon(True, (ll(50, -50), ll(50, 50), ll(-50, 50), ll(-50, -50))),))))
RALLY_ITEMS = list(rally_to_items([RallyPoint(*ll(30, 0), 10.0, True), RallyPoint(*ll(0, 80), 12.0, True)]))


class Lists:
    def __init__(self) -> None:
        self.stored: dict[int, list[MissionItem]] = {0: [], FENCE: [], RALLY: []}

    def handlers(self, mission_type: int, whole: Any, per_item: Any) -> ListHandlers:
        def replaced(items: list[MissionItem]) -> None:
            whole(items)
            self.stored[mission_type] = list(items)

        def clear() -> None:
            self.stored[mission_type] = []
        return ListHandlers(per_item, replaced, lambda: self.stored[mission_type], clear)


@pytest.fixture
def lists() -> Lists:
    return Lists()


@pytest.fixture
def proto(lists: Lists) -> MissionProtocol:
    def mission_replaced(items: list[MissionItem]) -> None:
        lists.stored[0] = list(items)

    def mission_clear() -> None:
        lists.stored[0] = []
    return MissionProtocol(SYSID, 1, mission_replaced, lambda: lists.stored[0], mission_clear, lambda s: True,
                           lists={FENCE: lists.handlers(FENCE, fence_from_items, validate_fence_item),
                                  RALLY: lists.handlers(RALLY, rally_from_items, validate_rally_item)})


GCS = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
PEER: Hashable = "udp:gcs"


def wire(msg: Any) -> Any:
    return mavlink2.MAVLink(None).decode(bytearray(msg.pack(GCS)))


def back(out: list[tuple[Hashable, Any]]) -> list[Any]:
    return [mavlink2.MAVLink(None).decode(bytearray(m.pack(VEHICLE))) for _, m in out]


def upload(proto: MissionProtocol, items: list[MissionItem], mission_type: int) -> Any:
    """The vehicle's final reply (MISSION_ACK) to a complete upload."""
    t = 0.0
    replies = back(proto.handle(wire(GCS.mission_count_encode(SYSID, 1, len(items), mission_type)), PEER, t))
    while True:
        msg = replies[-1] if replies else None
        assert msg is not None
        if msg.get_type() == "MISSION_ACK":
            return msg
        assert msg.get_type() == "MISSION_REQUEST_INT" and msg.mission_type == mission_type
        t += 0.01
        fields = items[msg.seq].int_fields()
        fields["mission_type"] = mission_type
        replies = [m for m in back(proto.handle(wire(GCS.mission_item_int_encode(SYSID, 1, **fields)), PEER, t))
                   if m.get_type() != "STATUSTEXT"]


def download(proto: MissionProtocol, mission_type: int) -> list[Any]:
    (count,) = back(proto.handle(wire(GCS.mission_request_list_encode(SYSID, 1, mission_type)), PEER, 0.0))
    assert count.mission_type == mission_type
    out = []
    for seq in range(count.count):
        (item,) = back(proto.handle(wire(GCS.mission_request_int_encode(SYSID, 1, seq, mission_type)), PEER, 0.0))
        out.append(MissionItem.from_int_message(item))
    return out


def test_fence_and_rally_stored_apart_and_downloaded_identical(proto: MissionProtocol, lists: Lists) -> None:
    assert upload(proto, SQUARE, FENCE).type == MissionResult.ACCEPTED
    assert upload(proto, RALLY_ITEMS, RALLY).type == MissionResult.ACCEPTED
    assert download(proto, FENCE) == SQUARE
    assert download(proto, RALLY) == RALLY_ITEMS
    assert download(proto, 0) == [] and lists.stored[0] == []
    assert proto.stored_types == frozenset({0, FENCE, RALLY})


def test_invalid_fence_keeps_the_old_one(proto: MissionProtocol) -> None:
    upload(proto, SQUARE, FENCE)
    bad = list(SQUARE)
    bad[2] = MissionItem(**{**bad[2].int_fields(), "param1": 5.0})
    ack = upload(proto, bad, FENCE)
    assert ack.type == MissionResult.INVALID_PARAM1 and ack.mission_type == FENCE
    waypoint = MissionItem(**{**SQUARE[1].int_fields(), "command": 16})
    assert upload(proto, [SQUARE[0], waypoint, *SQUARE[2:]], FENCE).type == MissionResult.UNSUPPORTED
    assert download(proto, FENCE) == SQUARE


def test_rally_item_in_a_fence_list_and_fence_item_in_the_mission_are_refused(proto: MissionProtocol) -> None:
    rally_in_fence = [MissionItem(**{**RALLY_ITEMS[0].int_fields(), "mission_type": FENCE})]
    assert upload(proto, rally_in_fence, FENCE).type == MissionResult.UNSUPPORTED
    fence_in_mission = [MissionItem(**{**SQUARE[0].int_fields(), "mission_type": 0})]
    assert upload(proto, fence_in_mission, 0).type == MissionResult.UNSUPPORTED


def test_clear_all_per_type_and_all(proto: MissionProtocol, lists: Lists) -> None:
    upload(proto, SQUARE, FENCE)
    upload(proto, RALLY_ITEMS, RALLY)
    (ack,) = back(proto.handle(wire(GCS.mission_clear_all_encode(SYSID, 1, RALLY)), PEER, 0.0))
    assert ack.type == MissionResult.ACCEPTED and ack.mission_type == RALLY
    assert lists.stored[RALLY] == [] and lists.stored[FENCE] == SQUARE
    (ack,) = back(proto.handle(wire(GCS.mission_clear_all_encode(SYSID, 1, ALL)), PEER, 0.0))
    assert ack.mission_type == ALL and lists.stored[FENCE] == []


def test_a_protocol_without_lists_still_refuses_fence(lists: Lists) -> None:
    proto = MissionProtocol(SYSID, 1, lambda items: None, lambda: [], lambda: None, lambda s: True)
    (ack,) = back(proto.handle(wire(GCS.mission_count_encode(SYSID, 1, 4, FENCE)), PEER, 0.0))
    assert ack.type == MissionResult.UNSUPPORTED and ack.mission_type == FENCE
    assert proto.stored_types == frozenset({0})
