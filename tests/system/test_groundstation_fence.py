"""The CLI's fence and rally commands and a .plan with geoFence and rallyPoints against the real stack.

``mission upload x.plan`` uploads the mission, the fence and the rally points; ``fence download`` and
``rally download`` write .plan files that read back identical; ``fence clear`` clears only the fence;
``status --json`` shows the fence, the battery level and the failsafe state; an invalid fence is refused
before anything is sent.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from stack import Stack

from groundstation.missionfile import MissionItem, parse_plan, same_items

ROOT = Path(__file__).resolve().parents[2]
HOME_LAT, HOME_LON = 47.397742, 8.545594


def plan(tmp: Path) -> Path:
    d = 0.0004  # about 45 m north, 30 m east
    doc = {
        "fileType": "Plan", "version": 1, "groundStation": "test",
        "mission": {"version": 2, "firmwareType": 0, "vehicleType": 2, "cruiseSpeed": 5, "hoverSpeed": 3,
                    "globalPlanAltitudeMode": 1, "plannedHomePosition": [HOME_LAT, HOME_LON, 488.0],
                    "items": [{"type": "SimpleItem", "command": 22, "frame": 3, "autoContinue": True,
                               "doJumpId": 1, "params": [0, 0, 0, None, 0, 0, 5.0]},
                              {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True,
                               "doJumpId": 2, "params": [0, 0, 0, None, HOME_LAT + d / 4, HOME_LON, 5.0]}]},
        "geoFence": {"version": 2, "circles": [],
                     "polygons": [{"inclusion": True, "version": 1,
                                   "polygon": [[HOME_LAT + d, HOME_LON - d], [HOME_LAT + d, HOME_LON + d],
                                               [HOME_LAT - d, HOME_LON + d], [HOME_LAT - d, HOME_LON - d]]}]},
        "rallyPoints": {"version": 2, "points": [[HOME_LAT + d / 2, HOME_LON, 10.0]]},
    }
    path = tmp / "fenced.plan"
    path.write_text(json.dumps(doc))
    return path


def same_list(a: tuple[MissionItem, ...] | None, b: tuple[MissionItem, ...] | None) -> bool:
    """Equal as MAVLink carries them (degE7 coordinates, float32 params)."""
    assert a is not None and b is not None
    return same_items(a, b) == []


def test_cli_fence_and_rally_through_a_plan(tmp_path: Path) -> None:
    with Stack(tmp_path / "stack", speed="10") as st:
        def gcs(*argv: str) -> subprocess.CompletedProcess[str]:
            return subprocess.run([sys.executable, "-m", "groundstation", "--connect",
                                   f"udpout:127.0.0.1:{st.gcs_port}", *argv], capture_output=True, text=True,
                                  timeout=120, cwd=ROOT)

        src = plan(tmp_path)
        up = gcs("mission", "upload", str(src))
        assert up.returncode == 0, up.stderr
        assert "2 mission items" in up.stdout and "4 fence items" in up.stdout and "1 rally points" in up.stdout
        fence_out, rally_out = tmp_path / "fence.plan", tmp_path / "rally.plan"
        assert gcs("fence", "download", str(fence_out)).returncode == 0
        assert gcs("rally", "download", str(rally_out)).returncode == 0
        original = parse_plan(src.read_text())
        assert same_list(parse_plan(fence_out.read_text()).fence, original.fence)
        assert same_list(parse_plan(rally_out.read_text()).rally, original.rally)
        status = gcs("--json", "status")
        assert status.returncode == 0, status.stderr
        data = json.loads(status.stdout)
        assert data["fence"]["present"] and data["fence"]["enabled"] and data["fence"]["breach_status"] == 0
        assert data["battery"]["charge_state"] == "OK" and data["failsafe"] is None
        text = gcs("status")
        assert "fence" in text.stdout and "enabled" in text.stdout
        assert gcs("fence", "clear").returncode == 0
        assert gcs("fence", "download", str(fence_out)).returncode == 0
        assert parse_plan(fence_out.read_text()).fence == ()
        assert gcs("rally", "download", str(rally_out)).returncode == 0
        assert same_list(parse_plan(rally_out.read_text()).rally, original.rally)   # only the fence was cleared
        bad = json.loads(src.read_text())
        bad["geoFence"]["polygons"][0]["polygon"] = bad["geoFence"]["polygons"][0]["polygon"][:2]
        bad_path = tmp_path / "bad.plan"
        bad_path.write_text(json.dumps(bad))
        refused = gcs("fence", "upload", str(bad_path))
        assert refused.returncode == 2 and "geoFence.polygons[0]" in refused.stderr
