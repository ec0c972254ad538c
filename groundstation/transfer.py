"""Mission and parameter transfers that survive a lossy link (the ground station's side; issue 15).

Used by :class:`groundstation.client.VehicleClient` (its ``upload_mission``, ``download_mission``, ``param_list``,
``param_get``, ``param_set``). Every wait is the link's retransmission timeout (:class:`groundstation.rtt.RttEstimator`,
Jacobson/Karels on the measured round trip, Karn's rule: only requests sent once are timed), not a fixed 250 ms or
1.5 s, so a fast link is fast and a slow one is not flooded. A transfer gives up when one request went unanswered
:data:`MAX_RETRIES` times in a row, when it made no progress for :data:`STALL_S`, or when nothing at all came from
the vehicle for :data:`LINK_SILENT_S` (it is gone: heartbeats come at 1 Hz).

Mission protocol (mavlink.io "Mission Protocol", "Timeouts and Retries"):
  - upload: the vehicle drives (it requests each item and re-requests a missing one); we answer every request, also
    repeated ones, and resend MISSION_COUNT or the last item when the vehicle has been quiet for three RTOs (a lost
    MISSION_COUNT, or our final item's MISSION_ACK was lost: the vehicle ACKs the resent last item again; a
    duplicate item makes the vehicle re-request at once). The only round trip timed is MISSION_COUNT -> request 0
    (a later request may be the vehicle's retry: Karn's rule cannot be applied from this side);
  - download: up to :data:`DOWNLOAD_WINDOW` MISSION_REQUEST_INTs are outstanding at once (the vehicle answers each
    request on its own, as for MAVProxy); a missing item is re-requested after one RTO; duplicates and items out of
    order are taken as they come.
Parameter protocol: PARAM_REQUEST_LIST, then PARAM_REQUEST_READ by index for the missing ones after a quiet RTO.

Each transfer leaves a :class:`TransferStats` in ``client.last_transfer`` (retries = datagrams we sent again) that
the CLI prints.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from groundstation.client import MissionClient, VehicleClient
    from groundstation.missionfile import MissionItem

MAX_RETRIES = 20
"""Sends of one request without an answer before a transfer gives up (25 % loss each way: 0.44^21 = 3e-8)."""
STALL_S = 8.0
"""No progress at all for this long (wall clock): the transfer gives up, whatever the retries."""
LINK_SILENT_S = 5.0
"""Nothing at all from the vehicle for this long (wall clock): it is gone, the transfer gives up."""
UPLOAD_QUIET_RTOS = 3.0
UPLOAD_QUIET_MIN_S = 0.05
"""During an upload we resend (MISSION_COUNT, or our last item) only after max(0.05 s, 3 RTOs) of silence: the
vehicle drives the upload and re-requests on its own, sooner."""
DOWNLOAD_WINDOW = 8
"""Mission items requested at once during a download."""
PARAM_READ_BATCH = 32
"""Missing parameters re-requested by index per quiet round."""
MAV_MISSION_ACCEPTED = 0
MAV_MISSION_OPERATION_CANCELLED = 15
MAV_MISSION_TYPE_MISSION = 0


@dataclass(frozen=True)
class TransferStats:
    """How a transfer went: what, how many datagrams were sent again, the link's RTT estimate, wall time."""

    what: str
    retries: int
    srtt_ms: float | None
    rto_ms: float
    elapsed_s: float

    def summary(self) -> str:
        rtt = f"RTT {self.srtt_ms:.1f} ms" if self.srtt_ms is not None else "RTT not measured"
        return f"{self.retries} {'retry' if self.retries == 1 else 'retries'}, {rtt}, {self.elapsed_s:.2f} s"


class _Transfer:
    """The bookkeeping every transfer shares: retries, liveness, stats, the error when giving up."""

    def __init__(self, client: MissionClient, what: str) -> None:
        self.client = client
        self.what = what
        self.retries = 0
        self.t0 = self.last_progress_s = time.monotonic()

    def progressed(self) -> None:
        """An answer that moves the transfer on: the stall timer restarts, the RTO backoff ends."""
        self.last_progress_s = time.monotonic()
        self.client.rtt.answered()

    def check_alive(self, consecutive: int, waiting_for: str) -> None:
        from groundstation.client import ProtocolTimeoutError

        now = time.monotonic()
        silent = now - self.client.last_rx_s
        stalled = now - self.last_progress_s
        if consecutive > MAX_RETRIES or silent > LINK_SILENT_S or stalled > STALL_S:
            why = (f"nothing from the vehicle for {silent:.1f} s" if silent > LINK_SILENT_S
                   else f"{stalled:.1f} s without progress" if stalled > STALL_S else f"{MAX_RETRIES} retries")
            self.finish()
            raise ProtocolTimeoutError(f"{self.what}: no {waiting_for} after {why} "
                                       f"(RTO {1e3 * self.client.rtt.rto_s:.0f} ms; {self.retries} retries in all)")

    def finish(self) -> TransferStats:
        rtt = self.client.rtt
        stats = TransferStats(self.what, self.retries, None if rtt.srtt_s is None else 1e3 * rtt.srtt_s,
                              1e3 * rtt.rto_s, time.monotonic() - self.t0)
        self.client.last_transfer = stats
        return stats


