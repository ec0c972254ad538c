"""The mission sequencer: which item is current, when it is reached, and what to fly next (ArduPilot's
``AP_Mission`` idea, with PX4's mission start and end behaviour). It does not fly.

Inputs per :meth:`MissionSequencer.update`: the simulated time, the vehicle's NED position (m, around the
EKF origin), whether it is on the ground, and the geodetic origin and home that turn the items' global
coordinates into NED. Outputs: the current item (``current_seq``), the mission state (MISSION_STATE), events
(:class:`MissionItemReached` per item, :class:`SpeedChange` for DO_CHANGE_SPEED), and the :data:`NavTarget`
guidance should fly now (``target``; a new ``target_id`` means "plan again").

Item semantics (MAVLINK_REQUIREMENTS.md section 4; items already validated by
:func:`autopilot.mission.items.validate_item`):

- global frames: x, y = latitude, longitude (degE7); z = altitude above mean sea level (frames 0, 5) or
  above home (frames 3, 6).
- NAV_WAYPOINT (16): p1 hold time (s, NaN = 0), p2 acceptance radius (m, NaN or <= 0 = ``NAV_ACC_RAD``),
  p4 yaw (deg, NaN = keep the heading). Reached when the horizontal distance is within the acceptance radius
  and the vertical within ``NAV_MC_ALT_RAD`` (PX4's two radii); a fly-through waypoint (hold 0) is also
  reached when the vehicle has crossed the plane through it normal to the path (from the previous point to
  the next one) within :data:`PASS_RADIUS_FACTOR` acceptance radii; and once guidance has flown a leg to its
  end (``target_flown``) with the vehicle at its last waypoint, every waypoint of the leg counts as reached, so a
  tracking error cannot stall the mission.
- Consecutive fly-through waypoints (and DO_CHANGE_SPEED items between them) form one *leg*, flown as one
  smooth trajectory; a leg ends (the vehicle stops) at a waypoint with a hold time, at a NAV_LOITER_TIME
  position, at a NAV_LAND position, before an item without a position (NAV_DELAY, NAV_TAKEOFF,
  NAV_RETURN_TO_LAUNCH, a NAV_LAND "here") and at the last item.
- NAV_TAKEOFF (22): climb vertically where the vehicle is to the item's altitude (its latitude/longitude are
  not flown: PX4 multicopters take off vertically too); reached at the altitude (within NAV_MC_ALT_RAD below).
- NAV_LAND (21): fly to the item's position (lat = lon = 0: here), then land; reached on touchdown.
- NAV_RETURN_TO_LAUNCH (20): return home and land (guidance's RTL); reached on touchdown.
  A NAV_LAND or NAV_RETURN_TO_LAUNCH ends the flight: the mission is COMPLETE on touchdown and the items
  after it are not flown (the core then disarms automatically).
- NAV_LOITER_TIME (19): fly to the position, hold p1 s there (p2-p4, loiter radius and exit, not flown).
- NAV_DELAY (93): hold where the vehicle is for p1 s (p1 < 0 asks for a time of day, which is not
  supported: no delay).
- DO_CHANGE_SPEED (178): p1 speed type (0 airspeed and 1 ground speed: the horizontal cruise speed;
  2 climb, 3 descent), p2 speed in m/s (-1 or NaN: unchanged); done at once.
- After the last item: hold (COMPLETE). MISSION_ITEM_REACHED is emitted when an item is reached (for a
  hold, on arrival); the item after it becomes current when the hold is over.
- A mission started on the ground whose current item flies to a position climbs vertically first, to the
  item's altitude or ``MIS_TAKEOFF_ALT`` above home, whichever is higher (PX4). An item reached at once is
  passed without flying: MAVProxy's WPL upload sends home as item 0 (frame 0, at home, AMSL), which is
  reached at once on the ground at home.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum

from autopilot.mission.items import MavCmd, MissionItem, MissionState
from autopilot.model.frames import GeoPoint, Vec3, ned_from_geodetic, wrap_pi
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import SpeedKind, speed_kind_from_mav

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("NAV_ACC_RAD", 1.0, 0.05, 200.0, "m",
              "Default horizontal acceptance radius of a waypoint (item p2 overrides)"),
    ParamSpec("NAV_MC_ALT_RAD", 0.5, 0.05, 200.0, "m", "Vertical acceptance radius of a waypoint"),
    ParamSpec("MIS_TAKEOFF_ALT", 2.5, 0.5, 500.0, "m",
              "Takeoff altitude above home (takeoff command without altitude; mission climb minimum)"),
)

PASS_RADIUS_FACTOR = 3.0
"""A fly-through waypoint whose plane the vehicle crossed within this many acceptance radii counts as reached."""

NEAR_ZERO_SPEED_M_S = 1e-9

# The commands as plain ints for the per-frame checks (an IntEnum member lookup costs about 0.1 us each).
_WAYPOINT = int(MavCmd.NAV_WAYPOINT)
_LOITER_TIME = int(MavCmd.NAV_LOITER_TIME)
_RETURN_TO_LAUNCH = int(MavCmd.NAV_RETURN_TO_LAUNCH)
_LAND = int(MavCmd.NAV_LAND)
_TAKEOFF = int(MavCmd.NAV_TAKEOFF)
_DELAY = int(MavCmd.NAV_DELAY)
_CHANGE_SPEED = int(MavCmd.DO_CHANGE_SPEED)
_HOLD_COMMANDS = frozenset((_WAYPOINT, _LOITER_TIME, _DELAY))
_YAW_COMMANDS = frozenset((_WAYPOINT, _TAKEOFF, _LAND))


@dataclass(frozen=True, slots=True)
class SequencerConfig:
    acc_radius_m: float = 1.0
    alt_radius_m: float = 0.5
    takeoff_alt_m: float = 2.5

    @classmethod
    def from_params(cls, params: ParamStore) -> SequencerConfig:
        return cls(params.get("NAV_ACC_RAD"), params.get("NAV_MC_ALT_RAD"), params.get("MIS_TAKEOFF_ALT"))


# ---- outputs ----------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class MissionItemReached:
    """An item was reached (broadcast MISSION_ITEM_REACHED(seq))."""

    seq: int


@dataclass(frozen=True, slots=True)
class SpeedChange:
    """DO_CHANGE_SPEED: set guidance's ``kind`` speed to ``speed_m_s``."""

    seq: int
    kind: SpeedKind
    speed_m_s: float


