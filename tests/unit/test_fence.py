"""Geofence and rally lists: validation of whole lists, breach geometry, prediction, mission checks, RTL target."""

from __future__ import annotations

from dataclasses import replace

import pytest

from autopilot.mission.fence import (
    Breach,
    FenceCircle,
    FenceCmd,
    FenceLimits,
    FencePolygon,
    GeoFence,
    RallyPoint,
    braking_distance_m,
    check_breach,
    fence_from_items,
    fence_to_items,
    mission_fence_violation,
    predicted_position,
    rally_from_items,
    rally_to_items,
    rtl_destination,
)
from autopilot.mission.items import MavCmd, MissionItem, MissionItemError, MissionResult, MissionType
from autopilot.model.frames import DEFAULT_HOME, GeoPoint, geodetic_from_ned, ned_from_geodetic

HOME = DEFAULT_HOME


def ll(north_m: float, east_m: float) -> tuple[float, float]:
    lat, lon, _ = geodetic_from_ned(HOME, (north_m, east_m, 0.0))
    return (lat, lon)


SQUARE_50 = FencePolygon(True, (ll(50, -50), ll(50, 50), ll(-50, 50), ll(-50, -50)))
NO_FLY = FenceCircle(False, *ll(20, 20), 10.0)
FENCE = GeoFence((SQUARE_50,), (NO_FLY,), GeoPoint(*ll(0, 0), HOME.alt_m + 10))


def items_of(fence: GeoFence) -> list[MissionItem]:
    return list(fence_to_items(fence))


# ---- round trip and validation ---------------------------------------------------------------
def test_fence_round_trip_keeps_the_items_and_geometry() -> None:
    items = items_of(FENCE)
    assert [i.command for i in items] == [5001] * 4 + [5004, 5000]
    fence = fence_from_items(items)
    assert fence.items == tuple(items)
    flat = [c for v in fence.polygons[0].vertices_deg for c in v]
    assert flat == pytest.approx([c for v in SQUARE_50.vertices_deg for c in v], abs=1e-7)
    assert fence.circles[0].radius_m == 10.0 and not fence.circles[0].inclusion
    assert fence.return_point is not None and fence.return_point.alt_m == pytest.approx(HOME.alt_m + 10)
    assert fence.has_inclusion and not fence.empty


def test_two_polygons_back_to_back_and_frame_global_are_accepted() -> None:
    tri = FencePolygon(False, (ll(0, 0), ll(5, 0), ll(0, 5)))
    items = [replace(i, frame=0) for i in items_of(GeoFence((SQUARE_50, SQUARE_50, tri)))]
    fence = fence_from_items(items)
    assert [len(p.vertices_deg) for p in fence.polygons] == [4, 4, 3]
    assert [p.inclusion for p in fence.polygons] == [True, True, False]


def expect_error(items: list[MissionItem], result: MissionResult, seq: int) -> MissionItemError:
    with pytest.raises(MissionItemError) as err:
        fence_from_items(items)
    assert err.value.result is result
    assert f"item {seq}:" in str(err.value)
    return err.value


def test_vertex_count_changing_mid_polygon_is_refused_naming_the_item() -> None:
    items = items_of(FENCE)
    items[2] = replace(items[2], param1=5.0)
    err = expect_error(items, MissionResult.INVALID_PARAM1, 2)
    assert "differs from 4" in str(err)


def test_polygon_of_two_vertices_is_refused() -> None:
    items = [replace(i, param1=2.0) for i in items_of(GeoFence((SQUARE_50,)))][:2]
    expect_error(items, MissionResult.INVALID_PARAM1, 0)


def test_truncated_or_interrupted_polygon_is_refused() -> None:
    items = items_of(GeoFence((SQUARE_50,)))
    expect_error(items[:3], MissionResult.INVALID_PARAM1, 0)
    mixed = items_of(GeoFence((SQUARE_50,), (NO_FLY,)))
    mixed[2], mixed[4] = replace(mixed[4], seq=2), replace(mixed[2], seq=4)
    expect_error(mixed, MissionResult.INVALID, 2)


def test_a_waypoint_in_a_fence_list_is_refused() -> None:
    items = items_of(FENCE)
    items[1] = replace(items[1], command=int(MavCmd.NAV_WAYPOINT))
    err = expect_error(items, MissionResult.UNSUPPORTED, 1)
    assert "command 16" in str(err)


