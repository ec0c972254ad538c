"""``python -m groundstation launch``: starts N vehicles on their own ports, reports readiness, stops cleanly on
SIGTERM and Ctrl-C (SIGINT), and reports a crashed child by name (exit 1), stopping the others."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from groundstation.launcher import LaunchConfig, free_port_base

pytestmark = pytest.mark.system
ROOT = Path(__file__).resolve().parents[2]
READY_LINE = "Ctrl-C stops everything."
PID_RE = re.compile(r"started (sitl|autopilot) \(instance (\d+), pid (\d+)\)")


class Launcher:
    """The launcher as a subprocess, its stdout collected by a thread."""

    def __init__(self, tmp: Path, instances: int = 1, extra: tuple[str, ...] = ()) -> None:
        self.sim_port = free_port_base(instances, 1)
        self.gcs_port = free_port_base(instances, 10)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "groundstation", "launch", "--instances", str(instances), "--speed", "5",
             "--sim-port", str(self.sim_port), "--gcs-port", str(self.gcs_port), "--no-default-outs",
             "--log-dir", str(tmp), *extra],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for_line(self, text: str, timeout_s: float = 90.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not any(text in line for line in self.lines):
            assert self.proc.poll() is None or any(text in line for line in self.lines), \
                f"launcher exited {self.proc.returncode} before {text!r}:\n{self.output}"
            assert time.monotonic() < deadline, f"no {text!r} within {timeout_s} s:\n{self.output}"
            time.sleep(0.05)

    def child_pids(self) -> dict[str, int]:
        return {f"{m[1]}-{m[2]}": int(m[3]) for m in (PID_RE.search(line) for line in self.lines) if m}

    def wait(self, timeout_s: float = 30.0) -> int:
        code = self.proc.wait(timeout_s)
        self._reader.join(5.0)
        return code

    def kill_everything(self) -> None:
        """Teardown safety net: stop what this test started, by pid, if the launcher left anything behind."""
        for pid in [self.proc.pid, *self.child_pids().values()]:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.kill(pid, signal.SIGKILL)
        with contextlib.suppress(Exception):
            self.proc.wait(5.0)


LauncherFactory = Callable[..., Launcher]


@pytest.fixture
def launcher_factory(tmp_path: Path) -> Iterator[LauncherFactory]:
    made: list[Launcher] = []

    def make(instances: int = 1, extra: tuple[str, ...] = ()) -> Launcher:
        launcher = Launcher(tmp_path / f"run{len(made)}", instances, extra)
        made.append(launcher)
        return launcher

    yield make
    for launcher in made:
        launcher.kill_everything()


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is not alive either
    with contextlib.suppress(OSError):
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        return state != "Z"
    return False


def gcs_status(port: int) -> dict[str, object]:
    r = subprocess.run([sys.executable, "-m", "groundstation", "--connect", f"udpout:127.0.0.1:{port}", "--json",
                        "status"], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_two_vehicles_start_answer_and_stop_on_sigterm(launcher_factory: LauncherFactory) -> None:
    launcher = launcher_factory(instances=2)
    launcher.wait_for_line(READY_LINE)
    out = launcher.output
    assert "ready: 2 vehicle(s)" in out and "mavproxy.py --master" in out and "system id 2" in out
    pids = launcher.child_pids()
    assert set(pids) == {"sitl-0", "sitl-1", "autopilot-0", "autopilot-1"}
    # each vehicle on its own server port, with its own system id
    assert gcs_status(launcher.gcs_port)["system_id"] == 1
    assert gcs_status(launcher.gcs_port + 10)["system_id"] == 2
    launcher.proc.send_signal(signal.SIGTERM)
    assert launcher.wait() == 0
    assert "stopped" in launcher.output and "warning" not in launcher.output
    assert not any(alive(pid) for pid in pids.values())


def test_ctrl_c_stops_everything(launcher_factory: LauncherFactory) -> None:
    launcher = launcher_factory()
    launcher.wait_for_line(READY_LINE)
    pids = launcher.child_pids()
    launcher.proc.send_signal(signal.SIGINT)
    assert launcher.wait() == 0
    assert not any(alive(pid) for pid in pids.values())


def test_a_crashed_child_is_reported_and_the_rest_stopped(launcher_factory: LauncherFactory) -> None:
    launcher = launcher_factory()
    launcher.wait_for_line(READY_LINE)
    pids = launcher.child_pids()
    os.kill(pids["autopilot-0"], signal.SIGKILL)  # a process this test started (through the launcher)
    assert launcher.wait() == 1
    assert re.search(r"error: autopilot \(instance 0, pid \d+\) died \(killed by signal SIGKILL\)", launcher.output)
    assert not alive(pids["sitl-0"])


def test_a_child_that_cannot_start_is_reported_before_ready(launcher_factory: LauncherFactory) -> None:
    launcher = launcher_factory(extra=("--sitl-args=--frame-rate -5",))
    assert launcher.wait(60.0) == 1
    out = launcher.output
    assert re.search(r"error: sitl \(instance 0, pid \d+\) died \(exit status 2\)", out)
    assert "frame-rate" in out  # the end of its log says why
    assert READY_LINE not in out


def test_ports_and_commands_per_instance() -> None:
    config = LaunchConfig(instances=3, speed="max", sim_port_base=7000, gcs_port_base=8000, outs=("udp:127.0.0.1:9",),
                          default_outs=False, seed=4, controller="adaptive")
    p = config.ports(2)
    assert (p.sysid, p.sim_port, p.gcs_port, p.gcs_url) == (3, 7002, 8020, "udpout:127.0.0.1:8020")
    assert config.sitl_command(2)[1:] == ["-m", "sitl", "--instance", "2", "--speed", "max", "--port", "7002",
                                          "--seed", "6"]
    assert config.autopilot_command(2)[1:] == ["-m", "autopilot", "--instance", "2", "--sim", "127.0.0.1:7002",
                                               "--gcs-port", "8020", "--out", "udp:127.0.0.1:9", "--no-default-outs",
                                               "--controller", "adaptive"]
    default = LaunchConfig()
    assert (default.ports(1).sim_port, default.ports(1).gcs_port) == (4561, 5770)
    assert "--port" not in default.sitl_command(0) and "--gcs-port" not in default.autopilot_command(0)
