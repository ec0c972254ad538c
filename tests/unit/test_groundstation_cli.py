"""The CLI's argument parsing (pinned interface) and the input errors it refuses before any connection (exit 2)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from groundstation.__main__ import EXIT_USAGE, build_parser, main
from groundstation.client import default_url


def parse(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(list(argv))


def test_defaults_and_global_options() -> None:
    a = parse("status")
    assert a.connect is None and a.instance == 0 and a.json is False and a.link_timeout_s == 5.0
    a = parse("--connect", "udpin:0.0.0.0:14550", "--instance", "2", "--json", "--timeout", "3", "status")
    assert (a.connect, a.instance, a.json, a.link_timeout_s) == ("udpin:0.0.0.0:14550", 2, True, 3.0)


def test_json_after_the_command_is_accepted_and_not_clobbered() -> None:
    assert parse("status", "--json").json is True
    assert parse("--json", "status").json is True
    assert parse("param", "list", "--json").json is True


def test_instance_selects_the_server_port() -> None:
    assert default_url(0) == "udpout:127.0.0.1:5760" and default_url(3) == "udpout:127.0.0.1:5790"


def test_command_arguments() -> None:
    assert parse("mission", "upload", "a.plan").file == "a.plan"
    assert parse("takeoff").alt_m is None and parse("takeoff", "4.5").alt_m == 4.5
    g = parse("goto", "47.3", "8.5", "495", "--relative")
    assert (g.lat, g.lon, g.alt, g.relative) == (47.3, 8.5, 495.0, True)
    w = parse("wait", "landed", "--timeout", "30")
    assert (w.condition, w.wait_timeout_s, w.link_timeout_s) == ("landed", 30.0, 5.0)
    p = parse("param", "set", "NOM_MASS", "0.2")
    assert (p.param_command, p.name, p.value) == ("set", "NOM_MASS", 0.2)
    assert parse("disarm", "--force").force is True
    launch = parse("launch", "--instances", "3", "--speed", "max", "--gcs-port", "6000")
    assert (launch.instances, launch.speed, launch.gcs_port) == (3, "max", 6000)


@pytest.mark.parametrize("argv", [
    ["fly"], ["wait", "soon"], ["takeoff", "-3"], ["takeoff", "nan"], ["goto", "47", "8"], ["--instance", "x", "arm"],
    ["param", "set", "A"], ["wait", "landed", "--timeout", "0"], ["launch", "--speed", "fast"], [],
])
def test_usage_errors_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == EXIT_USAGE


def test_bad_mission_file_exits_2_before_connecting(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n"
                   "1\t0\t3\t16\t0\t0\t0\t0\t123\t8.54\t5\t1\n")
    # an unreachable URL: a connection attempt would fail differently (exit 1)
    assert main(["--connect", "udpout:127.0.0.1:9", "--timeout", "0.1", "mission", "upload", str(bad)]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert "line 3" in err and "latitude" in err and "refused before sending anything" in err


def test_missing_file_and_unknown_extension_exit_2(tmp_path: Path) -> None:
    assert main(["mission", "upload", str(tmp_path / "none.waypoints")]) == EXIT_USAGE
    (tmp_path / "m.kml").write_text("x")
    assert main(["mission", "upload", str(tmp_path / "m.kml")]) == EXIT_USAGE
    assert main(["mission", "download", str(tmp_path / "m.kml")]) == EXIT_USAGE


def test_goto_out_of_range_exits_2() -> None:
    assert main(["goto", "123", "8.5", "495"]) == EXIT_USAGE


def test_mission_check_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    root = Path(__file__).resolve().parents[2]
    assert main(["--json", "mission", "check", str(root / "examples/missions/survey.plan")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["items"] == 17 and data["home"]["alt_amsl_m"] == 488.0


def test_bad_param_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "p.params"
    f.write_text("NOM_MASS heavy\n")
    assert main(["param", "load", str(f)]) == EXIT_USAGE
    assert "line 1" in capsys.readouterr().err
