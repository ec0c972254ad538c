"""MAVProxy (the ``MAVProxy`` package) drives the vehicle through its stdin, as a person types at its prompt.

It connects to the autopilot's UDP server port, fetches the parameters, ``wp load``s a QGC WPL 110 file
(line 0 is home, uploaded as item 0: MAVLINK_REQUIREMENTS 0.3), ``arm throttle``, ``mode AUTO``
(DO_SET_MODE 1/3/0: ArduCopter AUTO -> MISSION); the vehicle takes off, passes the waypoints and lands on
the RTL item, then disarms. A second (pymavlink) ground station watches MISSION_ITEM_REACHED and the
heartbeat. MAVProxy is not run with --non-interactive (which ignores stdin).

That flight runs on the ``generic`` personality (MAVProxy then uses the ArduCopter mode table). On the default
``px4`` personality MAVProxy uses its PX4 table (``mavutil.px4_map``): the prompt shows MISSION, LOITER, RTL,
LAND. ``mode NAME`` itself fails inside MAVProxy 1.8.75 / pymavlink 2.4.50 for any PX4 vehicle (``cmd_mode``
hands ``set_mode_px4`` the table's (base, main, sub) tuple, which pymavlink packs as param1: "ERROR in command
['MISSION']: required argument is not a float"; nothing is sent). The PX4 test therefore types ``mode NAME``
and, when MAVProxy reports that error, ``long DO_SET_MODE BASE MAIN SUB`` with the same numbers from
``px4_map``: the command MAVProxy means to send.
"""

from __future__ import annotations

import contextlib
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as m2
from stack import Stack, armed, px4_sub_mode, stop_process

MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")

MISSION = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.000000\t1
1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t5.000000\t1
2\t0\t3\t16\t0\t0\t0\t0\t47.397850\t8.545594\t5.000000\t1
3\t0\t3\t16\t0\t0\t0\t0\t47.397850\t8.545750\t6.000000\t1
4\t0\t3\t16\t0\t0\t0\t0\t47.397742\t8.545750\t6.000000\t1
5\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1
"""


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

    def wait_for(self, text: str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            time.sleep(0.05)
        return False

    def close(self) -> None:
        if self.proc.poll() is None:
            with contextlib.suppress(OSError):
                self.send("exit")
        stop_process(self.proc)  # type: ignore[arg-type]


@pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is not installed")
def test_mavproxy_params_wp_load_arm_auto_mission_lands_on_rtl(tmp_path: Path) -> None:
    (tmp_path / "mission.waypoints").write_text(MISSION)
    with Stack(tmp_path / "stack", speed="10", autopilot_args=["--personality", "generic"]) as st, \
            st.client(source_system=254, source_component=0) as watch:
        mpx = MavProxy(f"udpout:127.0.0.1:{st.gcs_port}", tmp_path)
        try:
            assert mpx.wait_for("Detected vehicle 1:1", 30.0), mpx.output()
            assert mpx.wait_for("Received", 60.0) and "parameters" in mpx.output(), mpx.output()
            mpx.send("param show MIS_TAKEOFF_ALT")
            assert mpx.wait_for("MIS_TAKEOFF_ALT", 10.0), mpx.output()
            assert watch.recv("SYS_STATUS", 30.0, cond=lambda m: m.onboard_control_sensors_health
                              & m2.MAV_SYS_STATUS_PREARM_CHECK) is not None
            # MAVProxy decodes the EKF's EKF_STATUS_REPORT (ardupilotmega 193): flags and the root test ratios
            mpx.send("status EKF_STATUS_REPORT")
            assert mpx.wait_for("pos_horiz_variance", 10.0), mpx.output()
            found = re.search(r"EKF_STATUS_REPORT \{flags : (\d+),", mpx.output())
            assert found is not None, mpx.output()
            flags = int(found.group(1))
            assert flags & 16 and not flags & 1024, found.group(0)  # POS_HORIZ_ABS, not UNINITIALIZED
            mpx.send("wp load mission.waypoints")
            assert mpx.wait_for("Sent all 6 waypoints", 20.0), mpx.output()
            assert mpx.wait_for("ACCEPTED", 10.0), mpx.output()
            mpx.send("arm throttle")
            mpx.send("mode AUTO")
            assert mpx.wait_for("COMPONENT_ARM_DISARM: ACCEPTED", 10.0), mpx.output()
            assert mpx.wait_for("DO_SET_MODE: ACCEPTED", 10.0), mpx.output()
            reached: list[int] = []
            was_armed = False
            landed_disarmed = False
            deadline = time.monotonic() + 240.0
            while time.monotonic() < deadline and not landed_disarmed:
                msg = watch.recv(["MISSION_ITEM_REACHED", "HEARTBEAT"], 5.0)
                if msg is None:
                    continue
                if msg.get_type() == "MISSION_ITEM_REACHED":
                    reached.append(msg.seq)
                elif msg.get_srcComponent() == 1:
                    was_armed = was_armed or armed(msg)
                    landed_disarmed = was_armed and not armed(msg) and len(reached) >= 4
            assert was_armed, mpx.output()
            assert [s for s in reached if s in (2, 3, 4)] == [2, 3, 4], reached
            assert landed_disarmed, f"reached {reached}; MAVProxy:\n{mpx.output()[-3000:]}"
            pos = watch.recv("GLOBAL_POSITION_INT", 5.0)
            assert pos is not None and abs(pos.relative_alt) < 500  # mm: on the ground at home
            # the EKF's position (GPS noise about 1 m, time-correlated): within 1.5 m of home
            assert abs(pos.lat - 473977420) < 135 and abs(pos.lon - 85455940) < 200
            assert "AP: Disarmed" in mpx.output() or mpx.wait_for("DISARMED", 10.0)
        finally:
            mpx.close()


MAVPROXY_PX4_BUG = "required argument is not a float"


def px4_mode(mpx: MavProxy, name: str) -> None:
    """``mode NAME``; on MAVProxy's PX4 mode bug (see the module docstring), the same DO_SET_MODE by ``long``."""
    before = mpx.output().count(MAVPROXY_PX4_BUG)
    mpx.send(f"mode {name}")
    time.sleep(0.3)
    if mpx.output().count(MAVPROXY_PX4_BUG) > before:
        base, main, sub = mavutil.px4_map[name]
        mpx.send(f"long DO_SET_MODE {base} {main} {sub}")


