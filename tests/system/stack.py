"""Start ``python -m sitl`` and ``python -m autopilot`` on free loopback ports, wait until they fly, stop them.

Used by the system tests (and the benchmarks). Free ports, so that parallel runs never collide: the
simulator is started with ``--port 0`` and the autopilot with ``--gcs-port 0``; both log the port they
bound, which is read back from their stderr (kept in files under the test's tmp dir for debugging).
UDP-out targets are sockets the caller binds first (port 0), handed over as ``--out``.

:class:`Stack` is a context manager: both processes are always stopped (SIGTERM, then SIGKILL) when it
exits, also when the test fails. :class:`GcsClient` is a pymavlink ground station (MAVLink 2, common
dialect) with the few helpers the tests share (heartbeats, waiting for a message, commands with their ACK).
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402
from pymavlink.dialects.v20 import common as mavlink2  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
PYTHON = sys.executable

_SIM_PORT_RE = re.compile(r"listening on UDP [0-9.]+:(\d+)")
_GCS_PORT_RE = re.compile(r"MAVLink endpoint udp-server:[0-9.]+:(\d+)")
_FIRST_FRAME_RE = re.compile(r"first frame")


class StackError(RuntimeError):
    """A process did not start or did not become ready; the message includes the tail of its log."""


def _tail(path: Path, lines: int = 30) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])
    except OSError:
        return "(no log)"


def wait_for_log(path: Path, pattern: re.Pattern[str], timeout_s: float, proc: subprocess.Popen[bytes] | None = None
                 ) -> re.Match[str]:
    """Poll a log file until ``pattern`` matches a line; raises StackError (with the log's tail) on timeout."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            text = path.read_text(errors="replace")
        except OSError:
            text = ""
        m = pattern.search(text)
        if m:
            return m
        if proc is not None and proc.poll() is not None:
            raise StackError(f"{path.name}: process exited with {proc.returncode} before /{pattern.pattern}/:\n"
                             f"{_tail(path)}")
        if time.monotonic() > deadline:
            raise StackError(f"{path.name}: /{pattern.pattern}/ not seen within {timeout_s} s:\n{_tail(path)}")
        time.sleep(0.02)


def stop_process(proc: subprocess.Popen[bytes] | None, timeout_s: float = 5.0) -> None:
    """SIGTERM (after SIGCONT, in case it was stopped), wait, then SIGKILL. Safe to call twice."""
    if proc is None or proc.poll() is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        proc.send_signal(signal.SIGCONT)
        proc.terminate()
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            proc.kill()
        proc.wait(timeout_s)


def udp_listener(host: str = "127.0.0.1") -> Any:
    """A pymavlink ``udpin`` connection on a free port (a ground station waiting on 14550, say)."""
    conn = mavutil.mavlink_connection(f"udpin:{host}:0", source_system=255, source_component=0, dialect="common")
    return conn


def listener_port(conn: Any) -> int:
    return int(conn.port.getsockname()[1])


class Stack:
    """One simulator and one autopilot process (see the module docstring)."""

    def __init__(self, workdir: Path, speed: str = "10", sim_args: Sequence[str] = (),
                 autopilot_args: Sequence[str] = (), outs: Sequence[int] = (), instance: int | None = None,
                 start_timeout_s: float = 30.0) -> None:
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.speed = speed
        self.sim_args = list(sim_args)
        self.autopilot_args = list(autopilot_args)
        self.outs = list(outs)
        self.instance = instance
        self.start_timeout_s = start_timeout_s
        self.sim: subprocess.Popen[bytes] | None = None
        self.autopilot: subprocess.Popen[bytes] | None = None
        self.sim_port = 0
        self.gcs_port = 0
        self._sim_runs = 0
        self._autopilot_runs = 0
        self.sim_log = self.workdir / "sitl-0.log"
        self.autopilot_log = self.workdir / "autopilot.log"

    @property
    def sysid(self) -> int:
        return (self.instance or 0) + 1

    # ---- processes ------------------------------------------------------------------------------
    def _env(self) -> dict[str, str]:
        env = dict(os.environ)
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        env["PYTHONUNBUFFERED"] = "1"
        return env

    def start_sim(self, port: int | None = None) -> None:
        """Start (or restart) the simulator; on a restart, ``port`` keeps the old port."""
        self.sim_log = self.workdir / f"sitl-{self._sim_runs}.log"
        self._sim_runs += 1
        cmd = [PYTHON, "-m", "sitl", "--speed", self.speed, "--port", str(port or 0), *self.sim_args]
        with open(self.sim_log, "wb") as log:
            self.sim = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=self.workdir, env=self._env())
        m = wait_for_log(self.sim_log, _SIM_PORT_RE, self.start_timeout_s, self.sim)
        self.sim_port = int(m.group(1))

    def start_autopilot(self, gcs_port: int = 0) -> None:
        """Start (or restart) the autopilot; ``gcs_port`` (a restart: the old port) else any free port."""
        cmd = [PYTHON, "-m", "autopilot", "--sim", f"127.0.0.1:{self.sim_port}", "--gcs-port", str(gcs_port),
               "--no-default-outs"]
        if self.instance is not None:
            cmd += ["--instance", str(self.instance)]
        for port in self.outs:
            cmd += ["--out", f"udp:127.0.0.1:{port}"]
        cmd += self.autopilot_args
        if self._autopilot_runs:
            self.autopilot_log = self.workdir / f"autopilot-{self._autopilot_runs}.log"
        self._autopilot_runs += 1
        with open(self.autopilot_log, "wb") as log:
            self.autopilot = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=self.workdir,
                                              env=self._env())
        m = wait_for_log(self.autopilot_log, _GCS_PORT_RE, self.start_timeout_s, self.autopilot)
        self.gcs_port = int(m.group(1))
        wait_for_log(self.autopilot_log, _FIRST_FRAME_RE, self.start_timeout_s, self.autopilot)

    def start(self) -> Stack:
        try:
            self.start_sim()
            self.start_autopilot()
        except BaseException:
            self.stop()
            raise
        return self

    def stop(self) -> None:
        stop_process(self.autopilot)
        stop_process(self.sim)

    def __enter__(self) -> Stack:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def kill_sim(self) -> None:
        stop_process(self.sim)

    def kill_autopilot(self) -> None:
        """SIGKILL the autopilot (kill -9) and wait for it; :meth:`start_autopilot` starts it again."""
        kill_process(self.autopilot)

    def pause_sim(self) -> None:
        assert self.sim is not None
        self.sim.send_signal(signal.SIGSTOP)

    def resume_sim(self) -> None:
        assert self.sim is not None
        self.sim.send_signal(signal.SIGCONT)

    def log_text(self) -> str:
        return self.autopilot_log.read_text(errors="replace")

    # ---- clients --------------------------------------------------------------------------------
    def client(self, source_system: int = 255, source_component: int = 190) -> GcsClient:
        """A pymavlink ground station on the autopilot's UDP server port (it says hello at once)."""
        return GcsClient(f"udpout:127.0.0.1:{self.gcs_port}", self.sysid, source_system, source_component)