def upload_mission(client: MissionClient, items: Sequence[MissionItem],
                   progress: Callable[[int, int], None] | None,
                   mission_type: int = MAV_MISSION_TYPE_MISSION) -> TransferStats:
    """The upload of :meth:`VehicleClient.upload_mission` (see the module docstring)."""
    from groundstation.client import RefusedError, mission_result_name

    ident = client._require_identity()
    tr = _Transfer(client, "mission upload")
    count = len(items)
    kinds = ("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK")
    sent: dict[int, int] = {}  # seq (-1: MISSION_COUNT) -> sends
    last: tuple[int, bool] = (-1, False)  # what we sent last: (seq, legacy)
    highest, quiet = -1, 0

    def send(seq: int, legacy: bool) -> None:
        nonlocal last
        if seq < 0:
            client.mav.mission_count_send(ident.sysid, ident.compid, count, mission_type)
        else:
            client._send_item(items[seq], seq, legacy, mission_type)
        sent[seq] = sent.get(seq, 0) + 1
        tr.retries += sent[seq] > 1
        last = (seq, legacy)

    send(-1, False)
    t_count = time.monotonic()
    while True:
        # UPLOAD_QUIET_RTOS: the vehicle's own retry comes first (else each side would time the other's timeouts)
        msg = client.wait_for(lambda m: client._is_mission_msg(m, kinds, mission_type),
                              max(UPLOAD_QUIET_MIN_S, UPLOAD_QUIET_RTOS * client.rtt.rto_s))
        if msg is None:
            quiet += 1
            if quiet > 1:  # the vehicle retries too: back off only when both stay unanswered
                client.rtt.timed_out()
            tr.check_alive(quiet, "MISSION_COUNT answer" if last[0] < 0 else f"answer to item {last[0]}")
            send(*last)
            continue
        if msg.get_type() == "MISSION_ACK":
            if msg.type == MAV_MISSION_ACCEPTED:
                if highest + 1 >= count:
                    if progress is not None:
                        progress(count, count)
                    return tr.finish()
                continue  # an ACK left over from an earlier transfer
            tr.finish()
            at = f" at item {last[0]}" if last[0] >= 0 else ""
            raise RefusedError(f"mission upload refused{at}: {mission_result_name(msg.type)}", msg.type,
                               last[0] if last[0] >= 0 else None)
        if msg.seq >= count:
            continue  # not ours to answer; the vehicle will time out or re-request
        if msg.seq == 0 and sent.get(-1) == 1 and 0 not in sent:  # MISSION_COUNT sent once -> request 0 ...
            dt = time.monotonic() - t_count
            if dt < client.rtt.rto_s:  # ... unless it is the vehicle's retry, an RTO later
                client.rtt.sample(dt)
        quiet = 0
        tr.progressed()
        send(msg.seq, msg.get_type() == "MISSION_REQUEST")
        if msg.seq > highest:
            highest = msg.seq
            if progress is not None:
                progress(msg.seq + 1, count)


def _request_count(client: MissionClient, tr: _Transfer, mission_type: int = MAV_MISSION_TYPE_MISSION) -> Any:
    """MISSION_REQUEST_LIST until MISSION_COUNT (or a MISSION_ACK refusing) arrives."""
    ident = client._require_identity()
    for attempt in range(MAX_RETRIES + 2):
        tr.check_alive(attempt, "MISSION_COUNT")
        tr.retries += attempt > 0
        t = time.monotonic()
        client.mav.mission_request_list_send(ident.sysid, ident.compid, mission_type)
        msg = client.wait_for(lambda m: client._is_mission_msg(m, ("MISSION_COUNT",), mission_type)
                              or (client._is_mission_msg(m, ("MISSION_ACK",), mission_type)
                                  and m.type != MAV_MISSION_ACCEPTED),
                              client.rtt.rto_s)
        if msg is not None:
            if attempt == 0:
                client.rtt.sample(time.monotonic() - t)
            return msg
        client.rtt.timed_out()
    raise AssertionError("unreachable: check_alive raises")


