"""A flown mission, judged from telemetry alone: the planned path, tracking error, flight summary; pure.

The ground station knows the mission it uploaded and what the vehicle reports, nothing else. So:
  - positions are GLOBAL_POSITION_INT converted to metres north/east/down of home (a local tangent plane on the
    WGS-84 ellipsoid; exact to millimetres over the few hundred metres a micro quad flies);
  - the *planned path* is the polyline the mission describes: home on the ground, straight up to the takeoff
    altitude, through each item with a position (NAV_WAYPOINT, NAV_LOITER_*, NAV_LAND down to the ground), and
    for NAV_RETURN_TO_LAUNCH up to the return altitude (if given and higher), across to above home, and down;
  - *path deviation* is each sample's distance to that polyline (a corner the vehicle rounds counts as error:
    this is how far from the planned lines it flew, not the controller's error);
  - *setpoint error* is |position - setpoint| from LOCAL_POSITION_NED and POSITION_TARGET_LOCAL_NED at the
    same ``time_boot_ms``, when the vehicle streams setpoints: the controller's tracking error.
Times are the vehicle's ``time_boot_ms`` (simulated time for our autopilot: the flight as flown, at any speed).

Imports: the standard library and groundstation.missionfile only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from groundstation.missionfile import RELATIVE_ALT_FRAMES, HomePosition, MissionItem

Vec3 = tuple[float, float, float]

WGS84_A_M = 6378137.0
WGS84_E2 = 6.69437999014e-3
MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_CMD_NAV_LOITER_TURNS = 18
MAV_CMD_NAV_LOITER_TIME = 19
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
LANDED_ON_GROUND = 1
AIRBORNE_STATES = frozenset({2, 3, 4})  # IN_AIR, TAKEOFF, LANDING


def ned_from_geodetic(lat_deg: float, lon_deg: float, alt_amsl_m: float, home: HomePosition) -> Vec3:
    """Metres north, east, down of ``home`` (local tangent plane: meridian and prime-vertical radii at home)."""
    lat0 = math.radians(home.lat_deg)
    s = math.sin(lat0)
    w = math.sqrt(1.0 - WGS84_E2 * s * s)
    r_meridian = WGS84_A_M * (1.0 - WGS84_E2) / (w * w * w)
    r_normal = WGS84_A_M / w
    north = math.radians(lat_deg - home.lat_deg) * (r_meridian + home.alt_amsl_m)
    east = math.radians(lon_deg - home.lon_deg) * (r_normal + home.alt_amsl_m) * math.cos(lat0)
    return (north, east, home.alt_amsl_m - alt_amsl_m)


def _item_alt_rel(item: MissionItem, home: HomePosition) -> float:
    return item.z if item.frame in RELATIVE_ALT_FRAMES else item.z - home.alt_amsl_m


def planned_path(items: Sequence[MissionItem], home: HomePosition, rtl_alt_rel_m: float | None = None) -> list[Vec3]:
    """The mission's polyline in metres NED of home (see the module docstring). Starts at home on the ground."""
    path: list[Vec3] = [(0.0, 0.0, 0.0)]

    def last() -> Vec3:
        return path[-1]

    for item in items:
        cmd = item.command
        if cmd == MAV_CMD_NAV_TAKEOFF:
            n, e, _ = last()
            path.append((n, e, -_item_alt_rel(item, home)))
        elif cmd in (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_LOITER_TURNS,
                     MAV_CMD_NAV_LOITER_TIME, MAV_CMD_NAV_LAND) and item.is_global:
            here = item.x == 0.0 and item.y == 0.0 and cmd == MAV_CMD_NAV_LAND
            if here:
                n, e, _ = last()
            else:
                n, e, _ = ned_from_geodetic(item.x, item.y, home.alt_amsl_m, home)
            if cmd == MAV_CMD_NAV_LAND:
                path.append((n, e, last()[2]))
                path.append((n, e, 0.0))
            else:
                if len(path) == 1:  # a mission started on the ground climbs first
                    path.append((0.0, 0.0, -_item_alt_rel(item, home)))
                path.append((n, e, -_item_alt_rel(item, home)))
        elif cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH:
            n, e, d = last()
            if rtl_alt_rel_m is not None and -rtl_alt_rel_m < d:
                d = -rtl_alt_rel_m
                path.append((n, e, d))
            path.append((0.0, 0.0, d))
            path.append((0.0, 0.0, 0.0))
    deduped = [path[0]]
    for p in path[1:]:
        if p != deduped[-1]:
            deduped.append(p)
    return deduped


def distance_to_segment(p: Vec3, a: Vec3, b: Vec3) -> float:
    ab = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    ap = (p[0] - a[0], p[1] - a[1], p[2] - a[2])
    length2 = ab[0] ** 2 + ab[1] ** 2 + ab[2] ** 2
    t = 0.0 if length2 == 0.0 else max(0.0, min(1.0, (ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / length2))
    c = (a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2])
    return math.dist(p, c)


