"""The MAVLink mission protocol, vehicle side (SPEC mission.md; MAVLINK_REQUIREMENTS.md §4 and §7).

:class:`MissionProtocol` has no sockets and no clock of its own: the shell feeds it decoded pymavlink
messages with the peer they came from and the wall-clock time (protocol retries are wall-clock,
ARCHITECTURE.md "Time"), and sends what it returns. Each returned pair is ``(peer, message)``: the
peer a message came from, or :data:`BROADCAST` for "every ground-station link". Messages are unpacked
pymavlink message objects; the shell packs them with its own per-link ``MAVLink`` object.

Upload (GCS -> vehicle):
  - MISSION_COUNT -> MISSION_REQUEST_INT(0) addressed to the sender's sysid/compid; items requested in
    order, always with MISSION_REQUEST_INT (MAVSDK refuses MISSION_REQUEST from non-ArduPilot
    vehicles; MAVProxy answers both); MISSION_ITEM_INT and legacy MISSION_ITEM both accepted.
  - An out-of-sequence or duplicate item is dropped and the expected seq re-requested at once, unless
    it was requested less than half an RTO (at most ``rerequest_holdoff_s``) ago (a late duplicate of the
    previous item would otherwise double every later request); the timeout retry covers that case.
  - Each item is validated (:func:`autopilot.mission.items.validate_item`); a rejection sends
    MISSION_ACK with the specific MAV_MISSION_RESULT (plus a STATUSTEXT naming it) and ends the upload.
  - Items are staged; ``on_mission_replaced(items)`` is called only after the last one is accepted,
    then MISSION_ACK ACCEPTED. If the callback raises MissionItemError, its result is sent instead and
    the old mission stays.
  - No answer within the retransmission timeout -> the request is resent, at most ``max_retries`` (20)
    times in a row and for at most ``stall_timeout_s`` (8 s) without a new item; then the upload is
    given up (MISSION_ACK OPERATION_CANCELLED, old mission kept). The
    timeout follows the measured round trip of each ground station (:mod:`autopilot.shell.rtt`,
    Jacobson/Karels with Karn's rule: request -> item, for requests sent once), starting from
    ``item_timeout_s`` (0.25 s, SPEC mission.md) for a peer not measured yet, backed off 1.5x per
    unanswered request until an item comes, within [``min_rto_s``, ``max_rto_s``]. At 25 % loss each way
    one request fails with probability 0.44: 5 retries would lose one upload in two; 20 lose one in 10^7.
  - A repeated MISSION_COUNT from the uploading peer restarts the upload (MAVSDK resends it).
  - The final item resent after completion (our ACK was lost) -> MISSION_ACK ACCEPTED again.
  - MISSION_ACK with an error type from the uploader cancels the upload (old mission kept), no reply.
  - MISSION_COUNT from another peer while an upload runs -> MISSION_ACK DENIED to it.
  - MISSION_COUNT 0 clears the mission (``on_clear()``) and is ACKed ACCEPTED.
  - count > ``max_items`` -> NO_SPACE; a list type the vehicle does not store -> UNSUPPORTED.
  - MISSION_WRITE_PARTIAL_LIST (MAVProxy ``wp update``) -> UNSUPPORTED: only whole, atomic uploads.
  A peer is identified by ``(peer, sysid, compid)``: several ground stations on one link stay apart.

List types (``mission_type``): MISSION always; FENCE and RALLY when the shell passes their
:class:`ListHandlers` (``lists=``), each list stored apart (MAVLink mission protocol, DG services/mission.md).
Every rule above holds per type: the upload's MISSION_REQUEST_INT and MISSION_ACK carry its type; each item
is checked by the type's ``validate_item`` and the whole list by its ``on_replaced`` (which may raise
MissionItemError: an invalid list keeps the old one); downloads and MISSION_CLEAR_ALL are per type, and
MISSION_CLEAR_ALL of type ALL clears every list. :attr:`MissionProtocol.stored_types` says which types are
stored (AUTOPILOT_VERSION's MISSION_FENCE / MISSION_RALLY capability bits follow it).

Download (vehicle -> GCS), stateless per request (MAVProxy asks for several seqs at once):
  - MISSION_REQUEST_LIST -> MISSION_COUNT(len(list)) to the requester; a type not stored: count 0.
  - MISSION_REQUEST_INT(seq) -> MISSION_ITEM_INT; legacy MISSION_REQUEST(seq) -> MISSION_ITEM (float
    degrees for global frames); seq >= count -> MISSION_ACK INVALID_SEQUENCE.
  - Items go back exactly as uploaded: frame, command, params, x, y, z, autocontinue and also the
    ``current`` flag as uploaded (the active item is reported by MISSION_CURRENT, not by re-flagging).
  - The GCS's final MISSION_ACK is ignored.

Clear and set current:
  - MISSION_CLEAR_ALL (a stored type, or ALL) -> that list's ``on_clear()`` and MISSION_ACK ACCEPTED; a type
    not stored -> UNSUPPORTED.
  - MISSION_SET_CURRENT(seq) -> ``on_set_current(seq)``; on success MISSION_CURRENT is broadcast, built by
    the ``mission_current`` callback (the shell fills seq, total, mission_state, mission_mode from the
    core's status); on failure a STATUSTEXT goes to the requester. (The command form,
    MAV_CMD_DO_SET_MISSION_CURRENT, is the command handler's: it needs a COMMAND_ACK.)

Messages not addressed to this vehicle (target_system not ours nor 0, target_component not ours nor 0)
are ignored.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Final, Protocol

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.flight.modes import MavSeverity
from autopilot.mission.items import (
    MissionItem,
    MissionItemError,
    MissionResult,
    MissionType,
    validate_item,
)
from autopilot.shell.rtt import RttEstimator, RttTable

log = logging.getLogger(__name__)


class _Broadcast:
    """Marker peer: send the message on every ground-station link."""

    _instance: _Broadcast | None = None

    def __new__(cls) -> _Broadcast:
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "BROADCAST"


BROADCAST: Final = _Broadcast()
"""The peer value meaning "every ground-station link" in the (peer, message) lists the protocols return."""

Outgoing = list[tuple[Hashable, mavlink2.MAVLink_message]]

MAV_SEVERITY_ERROR: Final = int(MavSeverity.ERROR)
MAV_SEVERITY_WARNING: Final = int(MavSeverity.WARNING)
MAV_SEVERITY_INFO: Final = int(MavSeverity.INFO)
STATUSTEXT_MAX_LEN: Final = 50

DEFAULT_ITEM_TIMEOUT_S: Final = 0.25
"""SPEC mission.md: 250 ms per item request."""
DEFAULT_MAX_RETRIES: Final = 20
DEFAULT_MAX_ITEMS: Final = 10_000
DEFAULT_REREQUEST_HOLDOFF_S: Final = 0.05
DEFAULT_MIN_RTO_S: Final = 0.005
"""The shell polls retries on its 5 ms tick: a shorter timeout would not be kept anyway."""
DEFAULT_STALL_TIMEOUT_S: Final = 8.0
"""An upload without a new item for this long is given up, whatever the retries (a ground station gone)."""
DEFAULT_MAX_RTO_S: Final = 1.5
"""The longest wait for an item (the mission protocol's 1500 ms default timeout)."""
MAX_PEERS_MEASURED: Final = 16
"""Round-trip estimates kept (per ground station; the oldest is forgotten)."""


class SetCurrentVerdict(Protocol):
    """What ``on_set_current`` may return instead of a bool (e.g. autopilot.flight.modes.CommandResult)."""

    @property
    def accepted(self) -> bool: ...

    @property
    def text(self) -> str: ...


def make_mav(sysid: int, compid: int) -> mavlink2.MAVLink:
    """A pymavlink MAVLink object used only to build message objects (it never writes)."""
    return mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)


