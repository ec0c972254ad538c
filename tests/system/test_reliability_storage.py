"""Persistent vehicle storage (issue 15, item 1): a mission survives ``kill -9`` of the autopilot, and a damaged
storage file is reported (stderr and STATUSTEXT) while the vehicle starts with an empty mission.

Real processes (``python -m sitl`` and ``python -m autopilot --storage DIR``) on free loopback ports; the
ground station is the project's own client (:class:`groundstation.client.VehicleClient`).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from stack import Stack

from groundstation.client import VehicleClient
from groundstation.missionfile import MissionItem, same_items

pytestmark = pytest.mark.system
HOME_LAT, HOME_LON = 47.397742, 8.545594


def mission(n: int) -> list[MissionItem]:
    """``n`` items: a takeoff, then waypoints (relative frame), with odd params so that nothing is rounded away."""
    items = [MissionItem(command=22, frame=3, x=HOME_LAT, y=HOME_LON, z=10.0, param1=0.0)]
    for k in range(1, n):
        items.append(MissionItem(command=16, frame=3, x=round(HOME_LAT + k * 1e-6, 7),
                                 y=round(HOME_LON - k * 3e-7, 7), z=10.0 + k / 7.0, param1=0.25, param2=1.0 + k % 3))
    return items


def client(stack: Stack) -> VehicleClient:
    c = VehicleClient(f"udpout:127.0.0.1:{stack.gcs_port}", sysid=stack.sysid)
    c.connect(10.0)
    return c


def test_a_mission_survives_kill_9_of_the_autopilot_on_the_ground(tmp_path: Path) -> None:
    storage = tmp_path / "vehicle"
    items = mission(100)
    with Stack(tmp_path / "run", speed="10", autopilot_args=["--storage", str(storage)]) as stack:
        with client(stack) as c:
            c.upload_mission(items)
        assert (storage / "mission.json").exists()
        stack.kill_autopilot()  # GIVEN an uploaded mission WHEN the autopilot is killed (no clean-up at all)
        stack.start_autopilot()  # AND started again with the same storage
        with client(stack) as c:
            got = c.download_mission()
    assert same_items(got, items) == []  # THEN the download is identical to the upload
    assert "mission of 100 items loaded from" in stack.log_text()


def test_a_damaged_mission_file_is_reported_and_the_vehicle_starts_empty(tmp_path: Path) -> None:
    storage = tmp_path / "vehicle"
    with Stack(tmp_path / "run1", speed="10", autopilot_args=["--storage", str(storage)]) as stack, \
            client(stack) as c:
        c.upload_mission(mission(20))
    path = storage / "mission.json"
    text = path.read_text()
    path.write_text(text[: len(text) // 2])  # GIVEN a truncated mission file (a crash of an older writer)
    with Stack(tmp_path / "run2", speed="10", autopilot_args=["--storage", str(storage)]) as stack:
        log = stack.log_text()
        assert "stored mission unusable, starting empty" in log and str(path) in log  # THEN stderr names it
        with client(stack) as c:
            texts = []
            c.message_hooks.append(lambda m: texts.append(m.text) if m.get_type() == "STATUSTEXT" else None)
            c.pump(1.5)
            assert any("Stored mission unusable" in t for t in texts), texts  # AND a STATUSTEXT says so
            assert c.download_mission() == []  # AND the vehicle has an empty mission
            c.upload_mission(mission(3))  # AND it still takes a new one, stored in place of the bad file
    assert json.loads(path.read_text())["count"] == 3


def test_params_and_mission_share_the_storage_directory(tmp_path: Path) -> None:
    storage = tmp_path / "vehicle"
    with Stack(tmp_path / "run", speed="10", autopilot_args=["--storage", str(storage)]) as stack:
        with client(stack) as c:
            c.param_set("MPC_XY_CRUISE", 7.5)
            c.upload_mission(mission(2))
        stack.kill_autopilot()
        stack.start_autopilot()
        with client(stack) as c:
            assert c.param_get("MPC_XY_CRUISE").value == pytest.approx(7.5)
            assert len(c.download_mission()) == 2
    assert sorted(p.name for p in storage.iterdir()) == ["mission.json", "params.params"]


def test_fence_and_rally_lists_survive_kill_9_and_are_stored_apart(tmp_path: Path) -> None:
    from groundstation.client import MAV_MISSION_TYPE_FENCE, MAV_MISSION_TYPE_RALLY

    storage = tmp_path / "vehicle"
    d = 4.5e-4  # about 50 m
    fence = [MissionItem(command=5001, frame=0, x=HOME_LAT + dn, y=HOME_LON + de, z=0.0, param1=4.0)
             for dn, de in ((d, d), (d, -d), (-d, -d), (-d, d))]  # MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
    rally = [MissionItem(command=5100, frame=3, x=HOME_LAT + 2e-4, y=HOME_LON, z=15.0),
             MissionItem(command=5100, frame=3, x=HOME_LAT, y=HOME_LON - 2e-4, z=12.5)]  # MAV_CMD_NAV_RALLY_POINT
    with Stack(tmp_path / "run", speed="10", autopilot_args=["--storage", str(storage)]) as stack:
        with client(stack) as c:
            c.upload_mission(fence, mission_type=MAV_MISSION_TYPE_FENCE)
            c.upload_mission(rally, mission_type=MAV_MISSION_TYPE_RALLY)
        assert (storage / "fence.json").exists() and (storage / "rally.json").exists()
        assert not (storage / "mission.json").exists()  # GIVEN a fence and rally points (no mission)
        stack.kill_autopilot()  # WHEN the autopilot is killed and started again with the same storage
        stack.start_autopilot()
        with client(stack) as c:
            got_fence = c.download_mission(mission_type=MAV_MISSION_TYPE_FENCE)
            got_rally = c.download_mission(mission_type=MAV_MISSION_TYPE_RALLY)
            got_mission = c.download_mission()
    assert same_items(got_fence, fence) == [] and same_items(got_rally, rally) == []  # THEN both came back
    assert got_mission == []
    log = stack.log_text()
    assert "fence of 4 items loaded from" in log and "rally of 2 items loaded from" in log
