"""Mission items: validation with the MAV_MISSION_RESULT codes of MAVLINK_REQUIREMENTS.md §4, unit conversion."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from autopilot.mission.items import (
    GLOBAL_FRAMES,
    MavCmd,
    MavFrame,
    MissionItem,
    MissionItemError,
    MissionResult,
    deg_to_e7,
    e7_to_deg,
    validate_item,
)

LAT_E7 = 473977420
LON_E7 = 85455940


def wp(**kw: object) -> MissionItem:
    base: dict[str, object] = dict(
        seq=0, frame=MavFrame.GLOBAL_RELATIVE_ALT_INT, command=MavCmd.NAV_WAYPOINT, x=LAT_E7, y=LON_E7, z=10.0
    )
    base.update(kw)
    return MissionItem(**base)  # type: ignore[arg-type]


@pytest.mark.parametrize("frame", sorted(GLOBAL_FRAMES))
@pytest.mark.parametrize(
    "command", [MavCmd.NAV_WAYPOINT, MavCmd.NAV_TAKEOFF, MavCmd.NAV_LAND, MavCmd.NAV_LOITER_TIME]
)
def test_position_items_accepted_in_every_global_frame(command: int, frame: int) -> None:
    item = wp(command=command, frame=frame)
    assert validate_item(item) is item


@pytest.mark.parametrize("command", [MavCmd.NAV_RETURN_TO_LAUNCH, MavCmd.NAV_DELAY, MavCmd.DO_CHANGE_SPEED])
@pytest.mark.parametrize("frame", [MavFrame.MISSION, MavFrame.GLOBAL, MavFrame.GLOBAL_RELATIVE_ALT_INT])
def test_items_without_position_accept_mission_and_global_frames(command: int, frame: int) -> None:
    # x, y, z are unused: even NaN z and out-of-range x are not checked
    item = MissionItem(seq=3, frame=frame, command=command, param1=1.0, param2=5.0, param3=-1.0, x=0, y=0, z=math.nan)
    assert validate_item(item) is item


def test_nan_params_mean_default_and_are_legal() -> None:
    item = wp(param1=math.nan, param2=math.nan, param3=math.nan, param4=math.nan)
    assert validate_item(item) is item


@pytest.mark.parametrize(
    "item,result,field",
    [
        (wp(command=1000), MissionResult.UNSUPPORTED, "command"),  # DO_GIMBAL_MANAGER_PITCHYAW
        (wp(command=183), MissionResult.UNSUPPORTED, "command"),
        (wp(frame=MavFrame.LOCAL_NED), MissionResult.UNSUPPORTED_FRAME, "frame"),
        (wp(frame=MavFrame.MISSION), MissionResult.UNSUPPORTED_FRAME, "frame"),  # a waypoint needs a position
        (wp(frame=MavFrame.LOCAL_ENU), MissionResult.UNSUPPORTED_FRAME, "frame"),
        (wp(param1=math.inf), MissionResult.INVALID_PARAM1, "param1"),
        (wp(param2=-math.inf), MissionResult.INVALID_PARAM2, "param2"),
        (wp(param3=math.inf), MissionResult.INVALID_PARAM3, "param3"),
        (wp(param4=-math.inf), MissionResult.INVALID_PARAM4, "param4"),
        (wp(x=900000001), MissionResult.INVALID_PARAM5_X, "x"),
        (wp(x=-900000001), MissionResult.INVALID_PARAM5_X, "x"),
        (wp(y=1800000001), MissionResult.INVALID_PARAM6_Y, "y"),
        (wp(y=-1800000001), MissionResult.INVALID_PARAM6_Y, "y"),
        (wp(z=math.nan), MissionResult.INVALID_PARAM7, "z"),
        (wp(z=math.inf), MissionResult.INVALID_PARAM7, "z"),
        (wp(mission_type=1), MissionResult.ERROR, "mission_type"),
    ],
)
def test_invalid_items_give_the_specific_mission_result(item: MissionItem, result: int, field: str) -> None:
    with pytest.raises(MissionItemError) as info:
        validate_item(item)
    assert info.value.result == result
    assert info.value.field == field
    assert str(item.seq) in info.value.message


def test_coordinate_limits_are_inclusive() -> None:
    validate_item(wp(x=900000000, y=-1800000000))
    validate_item(wp(x=-900000000, y=1800000000))


def test_takeoff_and_land_at_zero_zero_mean_here() -> None:
    assert validate_item(wp(command=MavCmd.NAV_TAKEOFF, x=0, y=0)).position_is_here
    assert wp(command=MavCmd.NAV_LAND, x=0, y=0).position_is_here
    assert not wp(command=MavCmd.NAV_WAYPOINT, x=0, y=0).position_is_here
    assert not wp(command=MavCmd.NAV_LAND).position_is_here


def test_interpretation_helpers() -> None:
    item = wp(frame=MavFrame.GLOBAL_RELATIVE_ALT, z=12.5)
    assert item.lat_deg == 47.397742 and item.lon_deg == 8.545594
    assert item.alt_m == 12.5 and item.alt_is_relative and item.is_global and item.has_position
    assert not wp(frame=MavFrame.GLOBAL_INT).alt_is_relative
    assert not MissionItem(seq=0, frame=MavFrame.MISSION, command=MavCmd.DO_CHANGE_SPEED).is_global


@pytest.mark.parametrize("deg", [47.397742, -122.0840575, 0.0, 90.0, -180.0, 8.5455941, 1e-7])
def test_degree_conversion_round_trips_seven_decimals(deg: float) -> None:
    assert e7_to_deg(deg_to_e7(deg)) == deg


def test_degree_conversion_rejects_non_finite() -> None:
    with pytest.raises(ValueError, match="not finite"):
        deg_to_e7(math.nan)


def legacy(**kw: object) -> SimpleNamespace:
    base: dict[str, object] = dict(
        seq=1, frame=MavFrame.GLOBAL_RELATIVE_ALT, command=MavCmd.NAV_WAYPOINT, current=0, autocontinue=1,
        param1=0.0, param2=2.0, param3=0.0, param4=math.nan, x=47.397742, y=8.545594, z=5.0, mission_type=0,
    )
    base.update(kw)
    return SimpleNamespace(**base)


def test_legacy_float_item_converted_to_degE7_and_back() -> None:
    item = MissionItem.from_float_message(legacy())
    assert (item.x, item.y, item.z, item.param2) == (LAT_E7, LON_E7, 5.0, 2.0)
    assert math.isnan(item.param4)
    fields = item.float_fields()
    assert fields["x"] == 47.397742 and fields["y"] == 8.545594
    assert item.int_fields()["x"] == LAT_E7


def test_legacy_float_item_in_mission_frame_keeps_raw_values() -> None:
    item = MissionItem.from_float_message(
        legacy(frame=MavFrame.MISSION, command=MavCmd.DO_CHANGE_SPEED, x=3.0, y=math.nan, z=0.0)
    )
    assert (item.x, item.y) == (3, 0)  # non-finite unused x/y stored as 0
    assert item.float_fields()["x"] == 3.0


@pytest.mark.parametrize(
    "kw,result",
    [
        (dict(x=math.nan), MissionResult.INVALID_PARAM5_X),
        (dict(x=math.inf), MissionResult.INVALID_PARAM5_X),
        (dict(y=math.nan), MissionResult.INVALID_PARAM6_Y),
        (dict(x=1e30), MissionResult.INVALID_PARAM5_X),
    ],
)
def test_legacy_float_item_with_bad_position_is_refused(kw: dict[str, float], result: int) -> None:
    with pytest.raises(MissionItemError) as info:
        MissionItem.from_float_message(legacy(**kw))
    assert info.value.result == result


def test_int_message_fields_copied_exactly() -> None:
    msg = SimpleNamespace(**{**wp(param4=math.nan, current=1).int_fields()})
    item = MissionItem.from_int_message(msg)
    assert item.int_fields().keys() == wp().int_fields().keys()
    assert item.x == LAT_E7 and item.current == 1 and math.isnan(item.param4)