def download_mission(client: MissionClient, progress: Callable[[int, int], None] | None,
                     mission_type: int = MAV_MISSION_TYPE_MISSION) -> list[MissionItem]:
    """The download of :meth:`VehicleClient.download_mission` (see the module docstring)."""
    from groundstation.client import RefusedError, mission_result_name

    ident = client._require_identity()
    tr = _Transfer(client, "mission download")
    count_msg = _request_count(client, tr, mission_type)
    if count_msg.get_type() == "MISSION_ACK":
        tr.finish()
        raise RefusedError(f"mission download refused: {mission_result_name(count_msg.type)}", count_msg.type)
    count = int(count_msg.count)
    got: dict[int, MissionItem] = {}
    pending: dict[int, tuple[float, int]] = {}  # seq -> (last sent, sends)
    next_seq = 0
    progressed = True
    kinds = ("MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK")

    def request(seq: int) -> None:
        sends = pending[seq][1] + 1 if seq in pending else 1
        tr.retries += sends > 1
        client.mav.mission_request_int_send(ident.sysid, ident.compid, seq, mission_type)
        pending[seq] = (time.monotonic(), sends)

    while len(got) < count:
        while len(pending) < DOWNLOAD_WINDOW and next_seq < count:
            request(next_seq)
            next_seq += 1
        oldest = min(t for t, _ in pending.values())
        msg = client.wait_for(lambda m: client._is_mission_msg(m, kinds, mission_type)
                              and (m.get_type() != "MISSION_ACK" or m.type != MAV_MISSION_ACCEPTED),
                              max(0.0, oldest + client.rtt.rto_s - time.monotonic()))
        if msg is not None and msg.get_type() == "MISSION_ACK":
            tr.finish()
            raise RefusedError(f"mission download refused: {mission_result_name(msg.type)}", msg.type)
        if msg is not None:
            if msg.seq in pending:
                sent_t, sends = pending.pop(msg.seq)
                if sends == 1:
                    client.rtt.sample(time.monotonic() - sent_t)
                client.rtt.answered()
                got[msg.seq] = client._item_from_msg(msg)
                progressed = True
                if progress is not None:
                    progress(len(got), count)
            continue
        rto = client.rtt.rto_s  # the timeout that just expired (before any backoff)
        now = time.monotonic()
        for seq, (sent_t, sends) in sorted(pending.items()):
            if now - sent_t >= rto:
                tr.check_alive(sends, f"item {seq}")
                request(seq)
        if not progressed:  # a whole RTO without any item: back off (random loss alone does not)
            client.rtt.timed_out()
        progressed = False
    client.mav.mission_ack_send(ident.sysid, ident.compid, MAV_MISSION_ACCEPTED, mission_type)
    tr.finish()
    return [got[i] for i in range(count)]


def param_list(client: VehicleClient, progress: Callable[[int, int], None] | None) -> list[Any]:
    """The list of :meth:`VehicleClient.param_list`: the stream, then reads by index for the missing ones."""
    ident = client._require_identity()
    tr = _Transfer(client, "param list")
    got: dict[int, Any] = {}
    total: int | None = None
    quiet = 0
    t_list = time.monotonic()
    client.mav.param_request_list_send(ident.sysid, ident.compid)
    while total is None or len(got) < total:
        # the stream is paced (1000/s, bursts of 25): a gap of an RTO plus a few ms means what is missing was lost
        msg = client.wait_for(client._is_param_from_autopilot, client.rtt.rto_s + 0.05)
        if msg is not None:
            p = client._param_from_msg(msg)
            if total is None and quiet == 0:
                client.rtt.sample(time.monotonic() - t_list)
            total = msg.param_count
            if 0 <= p.index < msg.param_count and p.index not in got:
                got[p.index] = p
                quiet = 0
                tr.progressed()
                if progress is not None:
                    progress(len(got), total)
            continue
        quiet += 1
        client.rtt.timed_out()
        tr.check_alive(quiet, f"parameters ({len(got)} of {total if total is not None else '?'} received)")
        if total is None:
            tr.retries += 1
            client.mav.param_request_list_send(ident.sysid, ident.compid)
            continue
        for index in [i for i in range(total) if i not in got][:PARAM_READ_BATCH]:
            tr.retries += 1
            client.mav.param_request_read_send(ident.sysid, ident.compid, b"", index)
    tr.finish()
    return [got[i] for i in sorted(got)]


def param_exchange(client: MissionClient, what: str, send: Callable[[], None], match: Callable[[Any], bool],
                   attempts: int = MAX_RETRIES + 1) -> Any | None:
    """Send until a message matching ``match`` arrives, waiting one RTO each time; None after ``attempts``."""
    tr = _Transfer(client, what)
    for attempt in range(attempts):
        if attempt:
            tr.retries += 1
            client.rtt.timed_out()
            now = time.monotonic()
            if now - client.last_rx_s > LINK_SILENT_S or now - tr.t0 > STALL_S:
                break
        t = time.monotonic()
        send()
        msg = client.wait_for(match, client.rtt.rto_s)
        if msg is not None:
            if attempt == 0:
                client.rtt.sample(time.monotonic() - t)
            tr.finish()
            return msg
    tr.finish()
    return None
