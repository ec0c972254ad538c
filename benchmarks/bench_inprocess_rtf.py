"""In-process real-time factor: the runner (sitl.runner) flying each controller, 1 kHz physics, 500 Hz control.

Goal: >= 200x real time (PERFORMANCE_ANCHORS.md: RotorPy reaches 0.55x at 1 kHz, PX4's in-process SIH ~100x).

What is timed: :meth:`sitl.runner.Runner.run` (the whole loop: sensors, frame building, the MAVLink codec round
trip both ways, the autopilot, the plant's two RK4 substeps, the result arrays), simulated seconds divided by
wall seconds, median of ``--reps`` runs after a warm-up. The autopilot is
:class:`autopilot.flight.follower.TrajectoryFollower` flying the paper's helix (r = 1 m, 0.5 rad/s, 0.1 m/s climb) with
each controller, and :class:`autopilot.flight.core.AutopilotCore` (the whole flight stack: modes, guidance, battery)
holding a hover after a scripted take-off; and, as the floor, no autopilot at all (fixed hover commands: the
plant, the frames, the codec and the runner only). Sensor noise on. Each with and without the codec round trip.

Then a per-frame profile (us per frame) of the same loop taken apart, stage by stage, as the runner does it:
plant sensors (the readings and the true state), building the frame's field values (:mod:`sitl.hil_frames`),
the codec (encode + decode of the frame, and of the reply), state estimate, trajectory, controller, mixer,
plant step; each stage timed with ``perf_counter_ns`` around it (about 0.1 us of timer cost per stage). The
stages run back to back with nothing else in between, so they cost less than inside the whole loop (where
each stage finds less of its code and data in the CPU caches): the "RTF bound" is an upper bound.

    python benchmarks/bench_inprocess_rtf.py [--seconds S] [--reps R]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from autopilot.control import CONTROLLER_NAMES, make_controller  # noqa: E402
from autopilot.control.mixer import Mixer  # noqa: E402
from autopilot.estimation.base import TruthEstimator  # noqa: E402
from autopilot.flight.core import AutopilotCore  # noqa: E402
from autopilot.flight.follower import TrajectoryFollower  # noqa: E402
from autopilot.flight.param_table import make_param_store  # noqa: E402
from autopilot.flight.script import ScriptedStart, parse_script  # noqa: E402
from autopilot.guidance.trajectory import Helix  # noqa: E402
from autopilot.hil.codec import (  # noqa: E402
    DecodeStats,
    decode,
    encode_hil_actuator_controls,
    encode_hil_gps,
    encode_hil_sensor_values,
    encode_hil_state_quaternion_values,
)
from autopilot.hil.records import HilActuatorControls, HilGps, HilSensor, HilStateQuaternion, SimFrame  # noqa: E402
from autopilot.hil.sensor_adapter import sensor_frame_from_sim  # noqa: E402
from autopilot.model.types import NO_SATURATION  # noqa: E402
from autopilot.model.vehicle import Airframe, load_airframe  # noqa: E402
from sitl.hil_frames import gps_message, sensor_values, state_values  # noqa: E402
from sitl.physics.plant import Plant, PlantConfig  # noqa: E402
from sitl.runner import Autopilot, Runner, ScriptedCore  # noqa: E402

HELIX = Helix((0.0, 0.0, -5.0), 1.0, 0.1, 0.5, 1e6, ramp_in_s=2.0)
TAKEOFF = """
[[command]]
at_s = 0.1
action = "arm"
[[command]]
at_s = 0.2
action = "takeoff"
alt_m = 3.0
"""
FRAME_USEC = 2000


_TRUTH = TruthEstimator()


def helix_config(airframe: Airframe) -> PlantConfig:
    return PlantConfig(initial_pos_ned_m=HELIX.start_pos_ned_m,
                       initial_motor_speeds_rad_s=(airframe.hover_speed_rad_s,) * 4)


class FixedCommands:
    """No autopilot: the hover command on every motor (the floor: plant, frames, codec, runner)."""

    def __init__(self, command: float) -> None:
        self.controls = (command,) * 4 + (0.0,) * 12

    def step(self, frame: SimFrame) -> HilActuatorControls:
        return HilActuatorControls(frame.time_usec, self.controls, 129, 1)


def make_autopilot(airframe: Airframe, which: str) -> tuple[Autopilot, PlantConfig]:
    if which == "none":
        return FixedCommands(airframe.hover_command), helix_config(airframe)
    if which == "core":
        core = AutopilotCore(airframe, make_param_store(), "fl")
        return ScriptedCore(core, ScriptedStart(core, None, parse_script(TAKEOFF))), PlantConfig()
    config = helix_config(airframe)
    return TrajectoryFollower(airframe, make_param_store(), which, HELIX, origin=config.home), config


def rtf(airframe: Airframe, which: str, seconds: float, reps: int, codec: bool) -> tuple[float, float, float]:
    """(median wall-clock RTF, us per frame, median CPU-time RTF of this process)."""
    walls, cpus = [], []
    for rep in range(reps + 1):
        ap, config = make_autopilot(airframe, which)
        runner = Runner(airframe, config, np.random.default_rng(rep), codec=codec)
        t0, c0 = time.perf_counter(), time.process_time()
        runner.run(ap, seconds)
        if rep:  # the first is a warm-up
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
    wall = statistics.median(walls)
    return seconds / wall, wall / (seconds * 1e6 / FRAME_USEC) * 1e6, seconds / statistics.median(cpus)


def profile(airframe: Airframe, controller: str, seconds: float) -> dict[str, float]:
    """us per frame of each stage of the runner + follower loop, taken apart (see the module docstring)."""
    config = helix_config(airframe)
    plant = Plant(airframe, config, np.random.default_rng(0))
    params = make_param_store()
    ctrl = make_controller(controller, params, airframe)
    mixer = Mixer(airframe, params)
    home = config.home
    acc: dict[str, int] = dict.fromkeys(("plant sensors", "build frame", "codec: frame out", "state estimate",
                                         "trajectory", "controller", "mixer", "codec: reply back", "plant step"), 0)
    clock = time.perf_counter_ns
    stats = DecodeStats()
    saturation = NO_SATURATION
    seq = 0
    frames = int(seconds * 1e6 / FRAME_USEC)
    for _ in range(frames):
        t0 = clock()
        readings = plant.sensors()
        t1 = clock()
        sensor_v = sensor_values(readings, False)
        state_v = state_values(plant.state, readings.time_usec, home)
        gps_m = gps_message(readings.gps) if readings.gps is not None else None
        t2 = clock()
        data = (encode_hil_sensor_values(sensor_v, seq, 1, 200)
                + encode_hil_state_quaternion_values(state_v, seq, 1, 200))
        if gps_m is not None:
            data += encode_hil_gps(gps_m, seq, 1, 200)
        msgs = decode(data, stats)
        sensor, state_msg = msgs[0], msgs[1]
        assert isinstance(sensor, HilSensor) and isinstance(state_msg, HilStateQuaternion)
        gps = msgs[2] if len(msgs) > 2 and isinstance(msgs[2], HilGps) else None
        frame = SimFrame(sensor, state_msg, gps)
        t3 = clock()
        state = _TRUTH.update(sensor_frame_from_sim(frame, False), home)
        t4 = clock()
        sp = HELIX.sample(state.time_s)
        t5 = clock()
        wrench = ctrl.update(state, sp, FRAME_USEC * 1e-6, saturation)
        t6 = clock()
        out = mixer.mix(wrench)
        saturation = out.saturation
        t7 = clock()
        reply = HilActuatorControls(frame.time_usec, out.commands + (0.0,) * 12, 129, 1)
        back = decode(encode_hil_actuator_controls(reply, seq, 1, 1), stats)[0]
        assert isinstance(back, HilActuatorControls)
        t8 = clock()
        plant.step(back.controls[:4], True, FRAME_USEC)
        t9 = clock()
        seq = (seq + 1) & 0xFF
        for name, a, b in (("plant sensors", t0, t1), ("build frame", t1, t2), ("codec: frame out", t2, t3),
                           ("state estimate", t3, t4), ("trajectory", t4, t5), ("controller", t5, t6),
                           ("mixer", t6, t7), ("codec: reply back", t7, t8), ("plant step", t8, t9)):
            acc[name] += b - a
    return {name: ns / frames / 1000.0 for name, ns in acc.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run (default 10)")
    ap.add_argument("--reps", type=int, default=3, help="timed runs per case, after one warm-up (default 3)")
    args = ap.parse_args()
    airframe = load_airframe()
    print(f"in-process RTF, {args.seconds:g} s simulated per run, median of {args.reps} (after a warm-up); "
          f"physics 1 kHz, frames 500 Hz, sensor noise on")
    print("(RTF = simulated s / wall s; 'cpu' = the same over this process's CPU time, less sensitive to a busy "
          "machine)")
    print(f"{'autopilot':<28} {'RTF codec':>10} {'us/frame':>9} {'cpu':>6} {'RTF no codec':>13} {'us/frame':>9} "
          f"{'cpu':>6} {'codec cost us':>14}")
    cases: list[tuple[str, str]] = ([("no autopilot (fixed cmds)", "none")]
                                     + [(f"follower + {c}", c) for c in CONTROLLER_NAMES]
                                     + [("core (takeoff, hold), fl", "core")])
    for label, which in cases:
        r_c, us_c, cpu_c = rtf(airframe, which, args.seconds, args.reps, codec=True)
        r_n, us_n, cpu_n = rtf(airframe, which, args.seconds, args.reps, codec=False)
        print(f"{label:<28} {r_c:9.0f}x {us_c:9.1f} {cpu_c:5.0f}x {r_n:12.0f}x {us_n:9.1f} {cpu_n:5.0f}x "
              f"{us_c - us_n:14.1f}")
    print()
    print("per-frame profile (us per 2 ms frame), the loop taken apart; follower stages with each controller")
    profiles: dict[str, dict[str, float]] = {c: profile(airframe, c, args.seconds) for c in CONTROLLER_NAMES}
    names = list(next(iter(profiles.values())))
    print(f"{'stage':<20}" + "".join(f"{c:>12}" for c in CONTROLLER_NAMES))
    for name in names:
        print(f"{name:<20}" + "".join(f"{profiles[c][name]:12.1f}" for c in CONTROLLER_NAMES))
    print(f"{'sum':<20}" + "".join(f"{sum(profiles[c].values()):12.1f}" for c in CONTROLLER_NAMES))
    best: Callable[[str], float] = lambda c: 2000.0 / sum(profiles[c].values())  # noqa: E731
    print(f"{'RTF bound (stages)':<20}" + "".join(f"{best(c):11.0f}x" for c in CONTROLLER_NAMES))


if __name__ == "__main__":
    main()
