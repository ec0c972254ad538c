"""QGC WPL 110 files into mission items: every line kept, coordinates to degE7, errors name line and field."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from autopilot.mission.items import MavCmd, MavFrame
from autopilot.mission.plan_file import PlanFileError, load_plan, parse_plan

WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.000000\t1
1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t3.000000\t1
2\t0\t3\t16\t2.5\t0.5\t0\t90\t47.3978\t8.5457\t5\t1

3\t0\t2\t178\t1\t4.0\t-1\t0\t0\t0\t0\t1
4\t0\t3\t21\t0\t0\t0\tnan\t0\t0\t0\t1
"""


def test_every_line_becomes_an_item_with_its_fields() -> None:
    items = parse_plan(WPL, "m.txt")
    assert [i.seq for i in items] == [0, 1, 2, 3, 4]
    home = items[0]
    assert (home.frame, home.command, home.current) == (MavFrame.GLOBAL, MavCmd.NAV_WAYPOINT, 1)
    assert (home.x, home.y, home.z) == (473977420, 85455940, 488.0)  # degE7, AMSL kept as written
    takeoff = items[1]
    assert takeoff.command == MavCmd.NAV_TAKEOFF and takeoff.position_is_here and takeoff.z == 3.0
    wp = items[2]
    assert (wp.param1, wp.param2, wp.param4) == (2.5, 0.5, 90.0)
    assert (wp.x, wp.y) == (473978000, 85457000) and wp.alt_is_relative
    speed = items[3]
    assert speed.frame == MavFrame.MISSION and speed.param2 == 4.0 and (speed.x, speed.y) == (0, 0)
    assert math.isnan(items[4].param4)


@pytest.mark.parametrize(("text", "line", "field"), [
    ("", 1, "header"),
    ("QGC WPL 100\n", 1, "header"),
    ("QGC WPL 110\n1\t0\t3\t16\t0\t0\t0\t0\t47\t8\t5\t1\n", 2, "index"),
    ("QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t47\t8\t5\t1\n", 2, "fields"),
    ("QGC WPL 110\n0\t0\t3\t16\tx\t0\t0\t0\t47\t8\t5\t1\n", 2, "param1"),
    ("QGC WPL 110\n0\t0\t3.5\t16\t0\t0\t0\t0\t47\t8\t5\t1\n", 2, "frame"),
    ("QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\t47\t8\t5\t1\n1\t0\t3\t16\t0\t0\t0\t0\t95\t8\t5\t1\n", 3, "x"),
    ("QGC WPL 110\n0\t0\t3\t16\t0\t0\t0\t0\t47\t8\tnan\t1\n", 2, "z"),
    ("QGC WPL 110\n0\t0\t3\t206\t0\t0\t0\t0\t47\t8\t5\t1\n", 2, "command"),
])
def test_errors_name_the_line_and_field(text: str, line: int, field: str) -> None:
    with pytest.raises(PlanFileError) as info:
        parse_plan(text, "bad.txt")
    assert info.value.line == line and info.value.field == field
    assert str(info.value).startswith(f"bad.txt:{line}: {field}:")


def test_unsupported_frame_is_refused_like_an_upload() -> None:
    with pytest.raises(PlanFileError, match="frame") as info:
        parse_plan("QGC WPL 110\n0\t0\t1\t16\t0\t0\t0\t0\t1\t2\t5\t1\n")
    assert info.value.field == "frame" and "not supported for command 16" in str(info.value)


def test_load_from_a_file(tmp_path: Path) -> None:
    path = tmp_path / "mission.waypoints"
    path.write_text(WPL, encoding="utf-8")
    assert len(load_plan(path)) == 5
    with pytest.raises(PlanFileError, match="cannot read"):
        load_plan(tmp_path / "missing.txt")
