"""`python -m sitl` as a real process, driven over real UDP by a scripted pymavlink peer.

The peer parses and builds its messages with pymavlink (not our codec), so these tests also show that
the simulator speaks standard MAVLink 2.
"""

from __future__ import annotations

import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.hil.records import FIELDS_RESET

pytestmark = pytest.mark.system

ROOT = Path(__file__).resolve().parents[2]
PERIOD_USEC = 2000
RECV_TIMEOUT_S = 5.0
"""A test fails (instead of hanging) when the simulator sends nothing for this long."""


class Sitl:
    """A `python -m sitl` subprocess on a free port (``--port 0``; the port is read from its log)."""

    def __init__(self, *args: str) -> None:
        self.lines: list[str] = []
        self._listening = threading.Event()
        self.proc = subprocess.Popen([sys.executable, "-m", "sitl", "--port", "0", *args], cwd=ROOT,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        if not self._listening.wait(20.0):
            self.stop()
            raise AssertionError("sitl did not start listening:\n" + self.stderr)
        m = next(re.search(r"listening on UDP 127\.0\.0\.1:(\d+)", ln) for ln in self.lines if "listening" in ln)
        assert m is not None
        self.port = int(m.group(1))

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.lines.append(line)
            if "listening on UDP" in line:
                self._listening.set()

    @property
    def stderr(self) -> str:
        return "".join(self.lines)

    def wait_for_stderr(self, pattern: str, timeout_s: float = 10.0) -> re.Match[str]:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for line in list(self.lines):
                m = re.search(pattern, line)
                if m:
                    return m
            time.sleep(0.02)
        raise AssertionError(f"no stderr line matching {pattern!r}:\n{self.stderr}")

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(10.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        self._reader.join(5.0)
        return self.proc.returncode


class Peer:
    """A scripted autopilot: a UDP socket, pymavlink to parse frames and to build replies."""

    def __init__(self, port: int) -> None:
        self.sim = ("127.0.0.1", port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(RECV_TIMEOUT_S)
        self.address = self.sock.getsockname()
        self.mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)

    def close(self) -> None:
        self.sock.close()

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.sim)

    def heartbeat(self) -> None:
        self.send_raw(self.mav.heartbeat_encode(2, 12, 0, 0, 0).pack(self.mav))

    def reply(self, time_usec: int, commands: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
              armed: bool = False) -> None:
        msg = self.mav.hil_actuator_controls_encode(time_usec, list(commands) + [0.0] * 12,
                                                    (128 if armed else 0) | 1, 1)
        self.send_raw(msg.pack(self.mav))

    def frame(self) -> tuple[int, list[Any], bytes]:
        """The next datagram from the sim: (time_usec, pymavlink messages, raw bytes)."""
        data, addr = self.sock.recvfrom(65535)
        assert addr == self.sim
        msgs = mavlink2.MAVLink(None).parse_buffer(data) or []
        types = [m.get_type() for m in msgs]
        assert types[:2] == ["HIL_SENSOR", "HIL_STATE_QUATERNION"] and types[2:] in ([], ["HIL_GPS"]), types
        assert msgs[0].time_usec == msgs[1].time_usec
        return msgs[0].time_usec, msgs, data

    def next_frame(self, after_usec: int) -> tuple[int, list[Any], bytes]:
        """The next frame with another time than ``after_usec`` (resends of that frame skipped)."""
        while True:
            t, msgs, data = self.frame()
            if t != after_usec:
                return t, msgs, data

    def drain(self) -> list[int]:
        """Times of every datagram queued now."""
        times = []
        self.sock.settimeout(0.0)
        try:
            while True:
                data, _ = self.sock.recvfrom(65535)
                msgs = mavlink2.MAVLink(None).parse_buffer(data) or []
                times.append(msgs[0].time_usec)
        except BlockingIOError:
            pass
        finally:
            self.sock.settimeout(RECV_TIMEOUT_S)
        return times

    def frames_for(self, duration_s: float) -> list[int]:
        """Times of all datagrams that arrive within ``duration_s`` (while not answering)."""
        times = []
        deadline = time.monotonic() + duration_s
        while (left := deadline - time.monotonic()) > 0:
            self.sock.settimeout(left)
            try:
                times.append(self.frame()[0])
            except TimeoutError:
                break
        self.sock.settimeout(RECV_TIMEOUT_S)
        return times


@pytest.fixture
def sitl() -> Iterator[Sitl]:
    s = Sitl("--speed", "max", "--no-noise", "--timeout-ms", "50")
    try:
        yield s
    finally:
        s.stop()


@pytest.fixture
def peer(sitl: Sitl) -> Iterator[Peer]:
    p = Peer(sitl.port)
    try:
        yield p
    finally:
        p.close()


def start(peer: Peer) -> int:
    peer.heartbeat()
    t, _, _ = peer.frame()
    assert t == 0
    return t


def test_time_advances_only_when_the_peer_answers(peer: Peer) -> None:
    t = start(peer)
    times = [t]
    for _ in range(20):
        peer.reply(t)
        t, _, _ = peer.next_frame(t)
        times.append(t)
    assert times == [k * PERIOD_USEC for k in range(21)]


def test_a_silent_peer_gets_the_same_frame_again_byte_for_byte(peer: Peer) -> None:
    t = start(peer)
    peer.reply(t)
    t, _, first = peer.next_frame(t)
    resent = [peer.frame() for _ in range(4)]  # no answer: resends at the 50 ms timeout
    assert all(r[0] == t == PERIOD_USEC for r in resent)
    assert all(r[2] == first for r in resent)
    peer.reply(t)
    assert peer.next_frame(t)[0] == 2 * PERIOD_USEC


def test_a_duplicate_reply_changes_nothing(peer: Peer) -> None:
    t = start(peer)
    peer.reply(t)
    peer.reply(t)  # duplicate
    t1, _, _ = peer.next_frame(t)
    assert t1 == PERIOD_USEC
    # unanswered, only resends of the same frame come; a double step would show 2 * PERIOD_USEC
    later = peer.frames_for(0.3)
    assert later and set(later) == {PERIOD_USEC}


def test_a_reply_to_an_old_frame_is_dropped(peer: Peer) -> None:
    t = start(peer)
    for _ in range(3):
        peer.reply(t)
        t, _, _ = peer.next_frame(t)
    assert t == 3 * PERIOD_USEC
    peer.reply(t - PERIOD_USEC)  # late answer to the previous frame
    peer.reply(t + PERIOD_USEC)  # an answer to a frame not sent yet
    peer.drain()
    assert set(peer.frames_for(0.2)) == {t}
    peer.reply(t)
    assert peer.next_frame(t)[0] == t + PERIOD_USEC


def test_malformed_and_unexpected_datagrams_are_ignored(sitl: Sitl, peer: Peer) -> None:
    t = start(peer)
    good = peer.mav.hil_actuator_controls_encode(t, [0.0] * 16, 1, 1).pack(peer.mav)
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    junk = [b"", b"\x00", b"garbage", bytes(bad_crc), good[:20], b"\xfd" * 300, bytes(range(256)) * 200,
            peer.mav.hil_sensor_encode(t, *([0.0] * 13), 0).pack(peer.mav),
            peer.mav.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(peer.mav)]
    for data in junk:
        peer.send_raw(data)
    assert set(peer.frames_for(0.2)) == {t}  # nothing stepped
    peer.reply(t)
    assert peer.next_frame(t)[0] == PERIOD_USEC
    assert sitl.proc.poll() is None
    assert sitl.stop() == 0
    summary = sitl.wait_for_stderr(r"stopped: .*").group(0)
    assert re.search(r"\b[1-9]\d* malformed", summary), summary
    assert re.search(r"\b[1-9]\d* other messages ignored", summary), summary


def test_a_silent_peer_is_reported_by_address_and_so_is_its_return(sitl: Sitl, peer: Peer) -> None:
    t = start(peer)
    peer.reply(t)
    t, _, _ = peer.next_frame(t)
    who = f"127.0.0.1:{peer.address[1]}"
    m = sitl.wait_for_stderr(rf"autopilot at {re.escape(who)} silent for (\d+\.\d) s, resending frame t=0\.002 s")
    assert float(m.group(1)) >= 1.0
    peer.drain()
    peer.reply(t)
    assert peer.next_frame(t)[0] == 2 * PERIOD_USEC
    sitl.wait_for_stderr(rf"autopilot at {re.escape(who)} answered again after \d+\.\d s")


def test_a_new_peer_after_a_stall_gets_a_reset_plant(sitl: Sitl, peer: Peer) -> None:
    t = start(peer)
    for _ in range(5):
        peer.reply(t)
        t, msgs, _ = peer.next_frame(t)
        assert not msgs[0].fields_updated & FIELDS_RESET
    sitl.wait_for_stderr(r"silent for")  # the first autopilot died
    restarted = Peer(sitl.port)
    try:
        restarted.heartbeat()
        t, msgs, _ = restarted.frame()
        assert t == 0 and msgs[0].fields_updated & FIELDS_RESET
        restarted.reply(t)
        t, msgs, _ = restarted.next_frame(t)
        assert t == PERIOD_USEC and not msgs[0].fields_updated & FIELDS_RESET
        sitl.wait_for_stderr(r"new autopilot at 127\.0\.0\.1:\d+ .*resetting the plant")
        # the old autopilot is now a stranger: its answers are ignored
        peer.reply(t)
        assert set(restarted.frames_for(0.2)) == {t}
    finally:
        restarted.close()


def test_sigterm_stops_cleanly_and_flushes_the_log(tmp_path: Path) -> None:
    log = tmp_path / "frames.csv"
    sitl = Sitl("--speed", "max", "--timeout-ms", "50", "--log", str(log))
    peer = Peer(sitl.port)
    try:
        t = start(peer)
        for _ in range(50):
            peer.reply(t, (0.5, 0.5, 0.5, 0.5), armed=True)
            t, _, _ = peer.next_frame(t)
        assert sitl.stop() == 0
    finally:
        peer.close()
        sitl.stop()
    assert "SIGTERM: stopping" in sitl.stderr
    data = np.genfromtxt(log, delimiter=",", names=True)
    assert len(data) == 50
    assert np.array_equal(data["time_usec"], np.arange(50) * PERIOD_USEC)
    assert np.all(data["armed"] == 1) and np.allclose(data["cmd0"], 0.5)


def test_sigint_before_any_peer_stops_cleanly() -> None:
    sitl = Sitl()
    try:
        sitl.proc.send_signal(signal.SIGINT)
        assert sitl.proc.wait(10.0) == 0
    finally:
        sitl.stop()
    assert "SIGINT: stopping" in sitl.stderr


def test_a_port_in_use_gets_a_clear_message_and_exit_code_2() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "sitl", "--port", str(port)], cwd=ROOT, capture_output=True,
                           text=True, timeout=60)
    assert r.returncode == 2
    assert f"UDP port {port} on 127.0.0.1 is already in use" in r.stderr