def distance_to_polyline(p: Vec3, path: Sequence[Vec3]) -> float:
    """Shortest distance (m) from ``p`` to the polyline ``path`` (a single point: the distance to it)."""
    if not path:
        raise ValueError("path must have at least one point")
    if len(path) == 1:
        return math.dist(p, path[0])
    return min(distance_to_segment(p, path[i], path[i + 1]) for i in range(len(path) - 1))


@dataclass(frozen=True)
class TrackSample:
    """One GLOBAL_POSITION_INT with the state known at that moment; ``t_s`` = time_boot_ms / 1000."""

    t_s: float
    pos_ned_m: Vec3
    armed: bool
    landed_state: int | None


@dataclass(frozen=True)
class SetpointSample:
    """|position - setpoint| at one time (LOCAL_POSITION_NED vs POSITION_TARGET_LOCAL_NED)."""

    t_s: float
    error_m: float


@dataclass(frozen=True)
class FlightSummary:
    duration_s: float
    distance_m: float
    waypoints_reached: int
    waypoints_total: int
    max_path_deviation_m: float
    rms_path_deviation_m: float
    max_setpoint_error_m: float | None
    rms_setpoint_error_m: float | None
    max_alt_m: float
    landed: bool
    samples: int

    @property
    def tracking_source(self) -> str:
        if self.max_setpoint_error_m is not None:
            return "POSITION_TARGET_LOCAL_NED (setpoint vs LOCAL_POSITION_NED)"
        return "distance to the planned path (polyline between waypoints)"

    @property
    def max_tracking_error_m(self) -> float:
        return self.max_setpoint_error_m if self.max_setpoint_error_m is not None else self.max_path_deviation_m

    @property
    def rms_tracking_error_m(self) -> float:
        return self.rms_setpoint_error_m if self.rms_setpoint_error_m is not None else self.rms_path_deviation_m


def flight_window(samples: Sequence[TrackSample]) -> tuple[int, int] | None:
    """Indices [first, last] of the flight: from the first airborne sample to the touchdown after it (or the end)."""
    first = next((i for i, s in enumerate(samples) if s.landed_state in AIRBORNE_STATES), None)
    if first is None:
        return None
    for j in range(first + 1, len(samples)):
        if samples[j].landed_state == LANDED_ON_GROUND:
            return (first, j)
    return (first, len(samples) - 1)


def _rms(values: Sequence[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else 0.0


def path_deviations(samples: Sequence[TrackSample], path: Sequence[Vec3]) -> list[float]:
    return [distance_to_polyline(s.pos_ned_m, path) for s in samples]


def summarize(samples: Sequence[TrackSample], path: Sequence[Vec3], reached: int, total: int,
              setpoint_errors: Sequence[SetpointSample] = ()) -> FlightSummary:
    """Duration, distance, waypoints reached, path deviation (and setpoint error) over the flight window."""
    window = flight_window(samples)
    if window is None:
        return FlightSummary(0.0, 0.0, reached, total, 0.0, 0.0, None, None, 0.0, False, len(samples))
    a, b = window
    flown = samples[a:b + 1]
    distance = sum(math.dist(flown[i].pos_ned_m, flown[i + 1].pos_ned_m) for i in range(len(flown) - 1))
    deviations = path_deviations(flown, path)
    t0, t1 = flown[0].t_s, flown[-1].t_s
    errors = [e.error_m for e in setpoint_errors if t0 <= e.t_s <= t1]
    landed = samples[b].landed_state == LANDED_ON_GROUND and b > a
    return FlightSummary(
        duration_s=t1 - t0, distance_m=distance, waypoints_reached=reached, waypoints_total=total,
        max_path_deviation_m=max(deviations, default=0.0), rms_path_deviation_m=_rms(deviations),
        max_setpoint_error_m=max(errors) if errors else None, rms_setpoint_error_m=_rms(errors) if errors else None,
        max_alt_m=max((-s.pos_ned_m[2] for s in flown), default=0.0), landed=landed, samples=len(flown))


def summary_rows(s: FlightSummary) -> list[tuple[str, str]]:
    rows = [
        ("duration", f"{s.duration_s:.1f} s (takeoff to touchdown, vehicle time)"),
        ("distance flown", f"{s.distance_m:.1f} m"),
        ("waypoints reached", f"{s.waypoints_reached} of {s.waypoints_total} mission items"),
        ("max altitude", f"{s.max_alt_m:.1f} m above home"),
        ("tracking error", f"max {s.max_tracking_error_m:.2f} m, RMS {s.rms_tracking_error_m:.2f} m "
                           f"({s.tracking_source})"),
    ]
    if s.max_setpoint_error_m is not None:
        rows.append(("path deviation", f"max {s.max_path_deviation_m:.2f} m, RMS {s.rms_path_deviation_m:.2f} m "
                                       "(distance to the planned polyline)"))
    rows.append(("landed", "yes" if s.landed else "NO"))
    rows.append(("samples", f"{s.samples} positions"))
    return rows
