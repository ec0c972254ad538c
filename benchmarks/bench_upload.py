"""Benchmark: upload a 500-waypoint mission through the CLI on loopback, process start-up included.

Starts ``python -m sitl`` and ``python -m autopilot`` (the launcher, free ports), writes a 500-waypoint QGC WPL
file (a lawnmower over 50 m x 50 m at 5 m), then times ``python -m groundstation --connect URL mission upload
FILE`` as a subprocess, several times, and prints the figures: goal <= 1.5 s per upload (issue 5). Also printed:
the CLI's start-up alone (``mission check FILE``: parse the same file, no network) so the protocol's share shows.

    python benchmarks/bench_upload.py [--waypoints 500] [--repeats 5] [--speed 1]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from groundstation.launcher import LaunchConfig, Stack, free_port_base
from groundstation.missionfile import HomePosition, Mission, MissionItem, format_wpl, same_items

HOME = HomePosition(47.397742, 8.545594, 488.0)
GOAL_S = 1.5


def lawnmower(n: int) -> Mission:
    """``n`` waypoints on a lawnmower pattern within 50 m of home, 5 m above it (relative frame)."""
    per_lane = 10
    items = []
    for k in range(n):
        lane, j = divmod(k, per_lane)
        col = j if lane % 2 == 0 else per_lane - 1 - j
        north_m = (lane % 10) * 5.0
        east_m = col * 5.0
        items.append(MissionItem(command=16, frame=3, x=round(HOME.lat_deg + north_m / 111_200.0, 7),
                                 y=round(HOME.lon_deg + east_m / 75_500.0, 7), z=5.0, param2=1.0))
    return Mission(items=tuple(items), home=HOME)


def timed(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr}")
    return dt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--waypoints", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--speed", default="1", help="sim speed of the stack (default 1: real time)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"mission{args.waypoints}.waypoints"
        mission = lawnmower(args.waypoints)
        path.write_text(format_wpl(mission))
        config = LaunchConfig(speed=args.speed, sim_port_base=free_port_base(), gcs_port_base=free_port_base(),
                              default_outs=False, log_dir=Path(tmp) / "logs", ready_timeout_s=60.0)
        url = config.ports(0).gcs_url
        gcs = [sys.executable, "-m", "groundstation", "--connect", url]
        with Stack(config) as stack:
            stack.wait_ready()
            startup = [timed([sys.executable, "-m", "groundstation", "mission", "check", str(path)])
                       for _ in range(args.repeats)]
            uploads = [timed([*gcs, "mission", "upload", str(path)]) for _ in range(args.repeats)]
            back = Path(tmp) / "back.waypoints"
            download = timed([*gcs, "mission", "download", str(back)])
            from groundstation.missionfile import parse_wpl
            problems = same_items(mission.items, parse_wpl(back.read_text()).items)
    best, median = min(uploads), statistics.median(uploads)
    print(f"bench_upload: {args.waypoints}-waypoint mission, CLI subprocess on loopback, sim --speed {args.speed}, "
          f"{args.repeats} runs")
    print(f"  CLI start-up alone (mission check, no network): min {min(startup):.3f} s, "
          f"median {statistics.median(startup):.3f} s")
    print(f"  mission upload (start-up + heartbeat + {args.waypoints} items + ACK): min {best:.3f} s, "
          f"median {median:.3f} s, max {max(uploads):.3f} s   goal <= {GOAL_S} s: "
          f"{'met' if median <= GOAL_S else 'NOT met'}")
    print(f"  mission download of the same mission: {download:.3f} s; round trip identical: {not problems}")
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