SequencerEvent = MissionItemReached | SpeedChange


@dataclass(frozen=True, slots=True)
class LegWaypoint:
    seq: int
    pos_ned_m: Vec3
    yaw_rad: float | None
    """None: keep the heading."""


@dataclass(frozen=True, slots=True)
class FlyLeg:
    """Fly from where the vehicle is through ``waypoints`` (NED, m) as one trajectory; stop at the last."""

    target_id: int
    waypoints: tuple[LegWaypoint, ...]


@dataclass(frozen=True, slots=True)
class Climb:
    """Climb (or descend) vertically where the vehicle is to ``down_m`` (NED z, m)."""

    target_id: int
    seq: int
    down_m: float
    yaw_rad: float | None


@dataclass(frozen=True, slots=True)
class Land:
    """Fly to ``pos_ned_m`` (None: stay here) at the current altitude, then land."""

    target_id: int
    seq: int
    pos_ned_m: Vec3 | None
    yaw_rad: float | None


@dataclass(frozen=True, slots=True)
class ReturnHome:
    """Return to launch and land (guidance's RTL procedure)."""

    target_id: int
    seq: int


@dataclass(frozen=True, slots=True)
class HoldHere:
    """Hold the current position (a delay, a finished mission, or nothing to do)."""

    target_id: int
    seq: int | None


NavTarget = FlyLeg | Climb | Land | ReturnHome | HoldHere


_MISSING = object()
"""Not in the NED cache (None is a cached value)."""


class _Phase(Enum):
    APPROACH = "approach"
    HOLDING = "holding"


# ---- item interpretation ----------------------------------------------------------------------------

def _finite_or(value: float, default: float) -> float:
    return value if math.isfinite(value) else default


