"""Min-snap generation time for 5, 20, 50 and 500 waypoints, the cost of one sample() call, and corners.

Waypoints: a seeded random walk with steps of 0.5-1.5 m; limits 2 m/s, 3 m/s^2. Build time is the median of
``--reps`` builds of ``MinSnapTrajectory.through`` (validation, time allocation, banded solve, limit search
and time scaling, the sampling tables), after one warm-up, for the plain min-snap (``max_deviation_m=None``) and
the corner-aware one (``max_deviation_m=0.5``, :mod:`autopilot.guidance.trajectory.corners`). The goal is 50
waypoints in
<= 10 ms (RotorPy's cvxopt-based generator takes 160-225 ms on these machines).

Corners: for a 5 m square, a 20 m square, a lawnmower survey (6 lanes of 30 m, 5 m apart) and a figure-eight
(24 points on a 10 m lemniscate of Gerono), at 2 and 5 m/s with 2 m/s^2, the largest distance from the polyline
through the waypoints (dense sampling) and the total time, plain (before) and with a 0.5 m bound (after).

    python benchmarks/bench_minsnap.py [--reps 30] [--seed 1] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

import numpy as np

from autopilot.guidance.trajectory import Helix, MinSnapTrajectory, PaperWaypointTrajectory, Trajectory

BOUND_M = 0.5
CORNER_ACC_M_S2 = 2.0


def random_waypoints(rng: np.random.Generator, count: int) -> list[tuple[float, float, float]]:
    pts = [np.zeros(3)]
    for _ in range(count - 1):
        d = rng.normal(size=3)
        pts.append(pts[-1] + d / np.linalg.norm(d) * rng.uniform(0.5, 1.5))
    return [(float(p[0]), float(p[1]), float(p[2])) for p in pts]


def corner_paths() -> dict[str, list[tuple[float, float, float]]]:
    """The corner scenarios (NED, m), at 3-10 m altitude."""
    lawn: list[tuple[float, float, float]] = []
    for k in range(6):
        lane = [(0.0, 5.0 * k, -10.0), (30.0, 5.0 * k, -10.0)]
        lawn += lane if k % 2 == 0 else lane[::-1]
    eight = [(10.0 * math.sin(s), 10.0 * math.sin(s) * math.cos(s), -5.0)
             for s in (2.0 * math.pi * k / 24 for k in range(25))]
    return {
        "square 5 m": [(0.0, 0.0, -3.0), (5.0, 0.0, -3.0), (5.0, 5.0, -3.0), (0.0, 5.0, -3.0), (0.0, 0.0, -3.0)],
        "square 20 m": [(0.0, 0.0, -3.0), (20.0, 0.0, -3.0), (20.0, 20.0, -3.0), (0.0, 20.0, -3.0), (0.0, 0.0, -3.0)],
        "lawnmower": lawn,
        "figure-eight": eight,
    }


def polyline_deviation_m(traj: MinSnapTrajectory, pts: list[tuple[float, float, float]],
                         per_segment: int = 200) -> float:
    """Largest distance (m) from the polyline ``pts`` over ``per_segment`` samples of every polynomial segment."""
    breaks = np.asarray(traj.breaks_s)
    coeffs = traj.pos_coeffs
    u = np.linspace(0.0, 1.0, per_segment)
    tau = np.diff(breaks)[:, None] * u[None, :]
    samples = np.matmul(coeffs, tau[:, None, :] ** np.arange(8)[None, :, None])  # (N, 3, S)
    p = samples.transpose(0, 2, 1).reshape(-1, 3)
    a = np.asarray(pts[:-1])
    d = np.asarray(pts[1:]) - a
    best = np.full(len(p), np.inf)
    for ai, di in zip(a, d, strict=True):
        w = np.clip((p - ai) @ di / (di @ di), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - ai - w[:, None] * di, axis=1))
    return float(best.max())


def build_ms(waypoints: list[tuple[float, float, float]], reps: int, yaws: bool, bound: float | None) -> float:
    yaw_list = [0.1 * i for i in range(len(waypoints))] if yaws else None
    MinSnapTrajectory.through(waypoints, 2.0, 3.0, yaws=yaw_list, max_deviation_m=bound)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        MinSnapTrajectory.through(waypoints, 2.0, 3.0, yaws=yaw_list, max_deviation_m=bound)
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


def corner_figures() -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    for name, pts in corner_paths().items():
        for speed in (2.0, 5.0):
            plain = MinSnapTrajectory.through(pts, speed, CORNER_ACC_M_S2)
            bounded = MinSnapTrajectory.through(pts, speed, CORNER_ACC_M_S2, max_deviation_m=BOUND_M)
            v, a = bounded.limits()
            out[f"{name} @ {speed:g} m/s"] = {
                "before_deviation_m": polyline_deviation_m(plain, pts),
                "before_time_s": plain.duration_s,
                "after_deviation_m": polyline_deviation_m(bounded, pts),
                "after_time_s": bounded.duration_s,
                "after_max_speed_m_s": v,
                "after_max_acc_m_s2": a,
                "after_stops": float(sum(bounded.stops)),
            }
    return out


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
        results[f"minsnap_build_ms_{n}"] = build_ms(pts, reps, False, None)
        results[f"minsnap_build_ms_{n}_with_yaw"] = build_ms(pts, reps, True, None)
        results[f"corner_build_ms_{n}"] = build_ms(pts, reps, False, BOUND_M)
        results[f"corner_build_ms_{n}_with_yaw"] = build_ms(pts, reps, True, BOUND_M)
    traj50 = MinSnapTrajectory.through(sets[50], 2.0, 3.0, yaws=[0.1 * i for i in range(50)])
    results["minsnap_sample_us"] = sample_us(traj50)
    results["paper_sample_us"] = sample_us(PaperWaypointTrajectory(sets[50], 2.0, 3.0))
    results["helix_sample_us"] = sample_us(Helix((0.0, 0.0, -2.0), 1.0, 0.2, 1.0, 60.0, ramp_in_s=3.0))
    corners = corner_figures()
    if args.json:
        print(json.dumps({"timing": results, "corners": corners}, indent=1))
        return
    print(f"min-snap build, median of {args.reps} reps ({reps_500} for 500 waypoints), limits 2 m/s, 3 m/s^2")
    print("                     plain      plain+yaw   corner-aware (0.5 m)   +yaw")
    for n in sets:
        plain, plain_yaw = results[f"minsnap_build_ms_{n}"], results[f"minsnap_build_ms_{n}_with_yaw"]
        corner, corner_yaw = results[f"corner_build_ms_{n}"], results[f"corner_build_ms_{n}_with_yaw"]
        print(f"  {n:4d} waypoints: {plain:8.2f} ms {plain_yaw:8.2f} ms {corner:12.2f} ms {corner_yaw:12.2f} ms")
    print("sample() cost per call (200000 calls over the trajectory)")
    print(f"  min-snap (50 waypoints, yaw): {results['minsnap_sample_us']:.2f} us")
    print(f"  paper waypoints (50):         {results['paper_sample_us']:.2f} us")
    print(f"  helix (ramped):               {results['helix_sample_us']:.2f} us")
    print(f"corners: max distance from the polyline and total time, {CORNER_ACC_M_S2:g} m/s^2; "
          f"before = plain min-snap, after = bound {BOUND_M:g} m")
    print("                            before: deviation   time  |  after: deviation   time   (max speed, acc, stops)")
    for name, r in corners.items():
        print(
            f"  {name:24s} {r['before_deviation_m']:9.2f} m {r['before_time_s']:7.1f} s |"
            f" {r['after_deviation_m']:9.2f} m {r['after_time_s']:7.1f} s"
            f"   ({r['after_max_speed_m_s']:.2f} m/s, {r['after_max_acc_m_s2']:.2f} m/s^2, {r['after_stops']:.0f})"
        )


if __name__ == "__main__":
    main()
