"""Mission files: QGC WPL 110 and QGroundControl .plan read, write, round-trip; bad files refused by line and field."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from groundstation.missionfile import (
    HomePosition,
    Mission,
    MissionFileError,
    MissionItem,
    format_number,
    format_plan,
    format_wpl,
    from_int_xy,
    mission_format,
    parse_mission,
    parse_plan,
    parse_wpl,
    same_items,
    to_int_xy,
)

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "missions"
HOME = HomePosition(47.397742, 8.545594, 488.0)

GOOD_WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1
1\t0\t3\t22\t0\t0\t0\tnan\t47.397742\t8.545594\t5\t1
2\t0\t3\t16\t0\t1.5\t0\tnan\t47.3979219\t8.545594\t5\t1
3\t0\t2\t178\t1\t3\t-1\t0\t0\t0\t0\t1
4\t0\t2\t20\t0\t0\t0\t0\t0\t0\t0\t1
"""


def wpl_with_line(line: str) -> str:
    """GOOD_WPL with a fifth item line (file line 7) appended."""
    return GOOD_WPL + line + "\n"


def test_wpl_line_zero_is_home_not_an_item() -> None:
    m = parse_wpl(GOOD_WPL)
    assert m.home == HOME
    assert [i.command for i in m.items] == [22, 16, 178, 20]
    assert m.locations == ("line 3", "line 4", "line 5", "line 6")


def test_wpl_fields_are_read_as_the_file_states_them() -> None:
    takeoff, waypoint, speed, rtl = parse_wpl(GOOD_WPL).items
    assert takeoff.frame == 3 and takeoff.z == 5.0 and math.isnan(takeoff.param4)
    assert waypoint.param2 == 1.5 and waypoint.x == pytest.approx(47.3979219) and waypoint.autocontinue
    assert (speed.frame, speed.param1, speed.param2, speed.param3) == (2, 1.0, 3.0, -1.0)
    assert rtl.command == 20 and not rtl.is_global


def test_wpl_round_trip_is_exact() -> None:
    m = parse_wpl(GOOD_WPL)
    again = parse_wpl(format_wpl(m))
    assert again.home == m.home
    assert same_items(m.items, again.items) == []


def test_plan_round_trip_is_exact() -> None:
    m = parse_wpl(GOOD_WPL)
    text = format_plan(m)
    doc = json.loads(text)
    assert doc["fileType"] == "Plan" and doc["mission"]["plannedHomePosition"] == [47.397742, 8.545594, 488.0]
    assert doc["mission"]["items"][0]["params"][3] is None  # NaN is null in a .plan
    again = parse_plan(text)
    assert again.home == m.home
    assert same_items(m.items, again.items) == []


def test_wpl_and_plan_carry_the_same_mission() -> None:
    m = parse_wpl(GOOD_WPL)
    assert same_items(parse_plan(format_plan(m)).items, parse_wpl(format_wpl(m)).items) == []


@pytest.mark.parametrize("name", ["square.waypoints", "square.plan", "survey.plan", "figure8.waypoints"])
def test_examples_are_valid_micro_quad_missions_around_px4_home(name: str) -> None:
    path = EXAMPLES / name
    m = parse_mission(path.read_text(), mission_format(path), str(path))
    assert m.home is not None and m.home.lat_deg == pytest.approx(47.397742) and m.home.alt_amsl_m == 488.0
    positional = [i for i in m.items if i.is_global and i.has_location]
    assert positional, "a mission needs positions"
    for item in positional:
        assert item.frame in (3, 6), "altitudes relative to home"
        assert 2.0 <= item.z <= 10.0
        north_m = (item.x - m.home.lat_deg) * 111_200.0
        east_m = (item.y - m.home.lon_deg) * 75_300.0
        assert math.hypot(north_m, east_m) < 60.0, "tens of metres around home"
    assert m.items[-1].command == 20, "ends with RETURN_TO_LAUNCH"


def test_figure_eight_is_long() -> None:
    assert len(parse_wpl((EXAMPLES / "figure8.waypoints").read_text()).items) >= 50


# --------------------------------------------------------------------------- refused files


def refused(text: str, fmt: str = "wpl") -> MissionFileError:
    with pytest.raises(MissionFileError) as info:
        parse_mission(text, fmt, source="bad")
    return info.value


def test_wrong_header_is_refused_on_line_one() -> None:
    err = refused(GOOD_WPL.replace("QGC WPL 110", "QGC WPL 120"))
    assert (err.location, err.field) == ("line 1", "header")
    assert "QGC WPL 110" in str(err)


def test_empty_file_is_refused() -> None:
    assert refused("").field == "header"


def test_missing_column_names_the_line_and_the_missing_column() -> None:
    err = refused(wpl_with_line("5\t0\t3\t16\t0\t0\t0\t0\t47.3979\t8.5456\t5"))
    assert err.location == "line 7" and err.field == "autocontinue"
    assert "11 columns" in str(err)