def statustext(mav: mavlink2.MAVLink, severity: int, text: str) -> mavlink2.MAVLink_message:
    """A STATUSTEXT; ``text`` is cut to the field's 50 characters (ASCII, unknown characters as '?')."""
    data = text.encode("ascii", errors="replace")[:STATUSTEXT_MAX_LEN]
    return mav.statustext_encode(severity, data)


def is_for_us(msg: Any, sysid: int, compid: int) -> bool:
    """True if ``msg`` has no target, or targets our sysid (or 0) and our compid (or 0)."""
    ts = getattr(msg, "target_system", None)
    if ts is not None and ts not in (0, sysid):
        return False
    tc = getattr(msg, "target_component", None)
    return tc is None or tc in (0, compid)


_Owner = tuple[Hashable, int, int]


@dataclass(frozen=True, slots=True)
class ListHandlers:
    """How one list type is checked, installed, read and cleared (the mission's come from the constructor)."""

    validate_item: Callable[[MissionItem], object]
    """Checks one item as it arrives; raises MissionItemError (its result is sent, the upload ends)."""
    on_replaced: Callable[[list[MissionItem]], None]
    """Installs a complete upload; may raise MissionItemError to refuse the whole list (old list kept)."""
    get_items: Callable[[], Sequence[MissionItem]]
    on_clear: Callable[[], None]


