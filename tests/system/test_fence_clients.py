"""Real clients upload fences and rally points that work (issue 10, "Real clients").

- MAVSDK's Geofence plugin (``mavsdk`` 4.x) uploads a 4-vertex inclusion polygon and an exclusion circle; the
  fence list downloads (pymavlink, type FENCE) as 5 items in order, the mission and rally lists stay empty,
  and a reposition out of the polygon is a breach (FENCE_STATUS) that stops the vehicle.
- MAVProxy's ``fence`` and ``rally`` modules load, list and enable them over the mission protocol.
"""

from __future__ import annotations

import asyncio
import contextlib
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from failsafe_helpers import (
    arm_and_take_off,
    download,
    latlon,
    reposition,
    set_param,
)
from pymavlink.dialects.v20 import common as m2
from stack import Stack, stop_process

FENCE, RALLY, MISSION = m2.MAV_MISSION_TYPE_FENCE, m2.MAV_MISSION_TYPE_RALLY, m2.MAV_MISSION_TYPE_MISSION


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_mavsdk_geofence_upload_works(tmp_path: Path) -> None:
    pytest.importorskip("mavsdk.asyncio")
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.geofence import GeofenceAsync
    from mavsdk.plugins.geofence import Circle, FenceType, GeofenceData, Point, Polygon

    port = free_udp_port()
    corners = [latlon(50, -50), latlon(50, 50), latlon(-50, 50), latlon(-50, -50)]
    hole = latlon(20, 20)

    async def upload() -> None:
        config = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(config) as sdk:
            await sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await sdk.first_autopilot(timeout_s=15.0)
            assert system is not None
            fence = GeofenceAsync(system)
            data = GeofenceData(polygons=[Polygon([Point(lat, lon) for lat, lon in corners], FenceType.INCLUSION)],
                                circles=[Circle(Point(*hole), 8.0, FenceType.EXCLUSION)])
            await fence.upload_geofence(data)

    with Stack(tmp_path, speed="10", outs=[port]) as st:
        asyncio.run(asyncio.wait_for(upload(), 60.0))
        with st.client() as c:
            items = download(c, FENCE)
            assert [i.command for i in items] == [5001] * 4 + [5004]
            assert [(i.x, i.y) for i in items[:4]] == [(round(a * 1e7), round(b * 1e7)) for a, b in corners]
            assert items[4].param1 == pytest.approx(8.0)
            assert download(c, MISSION) == [] and download(c, RALLY) == []
            set_param(c, "GF_PREDICT", 0.0)
            arm_and_take_off(c, 4.0)
            assert reposition(c, 0.0, 120.0, 4.0).result == m2.MAV_RESULT_ACCEPTED
            breach = c.recv("FENCE_STATUS", 120.0, cond=lambda m: m.breach_status == 1)
            assert breach is not None and breach.breach_type == m2.FENCE_BREACH_BOUNDARY
            time.sleep(2.0)
            pos = c.recv("LOCAL_POSITION_NED", 5.0)
            assert pos is not None and pos.y < 60.0, pos.y


MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")


class MavProxy:
    """A MAVProxy process fed through its stdin; its output collected line by line."""

    def __init__(self, master: str, workdir: Path) -> None:
        self.lines: list[str] = []
        self._lock = threading.Lock()
        self.proc = subprocess.Popen(
            [MAVPROXY, f"--master={master}", f"--state-basedir={workdir / 'state'}", "--aircraft=quad",
             "--source-system=255"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=workdir, text=True, bufsize=1)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._lock:
                self.lines.append(line.rstrip())

    def send(self, command: str) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()

    def output(self) -> str:
        with self._lock:
            return "\n".join(self.lines)

    def wait_for(self, text: str, timeout_s: float, after: int = 0) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if any(text in line for line in self.lines[after:]):
                    return True
            time.sleep(0.05)
        return False

    def mark(self) -> int:
        with self._lock:
            return len(self.lines)

    def close(self) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(OSError):
                self.send("exit")
        stop_process(self.proc)  # type: ignore[arg-type]


def wpl(lines: list[tuple[int, float, float, float, float]]) -> str:
    """A QGC WPL 110 file of (command, param1, lat, lon, alt) items in frame GLOBAL (as MAVProxy writes them)."""
    out = ["QGC WPL 110"]
    for i, (cmd, p1, lat, lon, alt) in enumerate(lines):
        out.append(f"{i}\t0\t0\t{cmd}\t{p1:.6f}\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t{alt:.6f}\t1")
    return "\n".join(out) + "\n"


@pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is not installed")
def test_mavproxy_fence_and_rally_load_list_enable(tmp_path: Path) -> None:
    corners = [latlon(40, -40), latlon(40, 40), latlon(-40, 40), latlon(-40, -40)]
    (tmp_path / "fence.txt").write_text(wpl([(5001, 4.0, lat, lon, 0.0) for lat, lon in corners]))
    rally = [latlon(30, 0), latlon(0, -30)]
    (tmp_path / "rally.txt").write_text(wpl([(5100, 0.0, lat, lon, 15.0) for lat, lon in rally]))
    with Stack(tmp_path / "stack", speed="5") as st, st.client(source_system=254, source_component=0) as watch:
        mpx = MavProxy(f"udpout:127.0.0.1:{st.gcs_port}", tmp_path)
        try:
            assert mpx.wait_for("Detected vehicle 1:1", 30.0), mpx.output()
            at = mpx.mark()
            mpx.send("fence load fence.txt")
            assert mpx.wait_for("Loaded 4", 20.0, at) or mpx.wait_for("fence", 20.0, at), mpx.output()
            got = wait_list(watch, FENCE, 4, 30.0)
            assert [i.command for i in got] == [5001] * 4, got
            assert [(i.x, i.y) for i in got] == [(round(a * 1e7), round(b * 1e7)) for a, b in corners]
            mpx.send("rally load rally.txt")
            got = wait_list(watch, RALLY, 2, 30.0)
            assert [i.command for i in got] == [5100] * 2
            at = mpx.mark()
            mpx.send("fence list")
            assert mpx.wait_for("5001", 20.0, at) or mpx.wait_for("POLYGON", 20.0, at), mpx.output()[-2000:]
            mpx.send("fence disable")
            assert watch.recv("SYS_STATUS", 10.0, cond=lambda m: m.onboard_control_sensors_present
                              & m2.MAV_SYS_STATUS_GEOFENCE and not m.onboard_control_sensors_enabled
                              & m2.MAV_SYS_STATUS_GEOFENCE) is not None, mpx.output()[-2000:]
            mpx.send("fence enable")
            assert watch.recv("SYS_STATUS", 10.0, cond=lambda m: m.onboard_control_sensors_enabled
                              & m2.MAV_SYS_STATUS_GEOFENCE) is not None, mpx.output()[-2000:]
        finally:
            mpx.close()


def wait_list(c: Any, mission_type: int, count: int, timeout_s: float) -> list[Any]:
    """Download the list of ``mission_type`` until it has ``count`` items (MAVProxy uploads in the background)."""
    deadline = time.monotonic() + timeout_s
    got: list[Any] = []
    while time.monotonic() < deadline:
        got = download(c, mission_type)
        if len(got) == count:
            return got
        time.sleep(0.5)
    return got