def test_extra_column_is_refused() -> None:
    err = refused(wpl_with_line("5\t0\t3\t16\t0\t0\t0\t0\t47.3979\t8.5456\t5\t1\t9"))
    assert (err.location, err.field) == ("line 7", "columns")


def test_latitude_of_123_is_refused() -> None:
    err = refused(wpl_with_line("5\t0\t3\t16\t0\t0\t0\t0\t123\t8.5456\t5\t1"))
    assert err.location == "line 7" and err.field.startswith("latitude")
    assert "123" in str(err) and "-90..90" in str(err)


def test_longitude_out_of_range_is_refused() -> None:
    err = refused(wpl_with_line("5\t0\t3\t16\t0\t0\t0\t0\t47.3\t-181\t5\t1"))
    assert err.field.startswith("longitude")


def test_unknown_command_is_refused() -> None:
    err = refused(wpl_with_line("5\t0\t3\t12345\t0\t0\t0\t0\t47.3979\t8.5456\t5\t1"))
    assert err.location == "line 7" and err.field.startswith("command")
    assert "12345" in str(err)


def test_unknown_frame_is_refused() -> None:
    err = refused(wpl_with_line("5\t0\t99\t16\t0\t0\t0\t0\t47.3979\t8.5456\t5\t1"))
    assert err.field.startswith("frame")


def test_not_a_number_is_refused_with_its_column() -> None:
    err = refused(wpl_with_line("5\t0\t3\t16\tfast\t0\t0\t0\t47.3979\t8.5456\t5\t1"))
    assert err.field == "param1 (column 5)" and "'fast'" in str(err)


def test_index_out_of_order_is_refused() -> None:
    err = refused(wpl_with_line("7\t0\t3\t16\t0\t0\t0\t0\t47.3979\t8.5456\t5\t1"))
    assert err.field.startswith("index") and "expected 5" in str(err)


def test_non_finite_altitude_and_infinite_param_are_refused() -> None:
    assert refused(wpl_with_line("5\t0\t3\t16\t0\t0\t0\t0\t47.3979\t8.5456\tnan\t1")).field.startswith("altitude")
    assert refused(wpl_with_line("5\t0\t3\t16\tinf\t0\t0\t0\t47.3979\t8.5456\t5\t1")).field.startswith("param1")


def test_bad_flags_are_refused() -> None:
    assert refused(wpl_with_line("5\t2\t3\t16\t0\t0\t0\t0\t47.3979\t8.5456\t5\t1")).field.startswith("current")
    assert refused(wpl_with_line("5\t0\t3\t16\t0\t0\t0\t0\t47.3979\t8.5456\t5\t7")).field.startswith("autocontinue")


def test_non_integer_param5_in_mission_frame_is_refused() -> None:
    err = refused(wpl_with_line("5\t0\t2\t178\t1\t3\t-1\t0\t0.5\t0\t0\t1"))
    assert err.field.startswith("x/param5")


def test_the_message_names_the_source_file() -> None:
    assert str(refused(GOOD_WPL.replace("QGC WPL 110", "hello"))).startswith("bad: line 1, field header")


def plan_text(**mission_changes: object) -> str:
    doc = json.loads(format_plan(parse_wpl(GOOD_WPL)))
    doc["mission"].update(mission_changes)
    return json.dumps(doc)


def test_plan_complex_item_is_refused_with_a_clear_message() -> None:
    doc = json.loads(plan_text())
    doc["mission"]["items"].insert(1, {"type": "ComplexItem", "complexItemType": "survey"})
    err = refused(json.dumps(doc), "plan")
    assert (err.location, err.field) == ("mission.items[1]", "type")
    assert "ComplexItem" in str(err) and "survey" in str(err)


def test_plan_latitude_of_123_is_refused_with_the_item_and_param() -> None:
    doc = json.loads(plan_text())
    doc["mission"]["items"][1]["params"][4] = 123
    err = refused(json.dumps(doc), "plan")
    assert err.location == "mission.items[1]" and "params[4]" in err.field and "latitude" in err.field


def test_plan_unknown_command_and_short_params_are_refused() -> None:
    doc = json.loads(plan_text())
    doc["mission"]["items"][0]["command"] = 54321
    assert refused(json.dumps(doc), "plan").field == "command"
    doc = json.loads(plan_text())
    doc["mission"]["items"][2]["params"] = [1, 2, 3]
    err = refused(json.dumps(doc), "plan")
    assert (err.location, err.field) == ("mission.items[2]", "params")


def test_plan_wrong_file_type_and_bad_json_are_refused() -> None:
    doc = json.loads(plan_text())
    doc["fileType"] = "Mission"
    assert refused(json.dumps(doc), "plan").field == "fileType"
    err = refused("{\n  \"fileType\": \n", "plan")
    assert err.location.startswith("line ") and err.field == "json"


