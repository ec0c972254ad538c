"""The error-state EKF's cost per 500 Hz frame (microseconds, amortised: propagation every frame, covariance
prediction at EKF2_PREDICT_US, baro/heading/GPS fusion at their rates), budget 15 us.

    python benchmarks/bench_estimator.py [--seconds S] [--repeat R] [--json]

The sensor stream is recorded once from a seeded in-process flight with the default (noisy) sensors: on the
ground, then a take-off and hover (:mod:`sitl.experiments.estimation`), converted to the estimator's
:class:`~autopilot.hil.sensor_adapter.SensorFrame` records; then only ``Eskf.update`` is timed over it, from a
fresh filter (alignment included), best of R repeats. A ``reference`` row times ``frames.cross`` on two 3-tuples,
to compare figures taken on differently loaded hosts.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import timeit

import numpy as np

from autopilot.estimation.eskf import Eskf
from autopilot.flight.core import AutopilotCore
from autopilot.flight.param_table import make_param_store
from autopilot.flight.script import ScriptedStart, parse_script
from autopilot.hil.sensor_adapter import SensorFrame, sensor_frame_from_sim
from autopilot.model.frames import cross
from autopilot.model.vehicle import load_airframe
from sitl.experiments.estimation import HOVER_SCRIPT
from sitl.physics.plant import PlantConfig
from sitl.runner import FrameRecord, Runner

BUDGET_US = 15.0


def record(seconds: float, seed: int = 1) -> list[SensorFrame]:
    airframe = load_airframe()
    core = AutopilotCore(airframe, make_param_store(), controller="fl")
    hook = ScriptedStart(core, None, parse_script(HOVER_SCRIPT))
    frames: list[SensorFrame] = []

    class Scripted:
        def step(self, frame):  # type: ignore[no-untyped-def]
            hook(frame)
            return core.step(frame)

    def keep(rec: FrameRecord) -> None:
        frames.append(sensor_frame_from_sim(rec.frame, rec.frame.is_reset))

    with Runner(airframe, PlantConfig(noise=True), np.random.default_rng(seed)) as runner:
        runner.run(Scripted(), seconds, on_frame=keep)
    return frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=30.0, help="simulated seconds of sensor stream")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    frames = record(args.seconds)
    home = PlantConfig().home

    def run() -> None:
        eskf = Eskf()
        update = eskf.update
        for f in frames:
            update(f, home)

    wall = min(timeit.repeat(run, number=1, repeat=args.repeat)) / len(frames) * 1e6
    cpu = min(timeit.repeat(run, number=1, repeat=args.repeat, timer=time.process_time)) / len(frames) * 1e6
    a, b = (0.1, 0.2, 0.3), (0.3, 0.2, 0.1)
    ref = min(timeit.repeat(lambda: cross(a, b), number=100000, repeat=5, timer=time.process_time)) / 100000 * 1e6
    results = {"eskf_update_us_per_frame_wall": wall, "eskf_update_us_per_frame_cpu": cpu, "frames": len(frames),
               "budget_us": BUDGET_US, "reference_cross_us_cpu": ref, "load_average_1min": os.getloadavg()[0]}
    if args.json:
        print(json.dumps(results))
        return
    print(f"{'eskf update, wall (us/frame)':32s} {wall:8.2f}   budget {BUDGET_US:.0f}  ({len(frames)} frames)")
    print(f"{'eskf update, cpu (us/frame)':32s} {cpu:8.2f}   (process time: excludes waiting for a core)")
    print(f"{'reference cross, cpu (us)':32s} {ref:8.3f}   load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
