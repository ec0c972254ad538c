"""A small pymavlink mission client for the mission edge-case system tests (test_mission_edge_cases.py).

Black-box on purpose: mission items are this module's own :class:`WireItem` (the MISSION_ITEM_INT fields as
sent), not the autopilot's MissionItem, so that a test compares what went out on the wire with what came back.
The uploader (:func:`upload`) plays the ground station's side of the mission protocol with a hook that decides
what to send for each MISSION_REQUEST(_INT) the vehicle sends (nothing, the right item, duplicates, items out of
order, ...) and records every request and the final MISSION_ACK, checking that each is addressed to us.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as m2
from stack import GcsClient

REQUEST_TYPES = ("MISSION_REQUEST_INT", "MISSION_REQUEST")
UPLOAD_REPLIES = (*REQUEST_TYPES, "MISSION_ACK")


@dataclass(frozen=True)
class WireItem:
    """One MISSION_ITEM_INT as a ground station sends it (x, y degE7 in global frames, z metres)."""

    seq: int
    frame: int
    command: int
    x: int = 0
    y: int = 0
    z: float = 0.0
    param1: float = math.nan
    param2: float = math.nan
    param3: float = math.nan
    param4: float = math.nan
    current: int = 0
    autocontinue: int = 1
    mission_type: int = 0

    @classmethod
    def from_int_message(cls, msg: Any) -> WireItem:
        return cls(seq=msg.seq, frame=msg.frame, command=msg.command, x=msg.x, y=msg.y, z=msg.z,
                   param1=msg.param1, param2=msg.param2, param3=msg.param3, param4=msg.param4,
                   current=msg.current, autocontinue=msg.autocontinue, mission_type=msg.mission_type)

    def send_int(self, gcs: GcsClient, target_system: int | None = None, target_component: int = 1) -> None:
        gcs.mav.mission_item_int_send(
            gcs.target_system if target_system is None else target_system, target_component, self.seq, self.frame,
            self.command, self.current, self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            self.x, self.y, self.z, self.mission_type)

    def send_float(self, gcs: GcsClient) -> None:
        """As a legacy MISSION_ITEM: x, y float degrees in global frames (float32 on the wire)."""
        scale = 1e-7 if self.frame in (0, 3, 5, 6) else 1.0
        gcs.mav.mission_item_send(
            gcs.target_system, 1, self.seq, self.frame, self.command, self.current, self.autocontinue,
            self.param1, self.param2, self.param3, self.param4, self.x * scale, self.y * scale, self.z,
            self.mission_type)

    def with_seq(self, seq: int) -> WireItem:
        return replace(self, seq=seq)


def same_float(a: float, b: float) -> bool:
    """Bit-for-bit as float32 values (the wire type), NaN equal to NaN."""
    fa, fb = np.float32(a), np.float32(b)
    return bool((math.isnan(fa) and math.isnan(fb)) or fa == fb)


def differences(sent: WireItem, got: WireItem) -> list[str]:
    """Fields that differ ('name: sent != got'); empty when the item came back exactly as sent."""
    out = []
    for f in fields(WireItem):
        a, b = getattr(sent, f.name), getattr(got, f.name)
        same = same_float(a, b) if isinstance(a, float) else a == b
        if not same:
            out.append(f"{f.name}: {a!r} != {b!r}")
    return out


def assert_same_mission(sent: Sequence[WireItem], got: Sequence[WireItem]) -> None:
    assert len(got) == len(sent), f"downloaded {len(got)} items, uploaded {len(sent)}"
    bad = {s.seq: d for s, g in zip(sent, got, strict=True) if (d := differences(s, g))}
    assert not bad, f"items not returned as uploaded: {bad}"


def waypoint(seq: int, lat_e7: int, lon_e7: int, alt_m: float, frame: int = 6, **kw: Any) -> WireItem:
    return WireItem(seq=seq, frame=frame, command=m2.MAV_CMD_NAV_WAYPOINT, x=lat_e7, y=lon_e7, z=alt_m, **kw)


def square_mission(n: int = 4, alt_m: float = 10.0, lat0_e7: int = 473977420, lon0_e7: int = 85455940,
                   step_e7: int = 900) -> list[WireItem]:
    """``n`` distinct waypoints near the default home (frame 6, hold 0, radius 1 m, yaw NaN as MAVSDK)."""
    return [waypoint(i, lat0_e7 + step_e7 * (i % 2), lon0_e7 + step_e7 * (i // 2), alt_m + i, param1=0.0,
                     param2=1.0, param3=0.0, current=1 if i == 0 else 0) for i in range(n)]


def expect_to_us(gcs: GcsClient, msg: Any) -> None:
    """A reply must be addressed to the sender's sysid/compid and come from the autopilot component."""
    ours = (gcs.mav.srcSystem, gcs.mav.srcComponent)
    assert (msg.target_system, msg.target_component) == ours, f"{msg} not addressed to {ours}"
    assert msg.get_srcComponent() == 1, f"{msg} not from compid 1"


