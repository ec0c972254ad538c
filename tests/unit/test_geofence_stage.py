"""The geofence stage: breach per period, FENCE_STATUS counting, prediction, enable, arming and mission checks."""

from __future__ import annotations

from autopilot.flight.geofence import GeofenceConfig, GeofenceStage
from autopilot.mission.fence import Breach, FenceLimits, FencePolygon, GeoFence, RallyPoint
from autopilot.mission.items import MissionItem
from autopilot.model.frames import DEFAULT_HOME, geodetic_from_ned

HOME = DEFAULT_HOME


def ll(north_m: float, east_m: float) -> tuple[float, float]:
    lat, lon, _ = geodetic_from_ned(HOME, (north_m, east_m, 0.0))
    return (lat, lon)


SQUARE = GeoFence((FencePolygon(True, (ll(50, -50), ll(50, 50), ll(-50, 50), ll(-50, -50))),))


def stage(**cfg: object) -> GeofenceStage:
    s = GeofenceStage(GeofenceConfig(**cfg))  # type: ignore[arg-type]
    s.set_fence(SQUARE)
    return s


def test_breach_is_counted_once_per_crossing_with_its_time() -> None:
    s = stage(predict=False)
    assert s.update(1.0, HOME, (40.0, 0.0, -10.0), (2.0, 0.0, 0.0)).act_on is Breach.NONE
    check = s.update(1.004, HOME, (50.1, 0.0, -10.0), (2.0, 0.0, 0.0))
    assert check.actual is Breach.BOUNDARY and check.text == "outside the inclusion fence"
    s.update(1.008, HOME, (50.2, 0.0, -10.0), (2.0, 0.0, 0.0))
    st = s.status()
    assert (st.breach_status, st.breach_count, st.breach_type, st.breach_time_ms) == (1, 1, Breach.BOUNDARY, 1004)
    s.update(2.0, HOME, (0.0, 0.0, -10.0), (0.0, 0.0, 0.0))
    s.update(3.0, HOME, (60.0, 0.0, -10.0), (0.0, 0.0, 0.0))
    assert s.status().breach_count == 2 and s.status().breach_time_ms == 3000


def test_predicted_breach_is_acted_on_but_not_reported() -> None:
    s = stage(predict=True, decel_hor_m_s2=2.0)
    check = s.update(1.0, HOME, (47.0, 0.0, -10.0), (4.0, 0.0, 0.0))   # stops 4 m further: 51 m
    assert check.act_on is Breach.BOUNDARY and check.actual is Breach.NONE and "predicted" in check.text
    assert s.status().breach_status == 0 and s.status().breach_count == 0


def test_altitude_limit_and_disable() -> None:
    s = stage(predict=False, limits=FenceLimits(max_ver_dist_m=30.0))
    assert s.update(1.0, HOME, (0.0, 0.0, -31.0), (0.0, 0.0, 0.0)).actual is Breach.MAX_ALT
    s.enable(False)
    assert s.update(2.0, HOME, (0.0, 0.0, -31.0), (0.0, 0.0, 0.0)).act_on is Breach.NONE
    st = s.status()
    assert not st.enabled and st.present and st.breach_status == 0


def test_arming_and_mission_refusals() -> None:
    s = stage()
    assert s.arming_refusal(HOME, (0.0, 0.0, 0.0)) is None
    assert s.arming_refusal(HOME, (70.0, 0.0, 0.0)) == "outside the geofence: outside the inclusion fence"
    lat, lon = ll(90.0, 0.0)
    items = [MissionItem(seq=0, frame=6, command=22, x=0, y=0, z=10.0),
             MissionItem(seq=1, frame=6, command=16, x=round(lat * 1e7), y=round(lon * 1e7), z=10.0)]
    why = s.mission_refusal(HOME, items)
    assert why is not None and "mission item 1" in why
    s.enable(False)
    assert s.mission_refusal(HOME, items) is None and s.arming_refusal(HOME, (70.0, 0.0, 0.0)) is None


def test_no_fence_no_limits_is_absent() -> None:
    s = GeofenceStage()
    assert not s.status().present
    assert s.update(1.0, HOME, (1e4, 0.0, -1e3), (0.0, 0.0, 0.0)).act_on is Breach.NONE


def test_rtl_target_uses_rally_points() -> None:
    s = stage()
    s.set_rally([RallyPoint(*ll(100.0, 0.0), 10.0, True)])
    lat, lon = ll(90.0, 0.0)
    target = s.rtl_target(HOME, lat, lon)
    assert target.alt_m == HOME.alt_m + 10.0 and target != HOME