def plan_with_fence_and_rally() -> dict[str, Any]:
    doc = json.loads(plan_text())
    doc["geoFence"] = {
        "version": 2,
        "polygons": [{"inclusion": True, "version": 1,
                      "polygon": [[47.3982, 8.5449], [47.3982, 8.5463], [47.3973, 8.5463], [47.3973, 8.5449]]}],
        "circles": [{"inclusion": False, "version": 1, "circle": {"center": [47.3978, 8.5456], "radius": 12.5}}],
        "breachReturn": [47.3977, 8.5455, 15.0],
    }
    doc["rallyPoints"] = {"version": 2, "points": [[47.3985, 8.5456, 20.0], [47.3970, 8.5440, 25.0]]}
    return doc


def test_plan_geofence_and_rally_points_become_fence_and_rally_items() -> None:
    mission = parse_plan(json.dumps(plan_with_fence_and_rally()))
    assert mission.fence is not None and mission.rally is not None
    assert [(i.command, i.frame, i.param1) for i in mission.fence] == [(5001, 0, 4.0)] * 4 + [(5004, 0, 12.5),
                                                                                            (5000, 3, 0.0)]
    assert (mission.fence[1].x, mission.fence[1].y) == (47.3982, 8.5463)
    assert [(i.command, i.frame, i.x, i.y, i.z) for i in mission.rally] == [(5100, 3, 47.3985, 8.5456, 20.0),
                                                                           (5100, 3, 47.3970, 8.5440, 25.0)]


def test_plan_without_sections_leaves_the_lists_alone_and_empty_sections_clear() -> None:
    doc = json.loads(plan_text())
    doc.pop("geoFence", None)
    doc.pop("rallyPoints", None)
    mission = parse_plan(json.dumps(doc))
    assert mission.fence is None and mission.rally is None
    doc["geoFence"] = {"version": 2, "polygons": [], "circles": []}
    doc["rallyPoints"] = {"version": 2, "points": []}
    mission = parse_plan(json.dumps(doc))
    assert mission.fence == () and mission.rally == ()


def test_plan_fence_and_rally_round_trip_through_the_writer() -> None:
    mission = parse_plan(json.dumps(plan_with_fence_and_rally()))
    again = parse_plan(format_plan(mission))
    assert again.fence == mission.fence and again.rally == mission.rally


@pytest.mark.parametrize(
    ("mutate", "where"),
    [
        (lambda d: d["geoFence"]["polygons"][0].update(polygon=[[47.0, 8.0], [47.1, 8.0]]), "geoFence.polygons[0]"),
        (lambda d: d["geoFence"]["polygons"][0]["polygon"][2].__setitem__(0, 95.0), "geoFence.polygons[0]"),
        (lambda d: d["geoFence"]["circles"][0]["circle"].update(radius=0), "geoFence.circles[0]"),
        (lambda d: d["rallyPoints"]["points"][1].pop(), "rallyPoints.points[1]"),
    ],
)
def test_plan_bad_fence_or_rally_is_refused_naming_it(mutate: Callable[[dict[str, Any]], None], where: str) -> None:
    doc = plan_with_fence_and_rally()
    mutate(doc)
    with pytest.raises(MissionFileError, match=re.escape(where)):
        parse_plan(json.dumps(doc))


# --------------------------------------------------------------------------- wire conversions and helpers


def test_int_xy_scaling_per_frame() -> None:
    g = MissionItem(command=16, frame=6, x=47.3979219, y=8.545594, z=5.0)
    assert to_int_xy(g) == (473979219, 85455940)
    assert from_int_xy(6, 473979219, 85455940) == pytest.approx((47.3979219, 8.545594), abs=1e-12)
    local = MissionItem(command=16, frame=1, x=1.25, y=-2.5, z=-3.0)
    assert to_int_xy(local) == (12500, -25000)
    mission_frame = MissionItem(command=178, frame=2, x=3.0, y=0.0, z=0.0)
    assert to_int_xy(mission_frame) == (3, 0)


def test_format_number_is_the_shortest_float32_text() -> None:
    import struct

    as_f32 = struct.unpack("<f", struct.pack("<f", 0.1))[0]
    assert format_number(as_f32) == "0.1"
    assert format_number(5.0) == "5"
    assert format_number(float("nan")) == "nan"


def test_same_items_reports_differences() -> None:
    a = parse_wpl(GOOD_WPL).items
    changed = list(a)
    changed[1] = MissionItem(**{**a[1].__dict__, "frame": 6})
    assert same_items(a, changed) == ["seq 1: frame 3 vs 6"]
    assert same_items(a, a[:2]) == ["4 items vs 2"]


def test_mission_format_from_extension() -> None:
    assert mission_format("a.waypoints") == "wpl" and mission_format("b.TXT") == "wpl"
    assert mission_format("c.plan") == "plan"
    with pytest.raises(ValueError, match="unknown mission file type '.kml'"):
        mission_format("d.kml")


def test_empty_mission_writes_only_home() -> None:
    text = format_wpl(Mission(items=(), home=HOME))
    assert text.splitlines()[0] == "QGC WPL 110" and len(text.splitlines()) == 2
    assert parse_wpl(text).items == ()
