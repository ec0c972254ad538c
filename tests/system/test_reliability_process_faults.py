"""Process faults (issue 15, item 5): each process killed (``kill -9``) and restarted, and the ground station gone
and back. Each is reported clearly, the survivor keeps serving, the restarted one resumes as README.md documents:

  - simulator killed mid-flight: the autopilot reports "simulator ... quiet" (STATUSTEXT), keeps answering ground
    stations; a simulator restarted on the same port starts a new flight (the plant on the ground at home): the
    autopilot reports the reset, resets its flight state (disarmed), keeps its mission and flies again;
  - autopilot killed on the ground or in the air: the simulator logs that its autopilot went silent and waits; a
    restarted autopilot (same ports, same storage) is taken as a new autopilot: the plant is reset to the ground
    (``sitl --on-new-peer reset``, the default), the vehicle is disarmed with its stored mission and parameters,
    and flies again;
  - ground station gone: after COM_DL_LOSS_T the vehicle reports "GCS link lost" and runs NAV_DLL_ACT (here RTL);
    a ground station coming back is served at once and sees the failsafe's mode.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import pytest
from stack import Stack, kill_process
from test_reliability_storage import mission

from groundstation.client import VehicleClient
from groundstation.missionfile import same_items

pytestmark = pytest.mark.system


def client(stack: Stack, texts: list[str] | None = None) -> VehicleClient:
    c = VehicleClient(f"udpout:127.0.0.1:{stack.gcs_port}", sysid=stack.sysid)
    if texts is not None:
        c.message_hooks.append(lambda m: texts.append(m.text) if m.get_type() == "STATUSTEXT" else None)
    c.connect(20.0)
    return c


def take_off(c: VehicleClient, alt_m: float = 5.0) -> None:
    deadline = time.monotonic() + 30.0
    while True:  # pre-arm checks may still fail right after a (re)start
        try:
            c.arm()
            break
        except Exception:
            if time.monotonic() > deadline:
                raise
            c.pump(0.5)
    c.takeoff(alt_m)
    assert c.wait_until(lambda s: s.position is not None and s.position.alt_rel_m > alt_m - 2.0, 60.0), c.snapshot


def wait_text(c: VehicleClient, texts: list[str], words: str, timeout_s: float) -> str:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        hit = [t for t in texts if words in t]
        if hit:
            return hit[0]
        c.pump(0.2)
    raise AssertionError(f"no STATUSTEXT with {words!r} within {timeout_s} s; got {texts}")


def on_the_ground_disarmed(s: Any) -> bool:
    return s.armed is False and s.landed_state == 1 and s.position is not None and abs(s.position.alt_rel_m) < 1.0


def test_simulator_killed_mid_flight_and_restarted(tmp_path: Path) -> None:
    items = mission(5)
    with Stack(tmp_path, speed="5") as st:
        texts: list[str] = []
        with client(st, texts) as c:
            c.upload_mission(items)
            take_off(c)
            port = st.sim_port
            kill_process(st.sim)  # GIVEN the simulator dies in flight
            # THEN the autopilot says so, and keeps serving the ground station
            assert "simulator 127.0.0.1:" in wait_text(c, texts, "quiet for", 10.0)
            assert c.param_get("MPC_XY_CRUISE").value > 0
            assert c.wait_until(lambda s: s.heartbeat_time_s is not None and time.monotonic() - s.heartbeat_time_s
                                < 1.5, 3.0)
            st.start_sim(port=port)  # WHEN it is restarted on its port
            wait_text(c, texts, "reset", 20.0)  # THEN the reset is reported: a new flight, on the ground
            assert c.wait_until(on_the_ground_disarmed, 20.0), c.snapshot
            assert same_items(c.download_mission(), items) == []  # the mission is kept
            take_off(c)  # AND it flies again


@pytest.mark.parametrize("in_the_air", [False, True], ids=["on-the-ground", "in-the-air"])
def test_autopilot_killed_and_restarted(tmp_path: Path, in_the_air: bool) -> None:
    storage = tmp_path / "storage"
    items = mission(5)
    with Stack(tmp_path, speed="5", autopilot_args=["--storage", str(storage)]) as st:
        with client(st) as c:
            c.upload_mission(items)
            c.param_set("MPC_XY_CRUISE", 6.5)
            if in_the_air:
                take_off(c)
        gcs_port = st.gcs_port
        st.kill_autopilot()  # GIVEN kill -9 of the autopilot
        deadline = time.monotonic() + 15.0
        while "silent" not in st.sim_log.read_text() and time.monotonic() < deadline:
            time.sleep(0.2)
        assert "silent" in st.sim_log.read_text(), "the simulator did not report its silent autopilot"
        assert st.sim is not None and st.sim.poll() is None  # the survivor keeps running
        st.start_autopilot(gcs_port=gcs_port)  # WHEN it is restarted with the same ports and storage
        with client(st) as c:
            assert c.wait_until(on_the_ground_disarmed, 20.0), c.snapshot  # THEN a new flight, on the ground
            assert same_items(c.download_mission(), items) == []
            assert c.param_get("MPC_XY_CRUISE").value == pytest.approx(6.5)
            take_off(c)
    assert "new autopilot at" in st.sim_log.read_text() and "resetting the plant" in st.sim_log.read_text()


def test_ground_station_gone_and_back(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="5") as st:
        with client(st) as c:
            c.param_set("NAV_DLL_ACT", 2)  # RTL
            c.param_set("COM_DL_LOSS_T", 2.0)
            take_off(c)
        time.sleep(4.0)  # GIVEN the ground station gone for longer than COM_DL_LOSS_T
        log = st.log_text()
        assert "GCS link lost" in log and "RTL" in log  # THEN the vehicle says so and returns (Hold first)
        texts: list[str] = []
        with client(st, texts) as c:  # WHEN a ground station comes back, THEN it is served at once
            assert c.wait_until(lambda s: s.mode is not None and s.position is not None, 5.0)
            # the failsafe's mode; at --speed 5 the return from near home may already have ended (READY, disarmed)
            assert c.snapshot.mode in ("HOLD", "RTL", "LAND", "AUTO.LOITER", "AUTO.RTL", "AUTO.LAND", "READY"), \
                c.snapshot.mode
            assert c.param_get("NAV_DLL_ACT").value == 2
            assert c.wait_until(lambda s: s.armed is False, 120.0), c.snapshot  # AND the RTL ends on the ground
    assert "GCS connection regained" in st.log_text()