def test_wrong_frame_type_or_values_are_refused() -> None:
    items = items_of(FENCE)
    expect_error([replace(items[0], frame=1), *items[1:]], MissionResult.UNSUPPORTED_FRAME, 0)
    expect_error([*items[:4], replace(items[4], param1=0.0), items[5]], MissionResult.INVALID_PARAM1, 4)
    expect_error([*items[:5], replace(items[5], mission_type=int(MissionType.MISSION))], MissionResult.ERROR, 5)
    expect_error([*items, replace(items[5], seq=6)], MissionResult.INVALID, 6)
    expect_error([*items[:3], replace(items[3], x=950_000_000), *items[4:]], MissionResult.INVALID_PARAM5_X, 3)
    expect_error([items[1], *items[1:]], MissionResult.INVALID_SEQUENCE, 1)


def test_empty_fence_is_valid_and_empty() -> None:
    fence = fence_from_items([])
    assert fence.empty and not fence.has_inclusion


# ---- breach geometry -------------------------------------------------------------------------
LOCAL = FENCE.local(HOME)


@pytest.mark.parametrize(
    ("north", "east", "breach"),
    [
        (0.0, 0.0, Breach.NONE),
        (49.0, -49.0, Breach.NONE),
        (51.0, 0.0, Breach.BOUNDARY),
        (0.0, -80.0, Breach.BOUNDARY),
        (20.0, 25.0, Breach.BOUNDARY),     # inside the exclusion circle
        (20.0, 31.0, Breach.NONE),
    ],
)
def test_breach_of_polygon_and_exclusion_circle(north: float, east: float, breach: Breach) -> None:
    assert check_breach(LOCAL, FenceLimits(), (north, east, -10.0))[0] is breach


def test_breach_texts_name_the_limit() -> None:
    assert check_breach(LOCAL, FenceLimits(), (80, 0, -5))[1] == "outside the inclusion fence"
    assert check_breach(LOCAL, FenceLimits(), (20, 20, -5))[1] == "inside an exclusion circle"


def test_max_distance_and_altitude_from_home() -> None:
    limits = FenceLimits(max_hor_dist_m=30.0, max_ver_dist_m=40.0)
    assert check_breach(None, limits, (20, 20, -39))[0] is Breach.NONE
    assert check_breach(None, limits, (25, 20, -10)) == (Breach.BOUNDARY, "exceeding maximum distance to Home")
    assert check_breach(None, limits, (0, 0, -41))[0] is Breach.MAX_ALT
    assert check_breach(None, FenceLimits(), (1e4, 0, -1e3))[0] is Breach.NONE   # 0 = off


def test_inclusion_groups_any_group_all_of_its_fences() -> None:
    # group 0: the square AND a circle of 30 m at home; group 1: a circle of 20 m 200 m north
    fence = GeoFence((SQUARE_50,), (FenceCircle(True, *ll(0, 0), 30.0, 0), FenceCircle(True, *ll(200, 0), 20.0, 1)))
    local = fence.local(HOME)
    assert local.contains(0, 0)[0]
    assert not local.contains(40, 40)[0]          # in the square, outside the 30 m circle of group 0
    assert local.contains(205, 0)[0]              # in group 1
    assert not local.contains(120, 0)[0]


def test_no_inclusion_fence_leaves_only_exclusions() -> None:
    local = GeoFence((), (NO_FLY,)).local(HOME)
    assert local.contains(1000, 1000)[0] and not local.contains(20, 20)[0]


def test_predicted_breach_from_the_braking_distance() -> None:
    assert braking_distance_m(10.0, 5.0) == pytest.approx(10.0)
    # 5 m inside the north edge, flying north at 10 m/s, braking at 5 m/s^2: stops 5 m outside
    p = predicted_position((45.0, 0.0, -10.0), (10.0, 0.0, 0.0), 5.0, 3.0)
    assert p == pytest.approx((55.0, 0.0, -10.0))
    assert check_breach(LOCAL, FenceLimits(), p)[0] is Breach.BOUNDARY
    up = predicted_position((0.0, 0.0, -38.0), (0.0, 0.0, -3.0), 5.0, 3.0)
    assert up[2] == pytest.approx(-39.5)
    assert check_breach(None, FenceLimits(max_ver_dist_m=39.0), up)[0] is Breach.MAX_ALT