def hold_time_s(item: MissionItem) -> float:
    """The time to stay at an item once reached (s): waypoint/loiter p1, delay p1; 0 otherwise."""
    if item.command in _HOLD_COMMANDS:
        return max(0.0, _finite_or(item.param1, 0.0))
    return 0.0


def item_yaw_rad(item: MissionItem) -> float | None:
    """The yaw an item asks for (p4 in degrees for waypoint, takeoff, land), or None (keep the heading)."""
    if item.command in _YAW_COMMANDS and math.isfinite(item.param4):
        return wrap_pi(math.radians(item.param4))
    return None


def _is_fly_through(item: MissionItem) -> bool:
    return item.command == _WAYPOINT and hold_time_s(item) == 0.0


def _is_leg_stop(item: MissionItem) -> bool:
    """A position item the vehicle stops at and that ends a leg."""
    if item.command == MavCmd.NAV_WAYPOINT:
        return hold_time_s(item) > 0.0
    if item.command == MavCmd.NAV_LOITER_TIME:
        return True
    return item.command == MavCmd.NAV_LAND and not item.position_is_here


# ---- the sequencer ----------------------------------------------------------------------------------

class MissionSequencer:
    """Steps through a mission; see the module docstring for the semantics. Pure: time is passed in."""

    def __init__(self, items: Sequence[MissionItem] = (), config: SequencerConfig | None = None) -> None:
        self.config = config or SequencerConfig()
        self._items: tuple[MissionItem, ...] = ()
        self._next_target_id = 1
        self._ref: tuple[GeoPoint, GeoPoint] | None = None
        self._ned_cache: dict[int, Vec3 | None] = {}
        self.set_items(items)

    # ---- mission management ------------------------------------------------------------------------
    @property
    def items(self) -> tuple[MissionItem, ...]:
        return self._items

    @property
    def total(self) -> int:
        return len(self._items)

    @property
    def current_seq(self) -> int:
        """The current item (MISSION_CURRENT.seq); the last item once COMPLETE; 0 with no mission."""
        return self._current

    @property
    def state(self) -> MissionState:
        return self._state

    @property
    def target(self) -> NavTarget | None:
        """What to fly now (meaningful while ACTIVE); None before the first update after a start."""
        return self._target

    @property
    def active(self) -> bool:
        return self._state is MissionState.ACTIVE

    def set_items(self, items: Sequence[MissionItem]) -> None:
        """Replace the mission (seq must be 0..n-1 in order); NOT_STARTED at item 0 (NO_MISSION when empty)."""
        for i, item in enumerate(items):
            if item.seq != i:
                raise ValueError(f"items[{i}].seq = {item.seq}: mission items must be numbered 0..{len(items) - 1}")
        self._items = tuple(items)
        self._fly_through = tuple(_is_fly_through(it) for it in self._items)  # per item, worked out once
        self._ned_cache = {}
        self._reset_progress(0)

    def clear(self) -> None:
        self.set_items(())

    def _reset_progress(self, seq: int) -> None:
        self._current = seq
        self._state = MissionState.NOT_STARTED if self._items else MissionState.NO_MISSION
        self._target: NavTarget | None = None
        self._phase = _Phase.APPROACH
        self._hold_until_s = 0.0
        self._climbed = False
        self._leg_seqs: tuple[int, ...] = ()
        """Items the current leg covers (position items and the speed changes between them)."""
        self._leg_wps: tuple[int, ...] = ()
        """The leg's position items, in order."""
        self._leg_start: Vec3 | None = None

    def set_current(self, seq: int) -> bool:
        """Make ``seq`` the current item (MISSION_SET_CURRENT); False when out of range.

        ACTIVE: the vehicle flies to it from where it is; COMPLETE: the mission is NOT_STARTED again at ``seq``.
        """
        if not 0 <= seq < len(self._items):
            return False
        state = self._state
        self._reset_progress(seq)
        if state in (MissionState.ACTIVE, MissionState.PAUSED):
            self._state = state
        return True

    def start(self, first_seq: int | None = None) -> bool:
        """Start (or resume) flying: at ``first_seq`` if given; at item 0 after COMPLETE; else where it was.

        False (and nothing changes) with no mission or an out-of-range ``first_seq``.
        """
        if not self._items:
            return False
        if first_seq is not None:
            if not 0 <= first_seq < len(self._items):
                return False
            self._reset_progress(first_seq)
        elif self._state is MissionState.COMPLETE:
            self._reset_progress(0)
        self._state = MissionState.ACTIVE
        self._target = None
        self._phase = _Phase.APPROACH
        self._climbed = False
        self._leg_seqs = self._leg_wps = ()
        return True

    def pause(self) -> None:
        """Leave MISSION mode: PAUSED (resume with :meth:`start`, which flies to the current item again)."""
        if self._state is MissionState.ACTIVE:
            self._state = MissionState.PAUSED
            self._target = None

    def restart_target(self) -> None:
        """Plan the current item again from where the vehicle is (e.g. after a speed change by command)."""
        if self._state is MissionState.ACTIVE:
            self._target = None

    # ---- geometry ----------------------------------------------------------------------------------
    def _set_reference(self, origin: GeoPoint, home: GeoPoint) -> None:
        if self._ref != (origin, home):
            self._ref = (origin, home)
            self._ned_cache = {}

    def item_pos_ned(self, seq: int) -> Vec3 | None:
        """The NED position (m) of a position item, None for "here" and items without a position."""
        cached = self._ned_cache.get(seq, _MISSING)
        if cached is not _MISSING:
            return cached  # type: ignore[return-value]
        item = self._items[seq]
        pos: Vec3 | None = None
        if item.has_position and not item.position_is_here and self._ref is not None:
            origin, _ = self._ref
            pos = ned_from_geodetic(origin, item.lat_deg, item.lon_deg, _amsl(item, self._ref[1]))
        self._ned_cache[seq] = pos
        return pos

    def _item_down_m(self, item: MissionItem) -> float:
        assert self._ref is not None
        return self._ref[0].alt_m - _amsl(item, self._ref[1])

    def _home_down_m(self) -> float:
        assert self._ref is not None
        origin, home = self._ref
        return origin.alt_m - home.alt_m

    def _within(self, seq: int, pos: Vec3) -> bool:
        p = self.item_pos_ned(seq)
        if p is None:
            return False
        dn, de, dd = pos[0] - p[0], pos[1] - p[1], pos[2] - p[2]
        radius = _acc_radius(self._items[seq], self.config.acc_radius_m)
        return math.hypot(dn, de) <= radius and abs(dd) <= self.config.alt_radius_m

    def _passed(self, seq: int, pos: Vec3) -> bool:
        """A fly-through waypoint inside a leg whose plane the vehicle has crossed, close enough."""
        wps = self._leg_wps
        if seq not in wps or seq == wps[-1] or not self._fly_through[seq]:
            return False
        p = self.item_pos_ned(seq)
        if p is None:
            return False
        k = wps.index(seq)
        prev = self._leg_start if k == 0 else self.item_pos_ned(wps[k - 1])
        nxt = self.item_pos_ned(wps[k + 1])
        if prev is None or nxt is None:
            return False
        radius = _acc_radius(self._items[seq], self.config.acc_radius_m)
        return _plane_crossed(prev, p, nxt, pos, PASS_RADIUS_FACTOR * radius)

    # ---- stepping ----------------------------------------------------------------------------------
    def update(self, t_s: float, pos_ned_m: Vec3, on_ground: bool, origin: GeoPoint, home: GeoPoint,
               target_flown: bool = False) -> list[SequencerEvent]:
        """Advance the mission at time ``t_s`` (s) with the vehicle at ``pos_ned_m``; returns the events.

        ``target_flown``: guidance has flown the current :attr:`target` to its end (its trajectory is over);
        then, at the last waypoint of a leg, every waypoint of the leg before it counts as reached.
        Does nothing unless ACTIVE. Afterwards :attr:`target` says what to fly.
        """
        if self._state is not MissionState.ACTIVE:
            return []
        self._set_reference(origin, home)
        events: list[SequencerEvent] = []
        for _ in range(3 * len(self._items) + 3):  # each pass either stops or moves on
            if self._state is not MissionState.ACTIVE:
                break
            item = self._items[self._current]
            if self._phase is _Phase.HOLDING:
                if t_s < self._hold_until_s:
                    break
                if item.command == MavCmd.NAV_DELAY:
                    events.append(MissionItemReached(item.seq))
                self._advance()
                continue
            if not self._item_done(item, t_s, pos_ned_m, on_ground, target_flown, events):
                self._ensure_target(item, pos_ned_m, on_ground)
                break
        return events

    def _item_done(self, item: MissionItem, t_s: float, pos: Vec3, on_ground: bool, target_flown: bool,
                   events: list[SequencerEvent]) -> bool:
        """Check the current item; when it is reached emit events and go on (True), else False."""
        cmd = item.command
        seq = item.seq
        if cmd == _CHANGE_SPEED:
            change = _speed_change(item)
            if change is not None:
                events.append(change)
                self._target = None  # plan the rest of the leg again, at the new speed
            events.append(MissionItemReached(seq))
            self._advance()
            return True
        if cmd in (_LAND, _RETURN_TO_LAUNCH):
            if not on_ground:
                return False
            events.append(MissionItemReached(seq))
            self._state = MissionState.COMPLETE  # the flight is over: later items are not flown
            self._target = HoldHere(self._new_id(), seq)
            self._leg_seqs = ()
            return True
        if cmd == _TAKEOFF:
            if pos[2] > self._item_down_m(item) + self.config.alt_radius_m:
                return False
            events.append(MissionItemReached(seq))
            self._advance()
            return True
        if cmd == _DELAY:
            self._start_hold(t_s, hold_time_s(item), seq)  # reached when the delay is over
            return True
        # NAV_WAYPOINT, NAV_LOITER_TIME
        reached = self._within(seq, pos) or self._passed(seq, pos)
        if not reached and target_flown and isinstance(self._target, FlyLeg) and seq in self._leg_wps \
                and self._within(self._leg_wps[-1], pos):
            reached = True  # the leg was flown to its end: every waypoint before it was flown through
        if not reached:
            return False
        events.append(MissionItemReached(seq))
        hold = hold_time_s(item)
        if hold > 0.0:
            self._start_hold(t_s, hold, seq)
        else:
            self._advance()
        return True

    def _start_hold(self, t_s: float, hold_s: float, seq: int) -> None:
        self._phase = _Phase.HOLDING
        self._hold_until_s = t_s + hold_s
        if self._target is None:
            self._target = HoldHere(self._new_id(), seq)

    def _advance(self) -> None:
        """Make the next item current (COMPLETE after the last); a new target unless the leg covers it."""
        self._phase = _Phase.APPROACH
        if self._current + 1 >= len(self._items):
            self._state = MissionState.COMPLETE
            if not isinstance(self._target, FlyLeg):
                self._target = HoldHere(self._new_id(), None)  # a finished leg already ends in a hold
            self._leg_seqs = ()
            self._leg_wps = ()
            return
        self._current += 1
        if self._current not in self._leg_seqs:
            self._target = None

    def _new_id(self) -> int:
        self._next_target_id += 1
        return self._next_target_id

    def _ensure_target(self, item: MissionItem, pos: Vec3, on_ground: bool) -> None:
        """Issue the target for the current, not yet reached, item unless the present target covers it."""
        cmd = item.command
        seq = item.seq
        target = self._target
        if isinstance(target, Climb) and target.seq == seq and cmd != _TAKEOFF:
            # the climb before the first position item of a mission started on the ground
            if pos[2] > target.down_m + self.config.alt_radius_m:
                return
            self._climbed = True
            target = self._target = None
        if isinstance(target, FlyLeg) and cmd == _LAND and seq in self._leg_seqs:
            if not self._within(seq, pos):
                return
            target = None  # at the land position that ended the leg: now descend
            self._target = Land(self._new_id(), seq, self.item_pos_ned(seq), item_yaw_rad(item))
            return
        if target is not None:
            return  # the present target covers the item (checked on every frame: no more work than this)
        yaw = item_yaw_rad(item)
        if cmd == MavCmd.NAV_TAKEOFF:
            self._target = Climb(self._new_id(), seq, self._item_down_m(item), yaw)
        elif cmd == MavCmd.NAV_RETURN_TO_LAUNCH:
            self._target = ReturnHome(self._new_id(), seq)
        elif cmd == MavCmd.NAV_LAND and item.position_is_here:
            self._target = Land(self._new_id(), seq, None, yaw)
        elif on_ground and not self._climbed:
            # a position item with the vehicle on the ground: climb vertically first (PX4)
            down = min(self._item_down_m(item), self._home_down_m() - self.config.takeoff_alt_m)
            self._target = Climb(self._new_id(), seq, down, None)
        elif cmd == MavCmd.NAV_LAND:
            self._target = Land(self._new_id(), seq, self.item_pos_ned(seq), yaw)
        else:
            self._target = self._leg_from(seq, pos)

    def _leg_from(self, first: int, pos: Vec3) -> FlyLeg:
        """The leg starting at position item ``first``: fly-through waypoints up to the first stop."""
        waypoints, seqs = _leg_items(self._items, first, self.item_pos_ned)
        self._leg_seqs = tuple(seqs)
        self._leg_wps = tuple(w.seq for w in waypoints)
        self._leg_start = pos
        return FlyLeg(self._new_id(), tuple(waypoints))


