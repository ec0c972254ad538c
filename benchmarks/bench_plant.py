"""Plant step cost in-process: microseconds per 1 kHz physics step (a figure, not a test).

Runs the plant in hover-like flight (motors at hover speed, slightly uneven commands changed every
frame, so the motor lag, all loads and the full RK4 are exercised), in 500 Hz frames of two physics
steps, and prints the median over repetitions of the mean cost per physics step. Times are this
process's CPU time (``time.process_time``), so other load on the machine inflates them less than it
would wall-clock time; the first repetition is a discarded warm-up.

- ``no wind, no noise``: dynamics only (the fast path: rotor aero effects off);
- ``wind + turbulence, noise``: Dryden turbulence and a gust every physics step, sensors every frame;
- ``aero effects on``: ground effect, inflow and flapping on (the per-rotor path of :mod:`sitl.physics.aero`);
- the pieces: one RK4 step alone (both paths), one derivative, one wind update.

Usage: ``python benchmarks/bench_plant.py [--steps 20000] [--reps 5]``
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from autopilot.model.vehicle import AERO_EFFECTS, load_airframe
from sitl.physics.dynamics import DynamicsParams, QuadDynamics
from sitl.physics.plant import Gust, Plant, PlantConfig, WindConfig
from sitl.physics.wind import WindModel

FRAME_USEC = 2000


def bench_plant(config: PlantConfig, steps: int, reps: int, with_sensors: bool) -> float:
    airframe = load_airframe()
    frames = steps // 2
    c = airframe.hover_command
    commands = [[c * (1.0 + 0.002 * ((k % 7) - 3)), c, c * (1.0 - 0.001 * (k % 5)), c] for k in range(frames)]
    results = []
    for _ in range(reps + 1):  # the first repetition warms up and is discarded
        plant = Plant(airframe, config, np.random.default_rng(1))
        t0 = time.process_time()
        for cmd in commands:
            plant.step(cmd, True, FRAME_USEC)
            if with_sensors:
                plant.sensors()
        results.append((time.process_time() - t0) / (2 * frames) * 1e6)
    return statistics.median(results[1:])


def bench_pieces(n: int, reps: int) -> dict[str, float]:
    airframe = load_airframe()
    dyn = QuadDynamics(DynamicsParams.from_airframe(airframe, rotor_aero=airframe.rotor_aero.with_effects(())))
    aero = QuadDynamics(DynamicsParams.from_airframe(airframe,
                                                     rotor_aero=airframe.rotor_aero.with_effects(AERO_EFFECTS)))
    w = airframe.hover_speed_rad_s
    s = (0.0, 0.0, -10.0, 0.5, -0.2, 0.1, 0.999, 0.01, -0.02, 0.03, 0.1, -0.2, 0.05)
    coefs = dyn.load_coefficients((w, w, w, w), (w * 1.01, w, w * 0.99, w))
    loads = dyn.loads_at(coefs, 0.97)
    aero_loads = aero.loads_at(aero.load_coefficients((w, w, w, w), (w * 1.01, w, w * 0.99, w)), 0.97)
    wind = (1.0, 2.0, 0.0)
    wm = WindModel(WindConfig(mean_ned_m_s=(3.0, 0.0, 0.0), turbulence="dryden", turbulence_intensity_m_s=1.0),
                   np.random.default_rng(0))
    out = {}
    cases = {
        "rk4_step": lambda: dyn.rk4_step(s, loads, loads, loads, wind, 0.001),
        "rk4_step (aero path)": lambda: aero.rk4_step(s, aero_loads, aero_loads, aero_loads, wind, 0.001),
        "derivative": lambda: dyn.derivative(s, loads, 1.0, 2.0, 0.0),
        "loads_at": lambda: dyn.loads_at(coefs, 0.97),
        "wind.update (dryden)": lambda: wm.update(1.0, 0.001, 10.0, (0.0, 0.0, 0.0)),
    }
    for name, fn in cases.items():
        times = []
        for _ in range(reps + 1):
            t0 = time.process_time()
            for _ in range(n):
                fn()
            times.append((time.process_time() - t0) / n * 1e6)
        out[name] = statistics.median(times[1:])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20_000, help="physics steps per repetition (default 20000)")
    ap.add_argument("--reps", type=int, default=5, help="repetitions; the median is reported (default 5)")
    args = ap.parse_args()
    airframe = load_airframe()
    w = airframe.hover_speed_rad_s
    air = dict(initial_pos_ned_m=(0.0, 0.0, -50.0), initial_motor_speeds_rad_s=(w, w, w, w), aero_effects=())
    calm = PlantConfig(noise=False, **air)  # type: ignore[arg-type]
    windy = PlantConfig(noise=True, wind=WindConfig(mean_ned_m_s=(4.0, 1.0, 0.0), turbulence="dryden",
                                                    turbulence_intensity_m_s=1.0,
                                                    gusts=(Gust(0.0, 100.0, (1.0, 0.0, 0.0)),)), **air)  # type: ignore[arg-type]
    print(f"plant, 1 kHz physics in 500 Hz frames, {args.steps} steps x {args.reps} reps (median of means)")
    print(f"  no wind, no noise:            {bench_plant(calm, args.steps, args.reps, False):7.2f} us/physics step")
    noisy = PlantConfig(noise=True, **air)  # type: ignore[arg-type]
    print(f"  no wind, noise + sensors:     {bench_plant(noisy, args.steps, args.reps, True):7.2f}"
          " us/physics step (sensors once per frame)")
    print(f"  wind + turbulence + gust, noise + sensors: {bench_plant(windy, args.steps, args.reps, True):7.2f}"
          " us/physics step")
    aero = PlantConfig(noise=False, **{**air, "aero_effects": AERO_EFFECTS})  # type: ignore[arg-type]
    print(f"  aero effects on, no wind, no noise: {bench_plant(aero, args.steps, args.reps, False):7.2f}"
          " us/physics step")
    print("pieces (us per call):")
    for name, us in bench_pieces(args.steps, args.reps).items():
        print(f"  {name:22s} {us:7.2f}")


if __name__ == "__main__":
    main()
