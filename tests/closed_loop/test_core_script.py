"""A scripted flight (a QGC WPL mission file and a TOML script of timed commands) flown in-process: it flies
the mission to the end, and flown again with the same seed (noise and turbulence on) it gives the same replies,
bit for bit."""

from __future__ import annotations

import hashlib
import struct
from pathlib import Path

import numpy as np

from autopilot.flight.core import AutopilotCore
from autopilot.flight.modes import FlightMode
from autopilot.flight.param_table import make_param_store
from autopilot.flight.script import ScriptedStart, load_script
from autopilot.mission.items import MissionState
from autopilot.mission.plan_file import load_plan
from autopilot.model.frames import DEFAULT_HOME, geodetic_from_ned
from autopilot.model.vehicle import Airframe
from sitl.hil_frames import build_frame
from sitl.physics.plant import Plant, PlantConfig
from sitl.physics.wind import WindConfig

FRAME_USEC = 2000

SCRIPT = """
[[command]]
at_s = 0.2
action = "arm"
retry_s = 15.0

[[command]]
at_s = 1.0
action = "mission_start"

[[command]]
at_s = 1.0
action = "param"
name = "MPC_XY_CRUISE"
value = 3.0
"""


def wpl(home_alt: float) -> str:
    def line(i: int, frame: int, cmd: int, north: float, east: float, z: float, p1: float = 0.0) -> str:
        lat, lon, _ = geodetic_from_ned(DEFAULT_HOME, (north, east, 0.0))
        if cmd == 21:
            lat = lon = 0.0
        return f"{i}\t{int(i == 0)}\t{frame}\t{cmd}\t{p1}\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t{z}\t1"
    return "\n".join(["QGC WPL 110", line(0, 0, 16, 0, 0, home_alt), line(1, 3, 16, 3, 0, 3),
                      line(2, 3, 16, 3, 3, 3, p1=0.5), line(3, 3, 21, 0, 0, 0)]) + "\n"


def fly(airframe: Airframe, mission: Path, script: Path, seed: int) -> tuple[str, AutopilotCore, ScriptedStart]:
    core = AutopilotCore(airframe, make_param_store(), "fl")
    hook = ScriptedStart(core, load_plan(mission), load_script(script))
    wind = WindConfig(mean_ned_m_s=(1.0, 0.5, 0.0), turbulence="dryden", turbulence_intensity_m_s=0.5)
    plant = Plant(airframe, PlantConfig(noise=True, wind=wind), np.random.default_rng(seed))
    digest = hashlib.sha256()
    while plant.time_usec < 45_000_000:  # arming waits for the EKF (about 10.4 s)
        frame = build_frame(plant.state, plant.sensors(), DEFAULT_HOME, False)
        hook(frame)  # the scripted start: right before the step, as the autopilot's loop does
        reply = core.step(frame)
        digest.update(struct.pack("<q4dI", reply.time_usec, *reply.controls[:4], reply.mode))
        plant.step(reply.controls[:4], reply.armed, FRAME_USEC)
        if core.status().mission_state is MissionState.COMPLETE and not core.armed:
            break
    return digest.hexdigest(), core, hook


def test_scripted_mission_flies_to_the_end_and_repeats_exactly(airframe: Airframe, tmp_path: Path) -> None:
    mission = tmp_path / "square.waypoints"
    mission.write_text(wpl(DEFAULT_HOME.alt_m), encoding="utf-8")
    script = tmp_path / "start.toml"
    script.write_text(SCRIPT, encoding="utf-8")
    first, core, hook = fly(airframe, mission, script, seed=11)
    status = core.status()
    assert status.mission_state is MissionState.COMPLETE and status.mission_seq == 3
    assert not status.armed and status.mode is FlightMode.READY
    assert hook.script.finished and all(a.result.accepted for a in hook.log if a.final)
    assert hook.log[0].command.action == "arm" and any(a.time_usec == 1_000_000 for a in hook.log)
    armed_at = [a.time_usec for a in hook.log if a.command.action == "arm" and a.final]
    assert len(armed_at) == 1 and 10_000_000 < armed_at[0] < 12_000_000  # retried until the EKF was ready
    second, _, _ = fly(airframe, mission, script, seed=11)
    assert second == first
    other, _, _ = fly(airframe, mission, script, seed=12)
    assert other != first  # the turbulence does reach the replies: the comparison is not vacuous
