"""Every CLI command against the real stack (``python -m sitl`` + ``python -m autopilot`` on free loopback ports).

The CLI runs as a subprocess, as outside scripts drive it. Missions in both file formats round-trip through the
vehicle (upload, download, compare as MAVLink carries them); parameters are read, set, refused, saved and
loaded; three flights exercise arm, takeoff, goto, hold, mode, rtl, land, mission start, the wait conditions and
disarm.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from groundstation.launcher import LaunchConfig, Stack, free_port_base
from groundstation.missionfile import mission_format, parse_mission, same_items

pytestmark = pytest.mark.system
ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples" / "missions"
SPEED = "10"


def start_stack(log_dir: Path) -> Stack:
    config = LaunchConfig(speed=SPEED, sim_port_base=free_port_base(), gcs_port_base=free_port_base(),
                          default_outs=False, log_dir=log_dir, ready_timeout_s=60.0)
    stack = Stack(config)
    stack.start()
    try:
        stack.wait_ready()
    except Exception:
        stack.stop()
        raise
    return stack


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    s = start_stack(tmp_path_factory.mktemp("gs_stack"))
    yield s
    s.stop()


Gcs = Callable[..., subprocess.CompletedProcess[str]]


def gcs_for(stack: Stack) -> Gcs:
    url = stack.config.ports(0).gcs_url

    def run(*argv: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "groundstation", "--connect", url, *argv], capture_output=True,
                              text=True, timeout=timeout, cwd=ROOT)
    return run


@pytest.fixture(scope="module")
def gcs(stack: Stack) -> Gcs:
    return gcs_for(stack)


def ok(result: subprocess.CompletedProcess[str]) -> subprocess.CompletedProcess[str]:
    assert result.returncode == 0, f"exit {result.returncode}\nstdout: {result.stdout}\nstderr: {result.stderr}"
    return result


def status(gcs: Gcs) -> dict[str, Any]:
    return json.loads(ok(gcs("status", "--json")).stdout)


def read(path: Path) -> Any:
    return parse_mission(path.read_text(), mission_format(path), str(path))


# ------------------------------------------------------------------------------------------- on the ground


def test_status_reports_the_vehicle_on_the_ground(gcs: Gcs) -> None:
    s = status(gcs)
    assert s["system_id"] == 1 and s["autopilot"] == "PX4" and s["vehicle_type"] == "QUADROTOR"  # default personality
    assert s["mode"] == "READY" and s["armed"] is False and s["landed_state"] == "ON_GROUND"
    assert s["position"]["lat_deg"] == pytest.approx(47.397742, abs=1e-5)
    assert s["position"]["alt_rel_m"] == pytest.approx(0.0, abs=0.5)
    assert s["gps"]["fix"] == "3D" and s["battery"]["voltage_v"] > 0
    assert s["home"]["alt_amsl_m"] == pytest.approx(488.0, abs=0.5)
    human = ok(gcs("status")).stdout
    assert "READY" in human and "ON_GROUND" in human


@pytest.mark.parametrize("name,download_as", [("square.waypoints", "wpl.waypoints"), ("square.waypoints", "p.plan"),
                                              ("survey.plan", "s.plan"), ("survey.plan", "s.txt"),
                                              ("figure8.waypoints", "f8.waypoints")])
def test_missions_round_trip_through_the_vehicle(gcs: Gcs, tmp_path: Path, name: str, download_as: str) -> None:
    source = EXAMPLES / name
    up = ok(gcs("--json", "mission", "upload", str(source)))
    assert json.loads(up.stdout)["items"] == len(read(source).items)
    target = tmp_path / download_as
    ok(gcs("mission", "download", str(target)))
    original, back = read(source), read(target)
    assert same_items(original.items, back.items) == []
    assert back.home is not None and original.home is not None
    assert back.home.lat_deg == pytest.approx(original.home.lat_deg, abs=1e-7)
    assert back.home.alt_amsl_m == pytest.approx(original.home.alt_amsl_m, abs=0.01)


def test_a_refused_item_keeps_the_old_mission(gcs: Gcs, tmp_path: Path) -> None:
    ok(gcs("mission", "upload", str(EXAMPLES / "square.waypoints")))
    servo = tmp_path / "servo.waypoints"  # DO_SET_SERVO (183): valid MAVLink, not something this vehicle flies
    servo.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488\t1\n"
                     "1\t0\t3\t22\t0\t0\t0\t0\t47.397742\t8.545594\t5\t1\n"
                     "2\t0\t2\t183\t5\t1500\t0\t0\t0\t0\t0\t1\n")
    r = gcs("mission", "upload", str(servo))
    assert r.returncode == 1
    assert "MAV_MISSION_UNSUPPORTED" in r.stderr and "line 4" in r.stderr
    ok(gcs("mission", "download", str(tmp_path / "after.waypoints")))
    assert same_items(read(tmp_path / "after.waypoints").items, read(EXAMPLES / "square.waypoints").items) == []


def test_mission_clear(gcs: Gcs, tmp_path: Path) -> None:
    ok(gcs("mission", "upload", str(EXAMPLES / "square.waypoints")))
    ok(gcs("mission", "clear"))
    ok(gcs("mission", "download", str(tmp_path / "empty.plan")))
    assert read(tmp_path / "empty.plan").items == ()


def test_params_get_set_refuse_save_load(gcs: Gcs, tmp_path: Path) -> None:
    got = json.loads(ok(gcs("--json", "param", "get", "MPC_XY_CRUISE")).stdout)
    assert got["name"] == "MPC_XY_CRUISE" and got["param_type"] == 9
    ok(gcs("param", "set", "MPC_XY_CRUISE", "2.5"))
    assert json.loads(ok(gcs("--json", "param", "get", "MPC_XY_CRUISE")).stdout)["value"] == pytest.approx(2.5)
    refused = gcs("param", "set", "MPC_XY_CRUISE", "1000")  # outside the parameter's range: the vehicle keeps 2.5
    assert refused.returncode == 1 and "kept 2.5" in refused.stderr
    unknown = gcs("param", "get", "NO_SUCH_PARAM")
    assert unknown.returncode == 1 and "no such parameter" in unknown.stderr
    listed = json.loads(ok(gcs("--json", "param", "list")).stdout)
    names = {p["name"] for p in listed}
    assert "MPC_XY_CRUISE" in names and len(listed) == len(names) > 20
    saved = tmp_path / "all.params"
    ok(gcs("param", "save", str(saved)))
    assert "\tMPC_XY_CRUISE\t2.5\t9" in saved.read_text()
    (tmp_path / "one.params").write_text("MPC_XY_CRUISE 2.0\n")
    out = ok(gcs("param", "load", str(tmp_path / "one.params"))).stdout
    assert "1 parameters set" in out
    assert json.loads(ok(gcs("--json", "param", "get", "MPC_XY_CRUISE")).stdout)["value"] == pytest.approx(2.0)
    (tmp_path / "bad.params").write_text("NO_SUCH_PARAM 1\n")
    assert gcs("param", "load", str(tmp_path / "bad.params")).returncode == 2


def test_watch_draws_the_live_view(gcs: Gcs) -> None:
    r = ok(gcs("watch", "--duration", "1.5"))
    assert "mode" in r.stdout and "READY" in r.stdout


def test_refused_command_prints_the_mav_result(gcs: Gcs) -> None:
    r = gcs("rtl")  # RTL on the ground, disarmed: not allowed now
    assert r.returncode == 1 and "MAV_RESULT_" in r.stderr


# ------------------------------------------------------------------------------------------- flights


@pytest.fixture
def flight_gcs(tmp_path: Path) -> Iterator[Gcs]:
    s = start_stack(tmp_path / "logs")
    try:
        g = gcs_for(s)
        # a CLI start-up takes wall-clock time; at --speed 10 the default 10 s (sim) pre-flight auto-disarm is 1 s
        ok(g("param", "set", "COM_DISARM_PRFLT", "-1"))
        yield g
    finally:
        s.stop()


def poll(gcs: Gcs, condition: Callable[[dict[str, Any]], bool], timeout_s: float = 60.0) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while True:
        s = status(gcs)
        if condition(s):
            return s
        assert time.monotonic() < deadline, f"condition not reached: {s}"


def test_flight_takeoff_goto_hold_rtl(flight_gcs: Gcs) -> None:
    g = flight_gcs
    poll(g, lambda s: s.get("prearm_ok") is True)  # the EKF's checks (about 10.4 s of sim time)
    ok(g("arm"))
    assert status(g)["armed"] is True
    ok(g("takeoff", "3"))
    s = poll(g, lambda s: s["landed_state"] == "IN_AIR" and s["position"]["alt_rel_m"] > 2.5)
    home = s["home"]
    north_lat = home["lat_deg"] + 8.0 / 111_200.0  # 8 m north of home
    ok(g("goto", f"{north_lat:.7f}", f"{home['lon_deg']:.7f}", "4", "--relative"))
    poll(g, lambda s: abs(s["position"]["lat_deg"] - north_lat) * 111_200.0 < 1.0
         and abs(s["position"]["alt_rel_m"] - 4.0) < 0.5)
    ok(g("hold"))
    assert status(g)["mode"] == "HOLD"
    ok(g("mode", "RTL"))
    assert status(g)["mode"] == "RTL"
    ok(g("wait", "landed", "--timeout", "90"))
    ok(g("wait", "disarmed", "--timeout", "30"))
    s = status(g)
    assert s["landed_state"] == "ON_GROUND" and s["armed"] is False
    assert math.hypot((s["position"]["lat_deg"] - home["lat_deg"]) * 111_200.0,
                      (s["position"]["lon_deg"] - home["lon_deg"]) * 75_500.0) < 1.5


def test_flight_mission_start_to_landing(flight_gcs: Gcs) -> None:
    g = flight_gcs
    ok(g("mission", "upload", str(EXAMPLES / "square.waypoints")))
    ok(g("arm"))
    ok(g("mission", "start"))
    ok(g("wait", "mission-complete", "--timeout", "120"))
    ok(g("wait", "landed", "--timeout", "60"))
    ok(g("wait", "disarmed", "--timeout", "30"))
    s = status(g)
    assert s["mission"]["state"] == "COMPLETE" and s["mission"]["total"] == 6


def test_flight_land_and_disarm(flight_gcs: Gcs) -> None:
    g = flight_gcs
    poll(g, lambda s: s.get("prearm_ok") is True)  # the EKF's checks (about 10.4 s of sim time)
    ok(g("arm"))
    ok(g("disarm"))
    assert status(g)["armed"] is False
    ok(g("arm"))
    ok(g("takeoff", "2.5"))
    poll(g, lambda s: s["landed_state"] == "IN_AIR" and s["position"]["alt_rel_m"] > 2.0)
    ok(g("land"))
    # At --speed 10 the separate CLI call that reads the status takes seconds of simulated time: the vehicle
    # may already have landed and auto-disarmed (READY) by then, which is the same flight.
    s = status(g)
    assert s["mode"] == "LAND" or (s["mode"] == "READY" and s["landed_state"] == "ON_GROUND"), s
    ok(g("wait", "landed", "--timeout", "60"))
    ok(g("disarm", "--force"))
    assert status(g)["armed"] is False