def _amsl(item: MissionItem, home: GeoPoint) -> float:
    """An item's altitude above mean sea level (relative frames: above ``home``)."""
    return item.alt_m + home.alt_m if item.alt_is_relative else item.alt_m


def _acc_radius(item: MissionItem, default_m: float) -> float:
    """A waypoint's own acceptance radius (p2 > 0), else ``default_m`` (NAV_ACC_RAD)."""
    if item.command == _WAYPOINT and math.isfinite(item.param2) and item.param2 > 0.0:
        return item.param2
    return default_m


def _plane_crossed(prev: Vec3, p: Vec3, nxt: Vec3, pos: Vec3, max_dist_m: float) -> bool:
    """``pos`` is within ``max_dist_m`` of waypoint ``p`` and past the plane through it normal to prev -> nxt."""
    n = (nxt[0] - prev[0], nxt[1] - prev[1], nxt[2] - prev[2])
    if n[0] * n[0] + n[1] * n[1] + n[2] * n[2] < 1e-12:
        return False  # the path comes back to where it came from: no crossing direction
    rel = (pos[0] - p[0], pos[1] - p[1], pos[2] - p[2])
    dist = math.sqrt(rel[0] ** 2 + rel[1] ** 2 + rel[2] ** 2)
    if dist > max_dist_m:
        return False
    return n[0] * rel[0] + n[1] * rel[1] + n[2] * rel[2] >= 0.0


