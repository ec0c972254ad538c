"""Isolation of ``groundstation launch`` (issue 15, item 6): a taken port fails at once with the port named, and a
vehicle is declared ready only when its own children hold their ports and its HEARTBEAT comes from there.

Another stack is really running beside the launch (``python -m sitl`` and ``python -m autopilot`` started by
:class:`stack.Stack` on free ports); the launcher is told to use its ports.
"""

from __future__ import annotations

import os
import socket
import time
from pathlib import Path

import pytest
from stack import Stack

from groundstation.launcher import LaunchConfig, LaunchError, free_port_base, holds_udp_port, udp_port_holder
from groundstation.launcher import Stack as Launch

pytestmark = pytest.mark.system


def config(tmp_path: Path, sim_port: int, gcs_port: int) -> LaunchConfig:
    return LaunchConfig(speed="5", sim_port_base=sim_port, gcs_port_base=gcs_port, default_outs=False,
                        log_dir=tmp_path / "launch", ready_timeout_s=60.0)


def test_a_taken_sim_port_fails_at_once_naming_the_port_and_its_holder(tmp_path: Path) -> None:
    with Stack(tmp_path / "other", speed="5") as other:  # GIVEN another stack already running
        launch = Launch(config(tmp_path, other.sim_port, free_port_base()))
        t0 = time.monotonic()
        with pytest.raises(LaunchError) as err:  # WHEN a launch wants its sim port
            launch.start()
        elapsed = time.monotonic() - t0
        launch.stop()
    assert f"UDP port {other.sim_port} (instance 0's sim) is already in use" in str(err.value)
    assert "python -m sitl" in str(err.value)  # THEN the port and the process holding it are named
    assert launch.children == [] and elapsed < 10.0  # AND nothing was started


def test_a_taken_server_port_fails_at_once_naming_the_port(tmp_path: Path) -> None:
    with Stack(tmp_path / "other", speed="5") as other:
        launch = Launch(config(tmp_path, free_port_base(), other.gcs_port))
        with pytest.raises(LaunchError, match=f"UDP port {other.gcs_port} \\(instance 0's autopilot server\\)"):
            launch.start()
        launch.stop()
    assert launch.children == []


def test_ready_means_our_own_children_hold_the_ports_while_another_stack_runs(tmp_path: Path) -> None:
    with Stack(tmp_path / "other", speed="5") as other:
        cfg = config(tmp_path, free_port_base(), free_port_base())
        with Launch(cfg) as launch:
            launch.wait_ready()
            ports = cfg.ports(0)
            # THEN the vehicle that answered is ours: our sitl and autopilot hold their ports, the other's don't
            assert holds_udp_port(launch.child("sitl", 0).process.pid, ports.sim_port) is True
            assert holds_udp_port(launch.child("autopilot", 0).process.pid, ports.gcs_port) is True
            assert other.autopilot is not None
            assert holds_udp_port(other.autopilot.pid, ports.gcs_port) is False


def test_the_holder_of_a_port_is_found() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
        assert holds_udp_port(os.getpid(), port) is True
        assert f"by pid {os.getpid()}" in udp_port_holder(port)
    assert holds_udp_port(os.getpid(), port) is False
