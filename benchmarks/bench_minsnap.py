"""Min-snap generation time for 5, 20, 50 and 500 waypoints, and the cost of one sample() call.

Waypoints: a seeded random walk with steps of 0.5-1.5 m; limits 2 m/s, 3 m/s^2. Build time is the median of
``--reps`` builds of ``MinSnapTrajectory.through`` (validation, time allocation, banded solve, limit search
and time scaling, the sampling tables), after one warm-up. The goal is 50 waypoints in <= 10 ms (RotorPy's
cvxopt-based generator takes 160-225 ms on these machines).

    python benchmarks/bench_minsnap.py [--reps 30] [--seed 1] [--json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from autopilot.trajectory import Helix, MinSnapTrajectory, PaperWaypointTrajectory, Trajectory


def random_waypoints(rng: np.random.Generator, count: int) -> list[tuple[float, float, float]]:
    pts = [np.zeros(3)]
    for _ in range(count - 1):
        d = rng.normal(size=3)
        pts.append(pts[-1] + d / np.linalg.norm(d) * rng.uniform(0.5, 1.5))
    return [(float(p[0]), float(p[1]), float(p[2])) for p in pts]


def build_ms(waypoints: list[tuple[float, float, float]], reps: int, yaws: bool) -> float:
    yaw_list = [0.1 * i for i in range(len(waypoints))] if yaws else None
    MinSnapTrajectory.through(waypoints, 2.0, 3.0, yaws=yaw_list)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        MinSnapTrajectory.through(waypoints, 2.0, 3.0, yaws=yaw_list)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def sample_us(traj: Trajectory, calls: int = 200_000) -> float:
    dt = traj.duration_s / calls
    ts = [k * dt for k in range(calls)]
    sample = traj.sample
    t0 = time.perf_counter()
    for t in ts:
        sample(t)
    return (time.perf_counter() - t0) / calls * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=30)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    results: dict[str, float] = {}
    sets = {n: random_waypoints(rng, n) for n in (5, 20, 50, 500)}
    reps_500 = max(5, args.reps // 3)
    for n, pts in sets.items():
        reps = args.reps if n < 500 else reps_500
        results[f"minsnap_build_ms_{n}"] = build_ms(pts, reps, False)
        results[f"minsnap_build_ms_{n}_with_yaw"] = build_ms(pts, reps, True)
    traj50 = MinSnapTrajectory.through(sets[50], 2.0, 3.0, yaws=[0.1 * i for i in range(50)])
    results["minsnap_sample_us"] = sample_us(traj50)
    results["paper_sample_us"] = sample_us(PaperWaypointTrajectory(sets[50], 2.0, 3.0))
    results["helix_sample_us"] = sample_us(Helix((0.0, 0.0, -2.0), 1.0, 0.2, 1.0, 60.0, ramp_in_s=3.0))
    if args.json:
        print(json.dumps(results, indent=1))
        return
    print(f"min-snap build, median of {args.reps} reps ({reps_500} for 500 waypoints), limits 2 m/s, 3 m/s^2")
    for n in sets:
        print(
            f"  {n:4d} waypoints: {results[f'minsnap_build_ms_{n}']:8.2f} ms   "
            f"with per-waypoint yaw: {results[f'minsnap_build_ms_{n}_with_yaw']:8.2f} ms"
        )
    print("sample() cost per call (200000 calls over the trajectory)")
    print(f"  min-snap (50 waypoints, yaw): {results['minsnap_sample_us']:.2f} us")
    print(f"  paper waypoints (50):         {results['paper_sample_us']:.2f} us")
    print(f"  helix (ramped):               {results['helix_sample_us']:.2f} us")


if __name__ == "__main__":
    main()