def _leg_items(items: Sequence[MissionItem], first: int, pos_ned: Callable[[int], Vec3 | None]
               ) -> tuple[list[LegWaypoint], list[int]]:
    """The waypoints of the leg starting at position item ``first`` (fly-through ones up to the first stop) and
    the items it covers (speed changes inside it included, a trailing one left to the next leg)."""
    waypoints: list[LegWaypoint] = []
    seqs: list[int] = []
    for j in range(first, len(items)):
        it = items[j]
        if it.command == MavCmd.DO_CHANGE_SPEED:
            seqs.append(j)
            continue
        if it.command not in (MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME, MavCmd.NAV_LAND):
            break
        if it.command == MavCmd.NAV_LAND and it.position_is_here:
            break
        p = pos_ned(j)
        assert p is not None
        waypoints.append(LegWaypoint(j, p, item_yaw_rad(it)))
        seqs.append(j)
        if not _is_fly_through(it):
            break  # a stop: hold time, loiter, land position
    while seqs and items[seqs[-1]].command == MavCmd.DO_CHANGE_SPEED:
        seqs.pop()  # a trailing speed change belongs to the next leg
    return waypoints, seqs


def _speed_change(item: MissionItem) -> SpeedChange | None:
    speed = item.param2
    if not math.isfinite(speed) or speed <= 0.0:
        return None  # -1 (or NaN, 0): unchanged
    return SpeedChange(item.seq, speed_kind_from_mav(item.param1), float(speed))
