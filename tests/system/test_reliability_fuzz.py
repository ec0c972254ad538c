"""Fuzzing the vehicle (issue 15, item 3): seeded random frames of every common.xml message (NaN, infinities,
extremes), garbage, truncated and corrupted frames, random commands, parameters and mission traffic, on every
endpoint at once: the UDP server, a UDP out, a serial port over a pty, and the simulator link from each side (a
proxy between autopilot and sitl injects into both directions). Afterwards both processes still run, the vehicle
answers on every endpoint, and it flies (arm, take off, climb, land).

Bounded for ``make test`` (:data:`FUZZ_S`, 3 s); longer on demand: ``QUADPILOT_FUZZ_S=600 pytest ...``, and another
seed with ``QUADPILOT_FUZZ_SEED``.
"""

from __future__ import annotations

import contextlib
import os
import select
import socket
import time
import tty
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from fuzz_frames import FuzzFrames
from lossy_proxy import DOWN, UP, LossyProxy
from pymavlink.dialects.v20 import common as mavlink2
from stack import Stack

from groundstation.client import VehicleClient

pytestmark = pytest.mark.system
FUZZ_S = float(os.environ.get("QUADPILOT_FUZZ_S", "3"))
SEED = int(os.environ.get("QUADPILOT_FUZZ_SEED", "15"))
SETUP_SIGNING = 256


class RawPeer:
    """A raw ground station on a UDP socket (the --out target) or a pty master: send bytes, await a reply."""

    def __init__(self, sock: socket.socket | None = None, fd: int | None = None) -> None:
        self.sock, self.fd = sock, fd
        self.vehicle: Any = None  # the vehicle's address, learnt from its first datagram (UDP)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.mav = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)

    def read(self, timeout_s: float) -> list[Any]:
        src = self.sock if self.sock is not None else self.fd
        ready, _, _ = select.select([src], [], [], timeout_s)
        if not ready:
            return []
        if self.sock is not None:
            data, self.vehicle = self.sock.recvfrom(65535)
        else:
            assert self.fd is not None
            data = os.read(self.fd, 65535)
        return [m for m in (self.parser.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]

    def send(self, data: bytes) -> None:
        with contextlib.suppress(BlockingIOError, OSError):
            if self.sock is not None:
                if self.vehicle is not None:
                    self.sock.sendto(data, self.vehicle)
            else:
                assert self.fd is not None
                os.write(self.fd, data)

    def drain(self) -> None:
        while self.read(0.0):
            pass

    def answers(self, timeout_s: float = 10.0) -> bool:
        """PARAM_REQUEST_READ of a known parameter -> its PARAM_VALUE from the vehicle."""
        deadline = time.monotonic() + timeout_s
        next_send = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() >= next_send:
                self.send(self.mav.param_request_read_encode(1, 1, b"MPC_XY_CRUISE", -1).pack(self.mav))
                next_send = time.monotonic() + 0.5
            for m in self.read(0.1):
                if m.get_type() == "PARAM_VALUE" and m.get_srcSystem() == 1 and m.param_id == "MPC_XY_CRUISE":
                    return True
        return False


@pytest.fixture
def fuzzed_stack(tmp_path: Path) -> Iterator[tuple[Stack, LossyProxy, RawPeer, RawPeer]]:
    out_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    out_sock.bind(("127.0.0.1", 0))
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    stack = Stack(tmp_path, speed="10", outs=[out_sock.getsockname()[1]],
                  autopilot_args=["--serial", f"{os.ttyname(slave)}:115200"])
    proxy = None
    try:
        stack.start_sim()
        proxy = LossyProxy(("127.0.0.1", stack.sim_port))  # no loss: only the injected frames are extra
        stack.sim_port = proxy.port
        stack.start_autopilot()
        yield stack, proxy, RawPeer(sock=out_sock), RawPeer(fd=master)
    finally:
        stack.stop()
        if proxy is not None:
            proxy.close()
        out_sock.close()
        os.close(master)
        os.close(slave)


def fly(c: VehicleClient) -> None:
    """Back to a known state (the fuzz may have armed it, changed parameters), then arm, take off and land."""
    c.disarm(force=True)
    c.clear_mission()
    assert c.wait_until(lambda s: s.armed is False, 10.0)
    deadline = time.monotonic() + 60.0
    while True:  # the EKF's pre-arm checks (GPS held 10 s of sim time) may still fail after the fuzz
        try:
            c.arm()
            break
        except Exception:
            if time.monotonic() > deadline:
                raise
            c.pump(0.5)
    c.takeoff(5.0)
    assert c.wait_until(lambda s: s.position is not None and s.position.alt_rel_m > 3.0, 60.0), c.snapshot
    c.land()
    assert c.wait_until(lambda s: s.armed is False, 120.0), c.snapshot


def test_fuzz_every_endpoint_and_the_sim_link_then_the_vehicle_answers_and_flies(
        fuzzed_stack: tuple[Stack, LossyProxy, RawPeer, RawPeer]) -> None:
    stack, sim_proxy, out_peer, serial_peer = fuzzed_stack
    server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    server.setblocking(False)
    with VehicleClient(f"udpout:127.0.0.1:{stack.gcs_port}", sysid=1) as c:
        c.connect(20.0)
        defaults = {p.name: p for p in c.param_list()}
        assert out_peer.read(5.0)  # the vehicle's first datagram on the UDP out: its address
        gen = FuzzFrames(SEED)
        serial_gen = FuzzFrames(SEED + 1, exclude=frozenset({SETUP_SIGNING}))
        sent = 0
        end = time.monotonic() + FUZZ_S
        while time.monotonic() < end:  # GIVEN seeded fuzz on every endpoint and both sides of the sim link
            with contextlib.suppress(BlockingIOError, OSError):
                server.sendto(gen.next(), ("127.0.0.1", stack.gcs_port))
            out_peer.send(gen.next())
            serial_peer.send(serial_gen.next())
            sim_proxy.inject(DOWN, gen.next())  # to the autopilot, from the sim's address
            sim_proxy.inject(UP, gen.next())  # to the sim, from the autopilot's address
            sent += 5
            if sent % 50 == 0:
                out_peer.drain()
                serial_peer.drain()
        server.close()
        out_peer.drain()
        serial_peer.drain()
        # THEN both processes live, and the vehicle answers on every endpoint
        assert stack.autopilot is not None and stack.autopilot.poll() is None, stack.log_text()[-3000:]
        assert stack.sim is not None and stack.sim.poll() is None
        assert out_peer.answers() and serial_peer.answers()
        c.pump(1.0)
        for name, p in defaults.items():  # undo what valid PARAM_SETs among the fuzz changed
            got = c.param_get(name)
            if got.value != p.value:
                c.param_set(name, p.value, known=got)
        fly(c)  # AND it flies
    log = stack.log_text()
    assert "Traceback" not in log, log[-3000:]
    assert sum(gen.counts.values()) > 50 and all(v > 0 for v in gen.counts.values()), gen.counts
