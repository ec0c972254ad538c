"""Determinism: a mission flown over UDP lockstep gives the same flight log as the same mission in-process.

Over UDP: ``python -m sitl --speed max --seed S --log udp.csv --max-time T`` against ``python -m autopilot
--mission F --script S`` (the scripted start: commands at set simulated times, no ground station).
In-process: :func:`sitl.runner.run_in_process` with the same airframe, plant configuration, seed, mission,
script and duration. The two per-frame logs must be identical, byte for byte (ARCHITECTURE.md, Time).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from stack import Stack

runner = pytest.importorskip("sitl.runner")

SEED = 7
DURATION_S = 36.0  # arming waits for the EKF (about 10.4 s), then the mission
MISSION = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.000000\t1
1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t4.000000\t1
2\t0\t3\t16\t0\t0\t0\t0\t47.397800\t8.545594\t4.000000\t1
3\t0\t3\t16\t0\t0\t0\t0\t47.397800\t8.545680\t5.000000\t1
4\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1
"""
SCRIPT = """
[[command]]
at_s = 0.5
action = "mission_start"

[[command]]
at_s = 1.0
action = "arm"
retry_s = 15.0
"""


def test_udp_lockstep_flight_log_equals_in_process(tmp_path: Path) -> None:
    from autopilot.model.frames import DEFAULT_HOME
    from autopilot.model.vehicle import load_airframe
    from sitl.physics.plant import PlantConfig, WindConfig

    mission, script = tmp_path / "m.waypoints", tmp_path / "s.toml"
    mission.write_text(MISSION)
    script.write_text(SCRIPT)
    udp_log, local_log = tmp_path / "udp.csv", tmp_path / "inproc.csv"

    stack = Stack(tmp_path / "stack", speed="max",
                  sim_args=["--seed", str(SEED), "--log", str(udp_log), "--max-time", str(DURATION_S)],
                  autopilot_args=["--mission", str(mission), "--script", str(script)])
    with stack:
        assert stack.sim is not None
        try:
            stack.sim.wait(timeout=300.0)  # the simulator stops itself at --max-time
        except subprocess.TimeoutExpired:
            pytest.fail(f"the simulator did not reach --max-time:\n{stack.sim_log.read_text()[-2000:]}")
        assert "Mission complete" in stack.log_text(), stack.log_text()[-3000:]

    # the plant configuration `python -m sitl` builds from its defaults (no wind, noise on, 1 kHz physics)
    plant_config = PlantConfig(physics_rate_hz=1000.0, noise=True, wind=WindConfig(), home=DEFAULT_HOME)
    runner.run_in_process(load_airframe(), plant_config, SEED, "fl", DURATION_S, mission_file=mission,
                          script_file=script, log_path=local_log)

    udp_rows = udp_log.read_text().splitlines()
    local_rows = local_log.read_text().splitlines()
    assert len(udp_rows) > DURATION_S * 400, "the UDP flight log is too short"
    first_diff = next((i for i, (a, b) in enumerate(zip(udp_rows, local_rows, strict=False)) if a != b), None)
    assert first_diff is None, f"logs differ from row {first_diff}:\nUDP:    {udp_rows[first_diff]}\n" \
                               f"local:  {local_rows[first_diff]}"
    assert len(udp_rows) == len(local_rows)
    # the flight did something: it climbed (down < -3 m at some point)
    header = udp_rows[0].split(",")
    down = header.index("pos_d_m")
    assert min(float(r.split(",")[down]) for r in udp_rows[1:]) < -3.0
