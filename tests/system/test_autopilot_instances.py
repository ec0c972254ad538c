"""Instance numbering (ARCHITECTURE.md): ``--instance N`` gives system id N+1 and the UDP server port 5760+10N;
two instances run side by side without a port collision, each flying its own simulator."""

from __future__ import annotations

import re
import socket
import subprocess
from pathlib import Path

import pytest
from stack import PYTHON, ROOT, GcsClient, Stack, stop_process, wait_for_log

INSTANCES = (7, 8)  # server ports 5830 and 5840: unlikely to be taken by anything else on a test machine


def port_free(port: int) -> bool:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def test_two_instances_default_server_ports_and_system_ids(tmp_path: Path) -> None:
    ports = [5760 + 10 * n for n in INSTANCES]
    if not all(port_free(p) for p in ports):
        pytest.skip(f"default instance ports {ports} are in use on this machine")
    stacks = [Stack(tmp_path / f"sim{n}", speed="5", instance=n) for n in INSTANCES]
    procs: list[subprocess.Popen[bytes]] = []
    try:
        for st in stacks:
            st.start_sim()
        for n, st in zip(INSTANCES, stacks, strict=True):
            log = tmp_path / f"autopilot{n}.log"
            with open(log, "wb") as f:
                procs.append(subprocess.Popen(
                    [PYTHON, "-m", "autopilot", "--instance", str(n), "--sim", f"127.0.0.1:{st.sim_port}",
                     "--no-default-outs"], stdout=f, stderr=subprocess.STDOUT, cwd=ROOT))
            m = wait_for_log(log, re.compile(r"MAVLink endpoint udp-server:127\.0\.0\.1:(\d+)"), 30.0, procs[-1])
            assert int(m.group(1)) == 5760 + 10 * n
            wait_for_log(log, re.compile("first frame"), 30.0, procs[-1])
        for n in INSTANCES:
            with GcsClient(f"udpout:127.0.0.1:{5760 + 10 * n}", target_system=n + 1) as c:
                hb = c.wait_heartbeat()
                assert hb is not None and hb.get_srcSystem() == n + 1
    finally:
        for p in procs:
            stop_process(p)
        for st in stacks:
            st.stop()