@dataclass
class UploadLog:
    """What the vehicle sent during one upload: every request seq (in order), the final MISSION_ACK, and
    whatever mission message came after the ACK (during ``linger_s``: there should be nothing)."""

    requests: list[int] = field(default_factory=list)
    request_types: set[str] = field(default_factory=set)
    ack: Any = None
    after_ack: list[Any] = field(default_factory=list)

    @property
    def ack_type(self) -> int | None:
        return None if self.ack is None else int(self.ack.type)


Answer = Callable[[int, int], Sequence[WireItem]]
"""(requested seq, how many times it was requested so far, from 1) -> the items to send back (may be [])."""


def upload(gcs: GcsClient, items: Sequence[WireItem], answer: Answer | None = None, count: int | None = None,
           timeout_s: float = 10.0, linger_s: float = 0.0, legacy: bool = False) -> UploadLog:
    """MISSION_COUNT, then answer each request through ``answer`` (default: the requested item) until the
    vehicle's MISSION_ACK or ``timeout_s``; then listen ``linger_s`` for stray mission messages."""
    log = UploadLog()
    times: dict[int, int] = {}

    def default_answer(seq: int, nth: int) -> Sequence[WireItem]:
        return [items[seq]] if 0 <= seq < len(items) else []

    reply = answer or default_answer
    gcs.mav.mission_count_send(gcs.target_system, 1, len(items) if count is None else count, 0)
    deadline = time.monotonic() + timeout_s
    while log.ack is None:
        left = deadline - time.monotonic()
        if left <= 0:
            return log
        msg = gcs.recv(UPLOAD_REPLIES, left)
        if msg is None:
            return log
        expect_to_us(gcs, msg)
        assert msg.mission_type == 0, msg
        if msg.get_type() == "MISSION_ACK":
            log.ack = msg
            break
        log.requests.append(int(msg.seq))
        log.request_types.add(msg.get_type())
        times[msg.seq] = times.get(msg.seq, 0) + 1
        for it in reply(int(msg.seq), times[msg.seq]):
            if legacy:
                it.send_float(gcs)
            else:
                it.send_int(gcs)
    if linger_s > 0:
        log.after_ack = list(gcs.messages(linger_s, UPLOAD_REPLIES))
    return log


def download_count(gcs: GcsClient, mission_type: int = 0, timeout_s: float = 3.0) -> int:
    gcs.mav.mission_request_list_send(gcs.target_system, 1, mission_type)
    msg = gcs.recv("MISSION_COUNT", timeout_s)
    assert msg is not None, "no MISSION_COUNT for MISSION_REQUEST_LIST"
    expect_to_us(gcs, msg)
    assert msg.mission_type == mission_type, msg
    return int(msg.count)


def download(gcs: GcsClient, legacy: bool = False, batch: int = 1, timeout_s: float = 3.0) -> list[Any]:
    """The vehicle's mission: REQUEST_LIST, then the items ``batch`` requests at a time (as MAVProxy asks for
    several at once). Returns the raw MISSION_ITEM_INT (or legacy MISSION_ITEM) messages, by seq.
    Fails if any request goes unanswered: there are no retries here, the link is loopback."""
    count = download_count(gcs, timeout_s=timeout_s)
    want = "MISSION_ITEM" if legacy else "MISSION_ITEM_INT"
    got: dict[int, Any] = {}
    for start in range(0, count, batch):
        pending = set(range(start, min(count, start + batch)))
        for seq in sorted(pending):
            if legacy:
                gcs.mav.mission_request_send(gcs.target_system, 1, seq, 0)
            else:
                gcs.mav.mission_request_int_send(gcs.target_system, 1, seq, 0)
        while pending:
            msg = gcs.recv(want, timeout_s, cond=lambda m, p=pending: m.seq in p)  # type: ignore[misc]
            assert msg is not None, f"no {want} for seq {sorted(pending)} of {count}"
            expect_to_us(gcs, msg)
            pending.discard(msg.seq)
            got[msg.seq] = msg
    return [got[i] for i in range(count)]


def download_items(gcs: GcsClient, batch: int = 1) -> list[WireItem]:
    return [WireItem.from_int_message(m) for m in download(gcs, batch=batch)]


def install(gcs: GcsClient, items: Sequence[WireItem]) -> None:
    """Upload ``items`` normally and check that they are the vehicle's mission (the 'old mission' of a test)."""
    log = upload(gcs, items)
    assert log.ack_type == m2.MAV_MISSION_ACCEPTED, f"upload not accepted: {log}"
    assert_same_mission(items, download_items(gcs))