# ---- missions against the fence --------------------------------------------------------------
def waypoint(seq: int, north: float, east: float, alt: float = 10.0) -> MissionItem:
    lat, lon = ll(north, east)
    return MissionItem(seq=seq, frame=6, command=16, x=round(lat * 1e7), y=round(lon * 1e7), z=alt)


def test_mission_inside_the_fence_is_accepted() -> None:
    items = [waypoint(0, 0, 0), waypoint(1, 40, -40), waypoint(2, -40, -40)]
    assert mission_fence_violation(LOCAL, FenceLimits(), HOME, items) is None


def test_mission_item_outside_the_fence_is_named() -> None:
    items = [waypoint(0, 0, 0), waypoint(1, 40, 0), waypoint(2, 80, 0)]
    why = mission_fence_violation(LOCAL, FenceLimits(), HOME, items)
    assert why is not None and why.startswith("mission item 2 ")


def test_mission_leg_through_an_exclusion_zone_is_named() -> None:
    items = [waypoint(0, 0, 0), waypoint(1, 40, 40)]       # the diagonal crosses the circle at (20, 20)
    why = mission_fence_violation(LOCAL, FenceLimits(), HOME, items)
    assert why is not None and why.startswith("the leg to mission item 1 ")


def test_mission_above_the_altitude_limit_is_named() -> None:
    items = [waypoint(0, 0, 0, alt=10.0), waypoint(1, 10, 0, alt=60.0)]
    why = mission_fence_violation(None, FenceLimits(max_ver_dist_m=50.0), HOME, items)
    assert why is not None and "mission item 1" in why and "altitude" in why


# ---- rally points ----------------------------------------------------------------------------
RALLY = (RallyPoint(*ll(100, 0), 15.0, True), RallyPoint(*ll(0, -300), HOME.alt_m + 20, False))


def test_rally_round_trip() -> None:
    items = rally_to_items(RALLY)
    assert [(i.command, i.frame, i.mission_type) for i in items] == [(5100, 6, 2), (5100, 5, 2)]
    back = rally_from_items(items)
    assert [(p.alt_m, p.alt_is_relative) for p in back] == [(15.0, True), (HOME.alt_m + 20, False)]
    assert back[0].lat_deg == pytest.approx(RALLY[0].lat_deg, abs=1e-7)


def test_rally_list_refuses_other_commands_and_frames() -> None:
    items = list(rally_to_items(RALLY))
    with pytest.raises(MissionItemError, match="item 1:") as err:
        rally_from_items([items[0], replace(items[1], command=int(FenceCmd.CIRCLE_INCLUSION))])
    assert err.value.result is MissionResult.UNSUPPORTED
    with pytest.raises(MissionItemError, match="item 0:"):
        rally_from_items([replace(items[0], frame=2)])


@pytest.mark.parametrize(
    ("north", "east", "expect"),
    [(10.0, 0.0, "home"), (80.0, 0.0, "rally0"), (0.0, -250.0, "rally1"), (-100.0, 100.0, "home")],
)
def test_rtl_goes_to_the_nearest_of_home_and_rally(north: float, east: float, expect: str) -> None:
    lat, lon = ll(north, east)
    dest = rtl_destination(HOME, RALLY, lat, lon, rtl_type=0)
    target = {"home": HOME, "rally0": GeoPoint(RALLY[0].lat_deg, RALLY[0].lon_deg, HOME.alt_m + 15),
              "rally1": GeoPoint(RALLY[1].lat_deg, RALLY[1].lon_deg, HOME.alt_m + 20)}[expect]
    assert dest == target
    n, e, _ = ned_from_geodetic(HOME, dest.lat_deg, dest.lon_deg, dest.alt_m)
    assert (n, e) == pytest.approx({"home": (0, 0), "rally0": (100, 0), "rally1": (0, -300)}[expect], abs=1e-6)


def test_rtl_type_1_is_home_only() -> None:
    lat, lon = ll(90, 0)
    assert rtl_destination(HOME, RALLY, lat, lon, rtl_type=1) == HOME
