"""Geofence and rally points: the lists from the mission protocol, their validation, and the geometry (pure).

A fence list (``mission_type`` FENCE, MAVLink common.xml ``MAV_CMD_NAV_FENCE_*``) holds:

- polygon vertices, inclusion (5001) or exclusion (5002): param1 = the polygon's vertex count (>= 3, the
  same on every vertex, the vertices in sequence), param2 = the inclusion group (inclusion polygons);
- circles, inclusion (5003) or exclusion (5004): param1 = the radius (m), param2 = the inclusion group;
- at most one return point (5000): where to go after a breach (stored and returned; PX4 does not fly to it
  either when GF_ACTION is RTL).

x, y are latitude and longitude (degE7) in any global frame (QGroundControl sends GLOBAL, MAVSDK
GLOBAL_INT); the altitude of a vertex or circle is ignored (vertical limits are GF_MAX_VER_DIST's). A whole
list is checked by :func:`fence_from_items`, which raises :class:`~autopilot.mission.items.MissionItemError`
naming the first bad item, so that an invalid upload keeps the old fence.

Which positions are inside (MAVLink common.xml, the inclusion group of param2): the vehicle must be inside
every inclusion fence of at least one group (all in group 0 by default: inside all of them), and outside
every exclusion fence. No inclusion fence means no horizontal limit but the exclusions and
``GF_MAX_HOR_DIST``.

A rally list (``mission_type`` RALLY) holds ``MAV_CMD_NAV_RALLY_POINT`` (5100) items, a position each;
:func:`rtl_destination` picks the nearest of home and the rally points (PX4 ``RTL_TYPE`` 0,
``navigator/rtl_params.yaml``).

Geometry is on the tangent plane around a reference point (home), as everything else in the flight stack
(:func:`autopilot.model.frames.ned_from_geodetic`): good to centimetres over the few kilometres a fence spans.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import IntEnum

from autopilot.mission.items import (
    GLOBAL_FRAMES,
    RELATIVE_ALT_FRAMES,
    MissionItem,
    MissionItemError,
    MissionResult,
    MissionType,
)
from autopilot.model.frames import GeoPoint, ned_from_geodetic
from autopilot.model.params import ParamSpec

__all__ = [
    "PARAMS",
    "Breach",
    "FenceCircle",
    "FenceCmd",
    "FenceLimits",
    "FencePolygon",
    "GeoFence",
    "LocalFence",
    "RallyPoint",
    "braking_distance_m",
    "check_breach",
    "fence_from_items",
    "fence_to_items",
    "mission_fence_violation",
    "rally_from_items",
    "rally_to_items",
    "rtl_destination",
    "validate_fence_item",
    "validate_rally_item",
]

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("RTL_TYPE", 0.0, 0.0, 1.0, "", "RTL destination: 0 nearest of home and rally points, 1 home only"),
)

_LAT_LIMIT_E7 = 900_000_000
_LON_LIMIT_E7 = 1_800_000_000
MISSION_CHECK_STEP_M = 1.0
"""A mission leg is checked against the fence at points this far apart."""


class FenceCmd(IntEnum):
    """The MAV_CMD values of fence and rally lists (MAVLink common.xml)."""

    RETURN_POINT = 5000
    POLYGON_VERTEX_INCLUSION = 5001
    POLYGON_VERTEX_EXCLUSION = 5002
    CIRCLE_INCLUSION = 5003
    CIRCLE_EXCLUSION = 5004
    RALLY_POINT = 5100


_VERTEX = (FenceCmd.POLYGON_VERTEX_INCLUSION, FenceCmd.POLYGON_VERTEX_EXCLUSION)
_CIRCLE = (FenceCmd.CIRCLE_INCLUSION, FenceCmd.CIRCLE_EXCLUSION)


@dataclass(frozen=True, slots=True)
class FencePolygon:
    inclusion: bool
    vertices_deg: tuple[tuple[float, float], ...]
    """(latitude, longitude) in degrees, in upload order."""
    group: int = 0


@dataclass(frozen=True, slots=True)
class FenceCircle:
    inclusion: bool
    lat_deg: float
    lon_deg: float
    radius_m: float
    group: int = 0


@dataclass(frozen=True, slots=True)
class RallyPoint:
    lat_deg: float
    lon_deg: float
    alt_m: float
    alt_is_relative: bool
    """True: alt_m is above home (frames 3, 6); False: AMSL."""

    def amsl_m(self, home: GeoPoint) -> float:
        return home.alt_m + self.alt_m if self.alt_is_relative else self.alt_m


@dataclass(frozen=True, slots=True)
class GeoFence:
    """A validated fence list, with the items it came from (a download returns them unchanged)."""

    polygons: tuple[FencePolygon, ...] = ()
    circles: tuple[FenceCircle, ...] = ()
    return_point: GeoPoint | None = None
    items: tuple[MissionItem, ...] = ()

    @property
    def empty(self) -> bool:
        return not (self.polygons or self.circles)

    @property
    def has_inclusion(self) -> bool:
        return any(p.inclusion for p in self.polygons) or any(c.inclusion for c in self.circles)

    def local(self, origin: GeoPoint) -> LocalFence:
        """The fence on the tangent plane around ``origin`` (north, east in metres)."""
        def ne(lat: float, lon: float) -> tuple[float, float]:
            n, e, _ = ned_from_geodetic(origin, lat, lon, origin.alt_m)
            return (n, e)

        return LocalFence(
            polygons=tuple((p.inclusion, p.group, tuple(ne(*v) for v in p.vertices_deg)) for p in self.polygons),
            circles=tuple((c.inclusion, c.group, *ne(c.lat_deg, c.lon_deg), c.radius_m) for c in self.circles),
        )


# ---- validation --------------------------------------------------------------------------------
def _bad(result: MissionResult, field: str, item: MissionItem, what: str) -> MissionItemError:
    return MissionItemError(result, field, f"item {item.seq}: {what}")


def _check_common(item: MissionItem, mission_type: MissionType, commands: Sequence[int]) -> None:
    if item.mission_type != mission_type:
        raise _bad(MissionResult.ERROR, "mission_type", item,
                   f"mission_type {item.mission_type} is not {mission_type.name} ({int(mission_type)})")
    if item.command not in commands:
        raise _bad(MissionResult.UNSUPPORTED, "command", item,
                   f"command {item.command} is not a {mission_type.name.lower()} item (allowed {sorted(commands)})")
    if item.frame not in GLOBAL_FRAMES:
        raise _bad(MissionResult.UNSUPPORTED_FRAME, "frame", item,
                   f"frame {item.frame} is not a global frame (allowed {sorted(GLOBAL_FRAMES)})")
    if abs(item.x) > _LAT_LIMIT_E7:
        raise _bad(MissionResult.INVALID_PARAM5_X, "x", item, f"latitude {item.x} degE7 outside +-90 deg")
    if abs(item.y) > _LON_LIMIT_E7:
        raise _bad(MissionResult.INVALID_PARAM6_Y, "y", item, f"longitude {item.y} degE7 outside +-180 deg")


def _group(item: MissionItem) -> int:
    g = item.param2
    return 0 if math.isnan(g) else int(round(g))


def _polygon_at(items: Sequence[MissionItem], start: int) -> FencePolygon:
    """The polygon whose first vertex is ``items[start]``; raises naming the bad vertex."""
    first = items[start]
    count_f = first.param1
    if not (math.isfinite(count_f) and count_f == int(count_f) and count_f >= 3):
        raise _bad(MissionResult.INVALID_PARAM1, "param1", first,
                   f"polygon vertex count {count_f!r} (need a whole number >= 3)")
    count = int(count_f)
    if start + count > len(items):
        raise _bad(MissionResult.INVALID_PARAM1, "param1", first,
                   f"polygon of {count} vertices but only {len(items) - start} items follow")
    for item in items[start:start + count]:
        if item.command != first.command:
            raise _bad(MissionResult.INVALID, "command", item,
                       f"polygon of {count} vertices from item {first.seq} interrupted by command {item.command}")
        if item.param1 != count_f:
            raise _bad(MissionResult.INVALID_PARAM1, "param1", item,
                       f"vertex count {item.param1!r} differs from {count} of the polygon at item {first.seq}")
    return FencePolygon(first.command == FenceCmd.POLYGON_VERTEX_INCLUSION,
                        tuple((v.lat_deg, v.lon_deg) for v in items[start:start + count]), _group(first))


def _circle(item: MissionItem) -> FenceCircle:
    r = item.param1
    if not (math.isfinite(r) and r > 0.0):
        raise _bad(MissionResult.INVALID_PARAM1, "param1", item, f"circle radius {r!r} m (need > 0)")
    return FenceCircle(item.command == FenceCmd.CIRCLE_INCLUSION, item.lat_deg, item.lon_deg, r, _group(item))


_FENCE_COMMANDS = (FenceCmd.RETURN_POINT, *_VERTEX, *_CIRCLE)


def validate_fence_item(item: MissionItem) -> MissionItem:
    """One fence item as it arrives (type, command, frame, coordinates); the list is checked whole later."""
    _check_common(item, MissionType.FENCE, _FENCE_COMMANDS)
    return item


def validate_rally_item(item: MissionItem) -> MissionItem:
    """One rally item as it arrives."""
    _check_common(item, MissionType.RALLY, (FenceCmd.RALLY_POINT,))
    if not math.isfinite(item.z):
        raise _bad(MissionResult.INVALID_PARAM7, "z", item, f"rally point altitude {item.z!r} m")
    return item


def fence_from_items(items: Sequence[MissionItem]) -> GeoFence:
    """Validate a whole fence list and build the fence; raises MissionItemError naming the first bad item."""
    for i, item in enumerate(items):
        if item.seq != i:
            raise _bad(MissionResult.INVALID_SEQUENCE, "seq", item, f"expected seq {i}")
        validate_fence_item(item)
    polygons: list[FencePolygon] = []
    circles: list[FenceCircle] = []
    ret: GeoPoint | None = None
    i = 0
    while i < len(items):
        item = items[i]
        if item.command in _VERTEX:
            polygon = _polygon_at(items, i)
            polygons.append(polygon)
            i += len(polygon.vertices_deg)
            continue
        if item.command in _CIRCLE:
            circles.append(_circle(item))
        else:
            if ret is not None:
                raise _bad(MissionResult.INVALID, "command", item, "a second return point (at most one)")
            if not math.isfinite(item.z):
                raise _bad(MissionResult.INVALID_PARAM7, "z", item, f"return point altitude {item.z!r} m")
            ret = GeoPoint(item.lat_deg, item.lon_deg, item.z)
        i += 1
    return GeoFence(tuple(polygons), tuple(circles), ret, tuple(items))


def rally_from_items(items: Sequence[MissionItem]) -> tuple[RallyPoint, ...]:
    """Validate a whole rally list; raises MissionItemError naming the first bad item."""
    points = []
    for i, item in enumerate(items):
        if item.seq != i:
            raise _bad(MissionResult.INVALID_SEQUENCE, "seq", item, f"expected seq {i}")
        validate_rally_item(item)
        points.append(RallyPoint(item.lat_deg, item.lon_deg, item.z, item.frame in RELATIVE_ALT_FRAMES))
    return tuple(points)


def _item(seq: int, mission_type: MissionType, command: FenceCmd, lat: float, lon: float, z: float = 0.0,
          p1: float = 0.0, p2: float = 0.0, frame: int = 5) -> MissionItem:
    return MissionItem(seq=seq, frame=frame, command=int(command), current=0, autocontinue=0, param1=p1,
                       param2=p2, param3=0.0, param4=0.0, x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), z=z,
                       mission_type=int(mission_type))


def fence_to_items(fence: GeoFence) -> tuple[MissionItem, ...]:
    """Items for a fence built in code (polygons, then circles, then the return point, frame GLOBAL_INT)."""
    out: list[MissionItem] = []
    for p in fence.polygons:
        cmd = FenceCmd.POLYGON_VERTEX_INCLUSION if p.inclusion else FenceCmd.POLYGON_VERTEX_EXCLUSION
        for lat, lon in p.vertices_deg:
            out.append(_item(len(out), MissionType.FENCE, cmd, lat, lon, p1=len(p.vertices_deg), p2=p.group))
    for c in fence.circles:
        cmd = FenceCmd.CIRCLE_INCLUSION if c.inclusion else FenceCmd.CIRCLE_EXCLUSION
        out.append(_item(len(out), MissionType.FENCE, cmd, c.lat_deg, c.lon_deg, p1=c.radius_m, p2=c.group))
    if fence.return_point is not None:
        r = fence.return_point
        out.append(_item(len(out), MissionType.FENCE, FenceCmd.RETURN_POINT, r.lat_deg, r.lon_deg, r.alt_m))
    return tuple(out)


def rally_to_items(points: Sequence[RallyPoint]) -> tuple[MissionItem, ...]:
    """Items for rally points built in code (frame GLOBAL_RELATIVE_ALT_INT or GLOBAL_INT as each says)."""
    return tuple(_item(i, MissionType.RALLY, FenceCmd.RALLY_POINT, p.lat_deg, p.lon_deg, p.alt_m,
                       frame=6 if p.alt_is_relative else 5) for i, p in enumerate(points))


# ---- geometry ----------------------------------------------------------------------------------
def _inside_polygon(n: float, e: float, vertices: Sequence[tuple[float, float]]) -> bool:
    """Even-odd ray casting (a point on an edge counts either way, within rounding)."""
    inside = False
    j = len(vertices) - 1
    for i in range(len(vertices)):
        ni, ei = vertices[i]
        nj, ej = vertices[j]
        if (ei > e) != (ej > e) and n < (nj - ni) * (e - ei) / (ej - ei) + ni:
            inside = not inside
        j = i
    return inside


@dataclass(frozen=True, slots=True)
class LocalFence:
    """A fence on the tangent plane: polygons (inclusion, group, ((n, e), ...)), circles (inclusion, group, n, e, r)."""

    polygons: tuple[tuple[bool, int, tuple[tuple[float, float], ...]], ...]
    circles: tuple[tuple[bool, int, float, float, float], ...]

    def contains(self, north_m: float, east_m: float) -> tuple[bool, str]:
        """Whether the horizontal position is allowed, and if not, why (for the STATUSTEXT)."""
        groups: dict[int, bool] = {}
        for inclusion, group, vertices in self.polygons:
            inside = _inside_polygon(north_m, east_m, vertices)
            if inclusion:
                groups[group] = groups.get(group, True) and inside
            elif inside:
                return False, "inside an exclusion polygon"
        for inclusion, group, cn, ce, r in self.circles:
            inside = math.hypot(north_m - cn, east_m - ce) <= r
            if inclusion:
                groups[group] = groups.get(group, True) and inside
            elif inside:
                return False, "inside an exclusion circle"
        if groups and not any(groups.values()):
            return False, "outside the inclusion fence"
        return True, ""


@dataclass(frozen=True, slots=True)
class FenceLimits:
    """The parameter limits from home (0: off): GF_MAX_HOR_DIST, GF_MAX_VER_DIST."""

    max_hor_dist_m: float = 0.0
    max_ver_dist_m: float = 0.0


class Breach(IntEnum):
    """FENCE_BREACH (MAVLink common.xml), FENCE_STATUS.breach_type."""

    NONE = 0
    MIN_ALT = 1
    MAX_ALT = 2
    BOUNDARY = 3


def check_breach(fence: LocalFence | None, limits: FenceLimits, pos_ned_m: tuple[float, float, float]
                 ) -> tuple[Breach, str]:
    """Which limit the position (NED around home, m) is beyond, and a text naming it.

    The altitude limit is tested first (FENCE_BREACH MAXALT), then the horizontal distance from home and
    the fence polygons and circles (BOUNDARY).
    """
    n, e, d = pos_ned_m
    if limits.max_ver_dist_m > 0.0 and -d > limits.max_ver_dist_m:
        return Breach.MAX_ALT, f"exceeding maximum altitude {limits.max_ver_dist_m:.0f} m"
    if limits.max_hor_dist_m > 0.0 and math.hypot(n, e) > limits.max_hor_dist_m:
        return Breach.BOUNDARY, "exceeding maximum distance to Home"
    if fence is not None:
        ok, why = fence.contains(n, e)
        if not ok:
            return Breach.BOUNDARY, why
    return Breach.NONE, ""


def braking_distance_m(speed_m_s: float, decel_m_s2: float) -> float:
    """Distance to stop from ``speed_m_s`` at a constant deceleration: v^2 / (2 a)."""
    if decel_m_s2 <= 0.0:
        return math.inf
    return speed_m_s * speed_m_s / (2.0 * decel_m_s2)


def predicted_position(pos_ned_m: tuple[float, float, float], vel_ned_m_s: tuple[float, float, float],
                       decel_hor_m_s2: float, decel_ver_m_s2: float) -> tuple[float, float, float]:
    """Where the vehicle would stop if it braked now: the position plus the braking distance along its velocity
    (PX4's GF_PREDICT uses the braking distance the same way, ``navigator/geofence.cpp``)."""
    n, e, d = pos_ned_m
    vn, ve, vd = vel_ned_m_s
    speed = math.hypot(vn, ve)
    if speed > 1e-6:
        k = braking_distance_m(speed, decel_hor_m_s2) / speed
        n += vn * k
        e += ve * k
    if abs(vd) > 1e-6:
        d += math.copysign(braking_distance_m(abs(vd), decel_ver_m_s2), vd)
    return (n, e, d)


def mission_fence_violation(fence: LocalFence | None, limits: FenceLimits, origin: GeoPoint,
                            items: Sequence[MissionItem]) -> str | None:
    """The first mission item whose position, or the leg to it, leaves the fence; None when all stay inside.

    Positions are the items with a position (waypoints, takeoff, land, loiter), ``origin`` = home; items
    whose position is "here" (lat = lon = 0) are skipped. Legs are checked every MISSION_CHECK_STEP_M.
    """
    prev: tuple[float, float, float] | None = None
    for item in items:
        if not item.has_position or item.position_is_here or not item.is_global:
            continue
        alt_amsl = origin.alt_m + item.z if item.alt_is_relative else item.z
        point = ned_from_geodetic(origin, item.lat_deg, item.lon_deg, alt_amsl)
        breach, why = check_breach(fence, limits, point)
        if breach is not Breach.NONE:
            return f"mission item {item.seq} (command {item.command}) is outside the geofence: {why}"
        if prev is not None:
            length = math.dist(prev[:2], point[:2])
            steps = int(length / MISSION_CHECK_STEP_M)
            for k in range(1, steps):
                f = k / steps
                mid = tuple(a + (b - a) * f for a, b in zip(prev, point, strict=True))
                breach, why = check_breach(fence, limits, (mid[0], mid[1], mid[2]))
                if breach is not Breach.NONE:
                    return f"the leg to mission item {item.seq} leaves the geofence: {why}"
        prev = point
    return None


def rtl_destination(home: GeoPoint, rally: Sequence[RallyPoint], lat_deg: float, lon_deg: float,
                    rtl_type: int = 0) -> GeoPoint:
    """Where RTL goes: the nearest (horizontally, from lat/lon) of home and the rally points for RTL_TYPE 0,
    home for RTL_TYPE 1. The altitude is the point's AMSL altitude (home's for home)."""
    if rtl_type != 0 or not rally:
        return home
    best = home
    n, e, _ = ned_from_geodetic(home, lat_deg, lon_deg, home.alt_m)
    best_d = math.hypot(n, e)
    for p in rally:
        pn, pe, _ = ned_from_geodetic(home, p.lat_deg, p.lon_deg, home.alt_m)
        d = math.hypot(n - pn, e - pe)
        if d < best_d:
            best, best_d = GeoPoint(p.lat_deg, p.lon_deg, p.amsl_m(home)), d
    return best