def wait_sub_mode(watch: object, sub: int, timeout_s: float = 10.0) -> None:
    hb = watch.wait_heartbeat(lambda m: px4_sub_mode(m) == sub, timeout_s)  # type: ignore[attr-defined]
    assert hb is not None, f"no HEARTBEAT with PX4 AUTO sub mode {sub}"


@pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is not installed")
def test_mavproxy_px4_personality_mode_names_wp_load_arm(tmp_path: Path) -> None:
    """PX4 personality: ``wp load``, ``arm throttle``, ``mode MISSION``, ``mode LOITER``, ArduCopter AUTO (3) by
    DO_SET_MODE, ``mode RTL``, ``mode LAND``; MAVProxy's prompt names each mode (its PX4 table)."""
    (tmp_path / "mission.waypoints").write_text(MISSION)
    with Stack(tmp_path / "stack", speed="10") as st, st.client(source_system=254, source_component=0) as watch:
        mpx = MavProxy(f"udpout:127.0.0.1:{st.gcs_port}", tmp_path)
        try:
            assert mpx.wait_for("Detected vehicle 1:1", 30.0), mpx.output()
            assert mpx.wait_for("Received", 60.0) and "parameters" in mpx.output(), mpx.output()
            assert watch.recv("SYS_STATUS", 30.0, cond=lambda m: m.onboard_control_sensors_health
                              & m2.MAV_SYS_STATUS_PREARM_CHECK) is not None
            mpx.send("wp load mission.waypoints")
            assert mpx.wait_for("Sent all 6 waypoints", 20.0), mpx.output()
            mpx.send("arm throttle")
            assert mpx.wait_for("COMPONENT_ARM_DISARM: ACCEPTED", 10.0), mpx.output()
            px4_mode(mpx, "MISSION")
            assert mpx.wait_for("MISSION>", 10.0), mpx.output()[-2000:]
            assert watch.recv("MISSION_ITEM_REACHED", 60.0, cond=lambda m: m.seq == 2) is not None
            px4_mode(mpx, "LOITER")
            assert mpx.wait_for("LOITER>", 10.0), mpx.output()[-2000:]
            wait_sub_mode(watch, 3)
            mpx.send("long DO_SET_MODE 1 3 0")  # ArduCopter AUTO still means mission on the PX4 personality
            wait_sub_mode(watch, 4)
            assert watch.recv("MISSION_ITEM_REACHED", 60.0, cond=lambda m: m.seq == 3) is not None
            px4_mode(mpx, "RTL")
            assert mpx.wait_for("RTL>", 10.0), mpx.output()[-2000:]
            wait_sub_mode(watch, 5)
            px4_mode(mpx, "LAND")
            assert mpx.wait_for("LAND>", 10.0), mpx.output()[-2000:]
            hb = watch.wait_heartbeat(lambda m: not armed(m), 120.0)
            assert hb is not None, f"did not land and disarm; MAVProxy:\n{mpx.output()[-3000:]}"
        finally:
            mpx.close()
