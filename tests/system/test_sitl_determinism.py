"""Same seed, same inputs at the same simulated times: the same --log file, bit for bit, at any speed.

A scripted peer answers every frame with commands that depend only on the frame's simulated time; the
simulator runs with sensor noise, turbulence and a gust (all of its randomness) for 2 simulated seconds.
"""

from __future__ import annotations

import math
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

pytestmark = pytest.mark.system

ROOT = Path(__file__).resolve().parents[2]
SIM_SECONDS = 2.0
FRAMES = 1000  # 2 s at 500 Hz


def commands_at(t_usec: int) -> tuple[list[float], bool]:
    """The fixed schedule: disarmed for 0.2 s, then a climb with a slow differential wobble."""
    t = t_usec * 1e-6
    if t < 0.2:
        return [0.0] * 16, False
    base = 0.8 if t < 1.2 else 0.6
    return [base + 0.02 * math.sin(2 * math.pi * 1.5 * t + i) for i in range(4)] + [0.0] * 12, True


def fly(log: Path, seed: int, speed: str, stall_every: int = 0) -> subprocess.CompletedProcess[str]:
    """Run `python -m sitl` to --max-time with the scripted peer; ``stall_every`` > 0 lets it sit out the
    resend timeout on every n-th frame (so the simulator resends)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port = _free_udp_port()
        proc = subprocess.Popen(
            [sys.executable, "-m", "sitl", "--port", str(port), "--speed", speed, "--seed", str(seed),
             "--timeout-ms", "30", "--max-time", str(SIM_SECONDS), "--log", str(log), "--turbulence", "1.0",
             "--wind", "2,1,0", "--gust", "0.5,0.6,0,3,0"],
            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            sim = ("127.0.0.1", port)
            mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
            sock.settimeout(0.2)
            answered = -1
            while proc.poll() is None:
                if answered < 0:  # announce ourselves until the simulator is up
                    sock.sendto(mav.heartbeat_encode(2, 12, 0, 0, 0).pack(mav), sim)
                try:
                    data, _ = sock.recvfrom(65535)
                except TimeoutError:
                    continue
                msgs = mavlink2.MAVLink(None).parse_buffer(data) or []
                t = msgs[0].time_usec
                k = t // 2000
                if stall_every and k % stall_every == 3 and k != answered:
                    answered = k
                    time.sleep(0.05)  # past the timeout: the frame is resent, the peer answers the resend
                    continue
                answered = k
                controls, armed = commands_at(t)
                sock.sendto(mav.hil_actuator_controls_encode(t, controls, (128 if armed else 0) | 1, 1).pack(mav),
                            sim)
            _, err = proc.communicate(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(5)
    assert proc.returncode == 0, err
    return subprocess.CompletedProcess(proc.args, proc.returncode, "", err)


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_same_seed_same_inputs_same_log_at_any_speed(tmp_path: Path) -> None:
    at_max = tmp_path / "max.csv"
    at_5x = tmp_path / "5x.csv"
    with_resends = tmp_path / "resends.csv"
    other_seed = tmp_path / "seed8.csv"
    fly(at_max, seed=7, speed="max")
    fly(at_5x, seed=7, speed="5")
    run = fly(with_resends, seed=7, speed="max", stall_every=100)
    fly(other_seed, seed=8, speed="max")

    assert at_max.read_bytes() == at_5x.read_bytes()
    assert at_max.read_bytes() == with_resends.read_bytes()
    resends = re.search(r"\b(\d+) resends", run.stderr)
    assert resends is not None and int(resends.group(1)) >= 10, run.stderr  # the stalls did cause resends
    assert at_max.read_bytes() != other_seed.read_bytes()  # the seed matters

    data = np.genfromtxt(at_max, delimiter=",", names=True)
    assert len(data) == FRAMES
    assert np.array_equal(data["time_usec"], np.arange(FRAMES) * 2000)
    assert data["pos_d_m"].min() < -0.3 and not data["landed"][FRAMES // 2]  # it flew
    assert np.sum(data["gps"]) >= 9  # GPS at 5 Hz (120 ms latency): 10 fixes in 2 s
    assert np.ptp(data["wind_e_m_s"]) > 1.0  # turbulence and the gust were on
