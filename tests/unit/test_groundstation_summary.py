"""Flight summary from telemetry: local coordinates, the planned polyline, distances and tracking error."""

from __future__ import annotations

import math

import pytest

from groundstation.missionfile import HomePosition, MissionItem
from groundstation.summary import (
    SetpointSample,
    TrackSample,
    distance_to_polyline,
    flight_window,
    ned_from_geodetic,
    planned_path,
    summarize,
)

HOME = HomePosition(47.397742, 8.545594, 488.0)


def test_ned_from_geodetic_scales_at_zurich() -> None:
    n, e, d = ned_from_geodetic(HOME.lat_deg + 1e-4, HOME.lon_deg + 1e-4, 493.0, HOME)
    assert n == pytest.approx(11.12, abs=0.02)  # 1e-4 deg of latitude ~ 11.1 m
    assert e == pytest.approx(7.53, abs=0.02)  # times cos(47.4 deg)
    assert d == pytest.approx(-5.0)


def test_distance_to_polyline() -> None:
    path = [(0.0, 0.0, 0.0), (10.0, 0.0, 0.0), (10.0, 10.0, 0.0)]
    assert distance_to_polyline((5.0, 1.0, 0.0), path) == pytest.approx(1.0)
    assert distance_to_polyline((12.0, 5.0, 0.0), path) == pytest.approx(2.0)
    assert distance_to_polyline((-3.0, -4.0, 0.0), path) == pytest.approx(5.0)
    assert distance_to_polyline((1.0, 1.0, 1.0), [(0.0, 0.0, 0.0)]) == pytest.approx(math.sqrt(3))


def wp(n: float, e: float, alt: float) -> MissionItem:
    lat = HOME.lat_deg + n / 111_180.0
    lon = HOME.lon_deg + e / 75_490.0
    return MissionItem(command=16, frame=3, x=lat, y=lon, z=alt)


def test_planned_path_takeoff_waypoints_rtl() -> None:
    items = [MissionItem(command=22, frame=3, x=HOME.lat_deg, y=HOME.lon_deg, z=5.0), wp(20, 0, 5), wp(20, 20, 8),
             MissionItem(command=178, frame=2, x=0, y=0, z=0, param2=3.0),
             MissionItem(command=20, frame=2, x=0, y=0, z=0)]
    path = planned_path(items, HOME, rtl_alt_rel_m=10.0)
    assert path[0] == (0.0, 0.0, 0.0) and path[1] == (0.0, 0.0, -5.0)
    assert path[2] == pytest.approx((20.0, 0.0, -5.0), abs=0.05)
    assert path[3] == pytest.approx((20.0, 20.0, -8.0), abs=0.05)
    assert path[4] == pytest.approx((20.0, 20.0, -10.0), abs=0.05)  # RTL climbs to its return altitude
    assert path[5:] == [(0.0, 0.0, -10.0), (0.0, 0.0, 0.0)]


def test_planned_path_climbs_first_without_takeoff_and_lands_here() -> None:
    items = [wp(10, 0, 4), MissionItem(command=21, frame=3, x=0.0, y=0.0, z=0.0)]
    path = planned_path(items, HOME)
    assert path[1] == (0.0, 0.0, -4.0)
    assert path[-1] == pytest.approx((10.0, 0.0, 0.0), abs=0.05)


def samples_of(points: list[tuple[float, tuple[float, float, float], int]]) -> list[TrackSample]:
    return [TrackSample(t, p, True, state) for t, p, state in points]


def test_summary_over_the_flight_window() -> None:
    path = [(0.0, 0.0, 0.0), (0.0, 0.0, -5.0), (10.0, 0.0, -5.0)]
    samples = samples_of([(0.0, (0.0, 0.0, 0.0), 1), (1.0, (0.0, 0.0, -2.0), 3), (2.0, (0.0, 0.0, -5.0), 2),
                          (3.0, (5.0, 1.0, -5.0), 2), (4.0, (10.0, 0.0, -5.0), 2), (6.0, (10.0, 0.0, 0.0), 1),
                          (7.0, (10.0, 0.0, 0.0), 1)])
    assert flight_window(samples) == (1, 5)
    s = summarize(samples, path, reached=3, total=3, setpoint_errors=[SetpointSample(2.0, 0.1),
                                                                      SetpointSample(3.0, 0.3)])
    assert s.duration_s == pytest.approx(5.0)
    assert s.distance_m == pytest.approx(3.0 + 2 * math.hypot(5.0, 1.0) + 5.0)
    assert s.max_path_deviation_m == pytest.approx(5.0)  # the descent at the end is off this short plan
    assert s.max_tracking_error_m == pytest.approx(0.3) and "POSITION_TARGET" in s.tracking_source
    assert s.rms_setpoint_error_m == pytest.approx(math.sqrt((0.01 + 0.09) / 2))
    assert s.landed and s.max_alt_m == pytest.approx(5.0)


def test_summary_without_setpoints_uses_the_path_and_without_flight_is_empty() -> None:
    samples = samples_of([(0.0, (0.0, 0.0, 0.0), 2), (1.0, (3.0, 4.0, 0.0), 2)])
    s = summarize(samples, [(0.0, 0.0, 0.0)], reached=0, total=2)
    assert s.max_tracking_error_m == pytest.approx(5.0) and "planned path" in s.tracking_source
    assert not s.landed
    idle = summarize(samples_of([(0.0, (0.0, 0.0, 0.0), 1)]), [(0.0, 0.0, 0.0)], 0, 2)
    assert idle.duration_s == 0.0 and not idle.landed