@dataclass(slots=True)
class _Upload:
    owner: _Owner
    count: int
    last_request_s: float
    rtt: RttEstimator
    last_item_s: float
    items: list[MissionItem] = field(default_factory=list)
    retries: int = 0
    """Sends of the pending request after the first (reset when its item arrives)."""
    mission_type: int = MissionType.MISSION

    @property
    def expected_seq(self) -> int:
        return len(self.items)

    def item_arrived(self, now_s: float) -> None:
        """The expected item came: time the round trip if its request was sent once (Karn), end the backoff."""
        if self.retries == 0:
            self.rtt.sample(now_s - self.last_request_s)
        self.rtt.answered()
        self.last_item_s = now_s


@dataclass(frozen=True, slots=True)
class _Completed:
    owner: _Owner
    last_item: MissionItem
    mission_type: int = MissionType.MISSION


class MissionProtocol:
    """The vehicle side of the mission protocol (see the module docstring for the behaviour).

    Callbacks (all called from handle()/poll(), i.e. from the shell's loop):
      - ``on_mission_replaced(items)``: a complete, validated upload (items seq 0..n-1, as uploaded);
        may raise MissionItemError to refuse it (its ``result`` is sent, old mission kept).
      - ``get_mission()``: the active mission, for downloads.
      - ``on_clear()``: MISSION_CLEAR_ALL or an upload of count 0.
      - ``on_set_current(seq)``: MISSION_SET_CURRENT; a bool or an object with ``accepted``/``reason``.
      - ``mission_current()``: builds the MISSION_CURRENT to broadcast after a successful set-current
        (with the core's state). If omitted, one with seq, total and mission_state UNKNOWN(0) is built.
    """

    MESSAGE_TYPES: Final = frozenset(
        {
            "MISSION_COUNT",
            "MISSION_ITEM_INT",
            "MISSION_ITEM",
            "MISSION_ACK",
            "MISSION_REQUEST_LIST",
            "MISSION_REQUEST_INT",
            "MISSION_REQUEST",
            "MISSION_CLEAR_ALL",
            "MISSION_SET_CURRENT",
            "MISSION_WRITE_PARTIAL_LIST",
        }
    )
    """The message types :meth:`handle` acts on (others return [])."""

    def __init__(
        self,
        sysid: int,
        compid: int,
        on_mission_replaced: Callable[[list[MissionItem]], None],
        get_mission: Callable[[], Sequence[MissionItem]],
        on_clear: Callable[[], None],
        on_set_current: Callable[[int], bool | SetCurrentVerdict],
        *,
        mission_current: Callable[[], mavlink2.MAVLink_message] | None = None,
        lists: Mapping[int, ListHandlers] | None = None,
        mav: mavlink2.MAVLink | None = None,
        item_timeout_s: float = DEFAULT_ITEM_TIMEOUT_S,
        max_retries: int = DEFAULT_MAX_RETRIES,
        max_items: int = DEFAULT_MAX_ITEMS,
        rerequest_holdoff_s: float = DEFAULT_REREQUEST_HOLDOFF_S,
        min_rto_s: float = DEFAULT_MIN_RTO_S,
        max_rto_s: float = DEFAULT_MAX_RTO_S,
        stall_timeout_s: float = DEFAULT_STALL_TIMEOUT_S,
    ) -> None:
        _check_limits(item_timeout_s, max_retries, max_items)
        self.sysid = sysid
        self.compid = compid
        self._get_mission = get_mission
        self._lists = _list_table(ListHandlers(validate_item, on_mission_replaced, get_mission, on_clear), lists)
        self._on_set_current = on_set_current
        self._mission_current = mission_current
        self._mav = mav if mav is not None else make_mav(sysid, compid)
        self.item_timeout_s = item_timeout_s
        self.max_retries = max_retries
        self.max_items = max_items
        self.rerequest_holdoff_s = rerequest_holdoff_s
        self.stall_timeout_s = stall_timeout_s
        self.max_rto_s = max(max_rto_s, item_timeout_s)
        self.rtts = RttTable(item_timeout_s, min_rto_s, self.max_rto_s, MAX_PEERS_MEASURED)
        """The round-trip estimate of each ground station, keyed (peer, sysid, compid)."""
        self._upload: _Upload | None = None
        self._completed: _Completed | None = None
        self._handlers: dict[str, Callable[[Any, _Owner, float], Outgoing]] = {
            "MISSION_COUNT": self._handle_count, "MISSION_ITEM_INT": self._handle_item,
            "MISSION_ITEM": self._handle_item, "MISSION_ACK": self._handle_ack,
            "MISSION_REQUEST_LIST": self._handle_request_list, "MISSION_REQUEST_INT": self._handle_request,
            "MISSION_REQUEST": self._handle_request, "MISSION_CLEAR_ALL": self._handle_clear_all,
            "MISSION_SET_CURRENT": self._handle_set_current, "MISSION_WRITE_PARTIAL_LIST": self._handle_partial_write,
        }

    # ------------------------------------------------------------------ public API
    @property
    def upload_in_progress(self) -> bool:
        return self._upload is not None

    @property
    def stored_types(self) -> frozenset[int]:
        """The list types this vehicle stores (MISSION, and FENCE/RALLY when given)."""
        return frozenset(self._lists)

    def handle(self, msg: Any, peer: Hashable, now_s: float) -> Outgoing:
        """Act on one decoded message from ``peer`` at wall-clock ``now_s``; return what to send."""
        handler = self._handlers.get(msg.get_type())
        if handler is None or not is_for_us(msg, self.sysid, self.compid):
            return []
        out = self._give_up_if_dead(now_s)
        owner: _Owner = (peer, int(msg.get_srcSystem()), int(msg.get_srcComponent()))
        out.extend(handler(msg, owner, now_s))
        return out

    def poll(self, now_s: float) -> Outgoing:
        """Retries and timeouts of a running upload; call often (every loop pass is fine)."""
        return self._expire(now_s)

    # ------------------------------------------------------------------ upload
    def _expire(self, now_s: float) -> Outgoing:
        """poll(): resend the pending request after a timeout, or give up after max_retries."""
        up = self._upload
        if up is None or now_s - up.last_request_s < up.rtt.rto_s:
            return []
        if up.retries >= self.max_retries or now_s - up.last_item_s >= self.stall_timeout_s:
            return self._give_up(up)
        up.retries += 1
        up.rtt.timed_out()
        return [self._request(up, now_s)]

    def _give_up_if_dead(self, now_s: float) -> Outgoing:
        """handle(): end an upload that poll() would have given up by now (no retries sent from here)."""
        up = self._upload
        if up is None:
            return []
        if (now_s - up.last_request_s < (self.max_retries - up.retries + 1) * self.max_rto_s
                and now_s - up.last_item_s < self.stall_timeout_s + self.max_rto_s):
            return []
        return self._give_up(up)

    def _give_up(self, up: _Upload) -> Outgoing:
        self._upload = None
        log.warning(
            "mission upload from %s stalled at item %d/%d after %d retries: given up, old mission kept",
            up.owner, up.expected_seq, up.count, up.retries,
        )
        return [
            self._ack(up.owner, MissionResult.OPERATION_CANCELLED, up.mission_type),
            self._text(up.owner, MAV_SEVERITY_WARNING,
                       f"{_list_name(up.mission_type)} upload timed out at item {up.expected_seq}"),
        ]

    def _handle_count(self, msg: Any, owner: _Owner, now_s: float) -> Outgoing:
        mission_type = int(getattr(msg, "mission_type", 0))
        count = int(msg.count)
        handlers = self._lists.get(mission_type)
        if handlers is None:
            return [self._ack(owner, MissionResult.UNSUPPORTED, mission_type)]
        up = self._upload
        if up is not None and up.owner != owner:
            log.info("mission upload from %s denied: upload from %s in progress", owner, up.owner)
            return [self._ack(owner, MissionResult.DENIED, mission_type)]
        self._upload = None
        if count > self.max_items:
            return [
                self._ack(owner, MissionResult.NO_SPACE, mission_type),
                self._text(owner, MAV_SEVERITY_WARNING,
                           f"{_list_name(mission_type)} of {count} items: max {self.max_items}"),
            ]
        if count == 0:
            self._completed = None
            handlers.on_clear()
            log.info("%s cleared by an upload of 0 items from %s", _list_name(mission_type).lower(), owner)
            return [self._ack(owner, MissionResult.ACCEPTED, mission_type)]
        self._completed = None
        self._upload = _Upload(owner=owner, count=count, last_request_s=now_s, rtt=self.rtts.get(owner),
                               last_item_s=now_s, mission_type=mission_type)
        return [self._request(self._upload, now_s)]

    def _handle_item(self, msg: Any, owner: _Owner, now_s: float) -> Outgoing:
        up = self._upload
        if up is None or up.owner != owner:
            return self._maybe_reack(msg, owner)
        seq = int(msg.seq)
        if seq != up.expected_seq:
            if now_s - up.last_request_s >= min(self.rerequest_holdoff_s, 0.5 * up.rtt.rto_s):
                up.retries += 1
                return [self._request(up, now_s)]
            return []
        up.item_arrived(now_s)
        handlers = self._lists[up.mission_type]
        try:
            item = _item_of(msg)
            handlers.validate_item(item)
        except MissionItemError as e:
            return self._reject(up, e)
        up.items.append(item)
        up.retries = 0
        if up.expected_seq < up.count:
            return [self._request(up, now_s)]
        # the last item: commit atomically
        self._upload = None
        items = list(up.items)
        try:
            handlers.on_replaced(items)
        except MissionItemError as e:
            return self._reject(up, e)
        self._completed = _Completed(owner=owner, last_item=item, mission_type=up.mission_type)
        log.info("%s of %d items uploaded by %s", _list_name(up.mission_type).lower(), len(items), owner)
        return [self._ack(owner, MissionResult.ACCEPTED, up.mission_type)]

    def _maybe_reack(self, msg: Any, owner: _Owner) -> Outgoing:
        """The final item again after completion (our ACCEPTED was lost): ACK again; other strays: ignore."""
        done = self._completed
        if (done is None or done.owner != owner or int(msg.seq) != done.last_item.seq
                or int(getattr(msg, "mission_type", 0)) != done.mission_type):
            return []
        try:
            item = _item_of(msg)
        except MissionItemError:
            return []
        if not _same_item(item, done.last_item):
            return []
        return [self._ack(owner, MissionResult.ACCEPTED, done.mission_type)]

    def _reject(self, up: _Upload, e: MissionItemError) -> Outgoing:
        self._upload = None
        name = _list_name(up.mission_type)
        log.warning("%s upload from %s rejected (%s): %s", name.lower(), up.owner, e.result.name, e)
        return [
            self._ack(up.owner, e.result, up.mission_type),
            self._text(up.owner, MAV_SEVERITY_WARNING, f"{name} rejected: {e.result.name} {e.message}"),
        ]

    def _handle_partial_write(self, msg: Any, owner: _Owner, now_s: float) -> Outgoing:
        """Partial updates would break atomic replacement: refused (the GCS uploads the whole mission)."""
        mission_type = int(getattr(msg, "mission_type", 0))
        return [
            self._ack(owner, MissionResult.UNSUPPORTED, mission_type),
            self._text(owner, MAV_SEVERITY_WARNING, "Partial mission update unsupported: upload all"),
        ]

    def _handle_ack(self, msg: Any, owner: _Owner, now_s: float) -> Outgoing:
        up = self._upload
        if (up is not None and up.owner == owner and int(msg.type) != MissionResult.ACCEPTED
                and int(getattr(msg, "mission_type", 0)) == up.mission_type):
            self._upload = None
            log.info("mission upload cancelled by %s (MISSION_ACK %d): old mission kept", owner, int(msg.type))
        return []

    # ------------------------------------------------------------------ download
    def _handle_request_list(self, msg: Any, owner: _Owner, now_s: float) -> Outgoing:
        mission_type = int(getattr(msg, "mission_type", 0))
        handlers = self._lists.get(mission_type)
        count = len(handlers.get_items()) if handlers is not None else 0
        return [(owner[0], self._mav.mission_count_encode(owner[1], owner[2], count, mission_type))]

    def _handle_request(self, msg: Any, owner: _Owner, now_s: float) -> Outgoing:
        mission_type = int(getattr(msg, "mission_type", 0))
        seq = int(msg.seq)
        handlers = self._lists.get(mission_type)
        mission = handlers.get_items() if handlers is not None else ()
        if not 0 <= seq < len(mission):
            return [self._ack(owner, MissionResult.INVALID_SEQUENCE, mission_type)]
        legacy = msg.get_type() == "MISSION_REQUEST"
        return [(owner[0], _item_reply(self._mav, owner, mission[seq], seq, legacy))]

    # ------------------------------------------------------------------ clear / set current
    def _handle_clear_all(self, msg: Any, owner: _Owner, now_s: float) -> Outgoing:
        mission_type = int(getattr(msg, "mission_type", 0))
        if mission_type == MissionType.ALL:
            cleared = list(self._lists.values())
        elif mission_type in self._lists:
            cleared = [self._lists[mission_type]]
        else:
            return [self._ack(owner, MissionResult.UNSUPPORTED, mission_type)]
        self._completed = None
        for handlers in cleared:
            handlers.on_clear()
        log.info("%s cleared by %s", "every list" if mission_type == MissionType.ALL
                 else _list_name(mission_type).lower(), owner)
        return [self._ack(owner, MissionResult.ACCEPTED, mission_type)]

    def _handle_set_current(self, msg: Any, owner: _Owner, now_s: float) -> Outgoing:
        seq = int(msg.seq)
        total = len(self._get_mission())
        if not 0 <= seq < total:
            return [self._text(owner, MAV_SEVERITY_WARNING, f"Set current item {seq} failed: mission has {total}")]
        verdict = self._on_set_current(seq)
        if isinstance(verdict, bool):
            accepted, reason = verdict, "refused"
        else:
            accepted, reason = verdict.accepted, verdict.text
        if not accepted:
            return [self._text(owner, MAV_SEVERITY_WARNING, f"Set current item {seq} failed: {reason}")]
        if self._mission_current is not None:
            current = self._mission_current()
        else:
            current = self._mav.mission_current_encode(seq, total, 0, 0)
        return [(BROADCAST, current)]

    # ------------------------------------------------------------------ message builders
    def _request(self, up: _Upload, now_s: float) -> tuple[Hashable, mavlink2.MAVLink_message]:
        up.last_request_s = now_s
        peer, sysid, compid = up.owner
        return (peer, self._mav.mission_request_int_encode(sysid, compid, up.expected_seq, up.mission_type))

    def _ack(
        self, owner: _Owner, result: int, mission_type: int = MissionType.MISSION
    ) -> tuple[Hashable, mavlink2.MAVLink_message]:
        peer, sysid, compid = owner
        return (peer, self._mav.mission_ack_encode(sysid, compid, int(result), int(mission_type)))

    def _text(self, owner: _Owner, severity: int, text: str) -> tuple[Hashable, mavlink2.MAVLink_message]:
        return (owner[0], statustext(self._mav, severity, text))