class GcsClient:
    """A pymavlink ground station with the helpers the tests share."""

    def __init__(self, url: str, target_system: int, source_system: int = 255, source_component: int = 190,
                 conn: Any = None) -> None:
        self.conn = conn if conn is not None else mavutil.mavlink_connection(
            url, source_system=source_system, source_component=source_component, dialect="common")
        self.mav = self.conn.mav
        self.target_system = target_system
        self.target_component = 1
        self._last_hb = 0.0
        self.heartbeat()

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> GcsClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def heartbeat(self) -> None:
        self.mav.heartbeat_send(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        self._last_hb = time.monotonic()

    def recv(self, types: str | Sequence[str] | None = None, timeout_s: float = 5.0,
             cond: Callable[[Any], bool] | None = None) -> Any:
        """The next message of ``types`` from the vehicle (matching ``cond``), or None after the timeout.

        Sends a GCS heartbeat every second while waiting (the vehicle keeps us as a peer)."""
        wanted = {types} if isinstance(types, str) else set(types) if types is not None else None
        deadline = time.monotonic() + timeout_s
        while True:
            now = time.monotonic()
            if now - self._last_hb >= 1.0:
                self.heartbeat()
            left = deadline - now
            if left <= 0:
                return None
            msg = self.conn.recv_match(blocking=True, timeout=min(left, 0.2))
            if msg is None:
                continue
            if msg.get_type() == "BAD_DATA" or msg.get_srcSystem() != self.target_system:
                continue
            if wanted is not None and msg.get_type() not in wanted:
                continue
            if cond is not None and not cond(msg):
                continue
            return msg

    def messages(self, duration_s: float, types: str | Sequence[str] | None = None) -> Iterator[Any]:
        """Every message of ``types`` from the vehicle during ``duration_s``."""
        end = time.monotonic() + duration_s
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            msg = self.recv(types, timeout_s=left)
            if msg is None:
                return
            yield msg

    def command_long(self, command: int, params: Sequence[float] = (), confirmation: int = 0,
                     target_system: int | None = None, target_component: int | None = None) -> None:
        p = list(params) + [math.nan] * (7 - len(params))
        self.mav.command_long_send(self.target_system if target_system is None else target_system,
                                   self.target_component if target_component is None else target_component,
                                   command, confirmation, *p)

    def command(self, command: int, params: Sequence[float] = (), timeout_s: float = 5.0) -> Any:
        """COMMAND_LONG and its COMMAND_ACK (None if none came)."""
        self.command_long(command, params)
        return self.recv("COMMAND_ACK", timeout_s, cond=lambda m: m.command == command)

    def command_int(self, command: int, frame: int, params: Sequence[float], x: int, y: int, z: float,
                    timeout_s: float = 5.0) -> Any:
        p = list(params) + [math.nan] * (4 - len(params))
        self.mav.command_int_send(self.target_system, self.target_component, frame, command, 0, 0, *p, x, y, z)
        return self.recv("COMMAND_ACK", timeout_s, cond=lambda m: m.command == command)

    def set_mode_px4(self, sub_mode: int, main_mode: int = 4, timeout_s: float = 5.0) -> Any:
        return self.command(mavlink2.MAV_CMD_DO_SET_MODE, [1, main_mode, sub_mode], timeout_s)

    def wait_heartbeat(self, cond: Callable[[Any], bool] | None = None, timeout_s: float = 10.0) -> Any:
        return self.recv("HEARTBEAT", timeout_s, cond=lambda m: m.get_srcComponent() == 1 and (cond is None or cond(m)))


def armed(hb: Any) -> bool:
    return bool(hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)


def px4_sub_mode(hb: Any) -> int:
    return (int(hb.custom_mode) >> 24) & 0xFF


def kill_process(proc: subprocess.Popen[bytes] | None) -> None:
    """``kill -9``: no clean-up in the process at all (a crash, a power cut of the companion computer)."""
    if proc is None or proc.poll() is not None:
        return
    with contextlib.suppress(ProcessLookupError):
        proc.kill()
    proc.wait(5.0)