@pytest.mark.parametrize("args,expected", [
    (["--speed", "fast"], r"argument --speed: expected 'max' or a factor > 0 .*'fast'"),
    (["--home", "47.3,8.5"], r"argument --home: expected LAT,LON,ALT .*'47.3,8.5'"),
    (["--home", "95,8.5,488"], r"argument --home: latitude must be within \[-90, 90\] degrees, got 95.0"),
    (["--frame-rate", "300"], r"argument --frame-rate: 300 Hz"),
    (["--timeout-ms", "-5"], r"argument --timeout-ms: '-5' is out of range"),
    (["--gust", "1,0,3,0,0"], r"argument --gust: START must be >= 0 and DURATION > 0 s, got '1,0,3,0,0'"),
])
def test_bad_options_get_one_error_line_naming_option_and_value(args: list[str], expected: str) -> None:
    r = subprocess.run([sys.executable, "-m", "sitl", "--port", "0", *args], cwd=ROOT, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(expected, lines[0]), r.stderr


def test_a_bad_airframe_file_names_the_key_and_value(tmp_path: Path) -> None:
    text = (ROOT / "autopilot" / "model" / "airframes" / "quad_x_paper.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("mass_kg = 0.18", 'mass_kg = "heavy"'))
    r = subprocess.run([sys.executable, "-m", "sitl", "--port", "0", "--airframe", str(bad)], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "argument --airframe" in r.stderr and "'body.mass_kg' must be a number, got 'heavy'" in r.stderr


def test_on_new_peer_continue_keeps_the_flight_and_time() -> None:
    sitl = Sitl("--speed", "max", "--no-noise", "--timeout-ms", "50", "--on-new-peer", "continue")
    first, second = Peer(sitl.port), Peer(sitl.port)
    try:
        t = start(first)
        for _ in range(5):
            first.reply(t)
            t, _, _ = first.next_frame(t)
        sitl.wait_for_stderr(r"silent for")
        second.heartbeat()
        t2, msgs, _ = second.frame()
        assert t2 == t == 5 * PERIOD_USEC and not msgs[0].fields_updated & FIELDS_RESET
        second.reply(t2)
        assert second.next_frame(t2)[0] == t2 + PERIOD_USEC
        sitl.wait_for_stderr(r"new autopilot at 127\.0\.0\.1:\d+ .*continuing at t=0\.010 s")
    finally:
        first.close()
        second.close()
        sitl.stop()


def test_demo_prints_the_phases() -> None:
    r = subprocess.run([sys.executable, "-m", "sitl", "demo"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = {line.split()[0]: line.split() for line in r.stdout.splitlines() if line.split()}
    for phase in ("spin-up", "climb", "hover", "descend", "land"):
        assert phase in rows, r.stdout
    assert rows["spin-up"][-1] == "yes" and rows["hover"][-1] == "no" and rows["land"][-1] == "yes"
    assert abs(float(rows["hover"][2]) - 2.0) < 0.05  # altitude column, m