_LIST_NAMES: Final = {int(MissionType.MISSION): "Mission", int(MissionType.FENCE): "Fence",
                      int(MissionType.RALLY): "Rally"}


def _list_name(mission_type: int) -> str:
    return _LIST_NAMES.get(int(mission_type), f"List type {mission_type}")


def _check_limits(item_timeout_s: float, max_retries: int, max_items: int) -> None:
    if not (math.isfinite(item_timeout_s) and item_timeout_s > 0):
        raise ValueError(f"item_timeout_s must be > 0, got {item_timeout_s!r}")
    if max_retries < 0:
        raise ValueError(f"max_retries must be >= 0, got {max_retries!r}")
    if not 1 <= max_items <= 65535:
        raise ValueError(f"max_items must be in 1..65535 (uint16 seq), got {max_items!r}")


def _list_table(mission: ListHandlers, lists: Mapping[int, ListHandlers] | None) -> dict[int, ListHandlers]:
    """The handlers of each list type: the mission's, and the fence's and rally's if given."""
    table = {int(MissionType.MISSION): mission}
    for mission_type, handlers in (lists or {}).items():
        if mission_type not in (MissionType.FENCE, MissionType.RALLY):
            raise ValueError(f"lists: mission_type {mission_type} is not FENCE (1) or RALLY (2)")
        table[int(mission_type)] = handlers
    return table


def _item_of(msg: Any) -> MissionItem:
    """The item of a MISSION_ITEM_INT, or of a legacy MISSION_ITEM (float degrees); MissionItemError if bad."""
    if msg.get_type() == "MISSION_ITEM":
        return MissionItem.from_float_message(msg)
    return MissionItem.from_int_message(msg)


def _item_reply(mav: mavlink2.MAVLink, owner: _Owner, item: MissionItem, seq: int,
                legacy: bool) -> mavlink2.MAVLink_message:
    """The item sent back on a download: MISSION_ITEM_INT, or MISSION_ITEM (float degrees) to a legacy request."""
    fields = item.float_fields() if legacy else item.int_fields()
    fields["seq"] = seq
    if legacy:
        return mav.mission_item_encode(owner[1], owner[2], **fields)
    return mav.mission_item_int_encode(owner[1], owner[2], **fields)


def _same_item(a: MissionItem, b: MissionItem) -> bool:
    """Field equality where NaN equals NaN (params are NaN for "default")."""
    return a.int_fields().keys() == b.int_fields().keys() and all(
        va == vb or (isinstance(va, float) and isinstance(vb, float) and math.isnan(va) and math.isnan(vb))
        for va, vb in zip(a.int_fields().values(), b.int_fields().values(), strict=True)
    )
