"""Benchmark: a 100-item mission upload and download through a lossy link (issue 15, item 2).

Starts ``python -m sitl`` and ``python -m autopilot`` (the launcher, free ports), puts the seeded lossy proxy of
``tests/system/lossy_proxy.py`` in front of the autopilot's server port, and times, with the project's client
(:class:`groundstation.client.VehicleClient`, as the CLI uses it), an upload of 100 items followed by their
download, compared field by field. Per loss rate, ``--runs`` seeded runs (seed = run number); printed: completed
runs, the median and the worst upload+download time, the retries the client needed. Goals: at 25 % loss each way
(5 % duplicated, 5 % reordered) 10 of 10 runs complete with a median <= 10 s; at 5 % loss the median within 1.5x
the lossless one (through the same proxy, loss 0).

With ``--cli`` each run is the CLI itself, as a user runs it (``python -m groundstation --connect URL --json
mission upload FILE``, then ``mission download FILE``, two processes: start-up and connecting included), and the
retries are the ones it prints.

    python benchmarks/bench_lossy_link.py [--runs 10] [--items 100] [--losses 0,0.05,0.25] [--cli]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "system"))

from lossy_proxy import LossyProxy  # noqa: E402

from groundstation.client import ClientError, VehicleClient  # noqa: E402
from groundstation.launcher import LaunchConfig, Stack, free_port_base  # noqa: E402
from groundstation.missionfile import (  # noqa: E402
    HomePosition,
    Mission,
    MissionItem,
    format_wpl,
    parse_mission,
    same_items,
)

HOME_LAT, HOME_LON = 47.397742, 8.545594
GOAL_25_MEDIAN_S = 10.0
GOAL_5_RATIO = 1.5


def mission(n: int) -> list[MissionItem]:
    items = [MissionItem(command=22, frame=3, x=HOME_LAT, y=HOME_LON, z=10.0)]
    for k in range(1, n):
        items.append(MissionItem(command=16, frame=3, x=round(HOME_LAT + k * 1e-6, 7),
                                 y=round(HOME_LON + (k % 10) * 1e-6, 7), z=10.0 + k % 5, param2=1.0))
    return items


def one_run(gcs_port: int, items: list[MissionItem], loss: float, seed: int) -> tuple[bool, float, int, str]:
    """(completed, seconds for upload + download, retries, note)."""
    dup = reorder = 0.05 if loss > 0 else 0.0
    with LossyProxy(("127.0.0.1", gcs_port), loss=loss, duplicate=dup, reorder=reorder, seed=seed) as proxy, \
            VehicleClient(proxy.url, sysid=1) as client:
        client.connect(30.0)
        t0 = time.perf_counter()
        try:
            client.upload_mission(items)
            up = client.last_transfer
            got = client.download_mission()
            down = client.last_transfer
        except ClientError as exc:
            return False, time.perf_counter() - t0, 0, str(exc)
        dt = time.perf_counter() - t0
        retries = (up.retries if up else 0) + (down.retries if down else 0)
        diff = same_items(got, items)
        return not diff, dt, retries, "; ".join(diff[:3])


def one_cli_run(gcs_port: int, items: list[MissionItem], loss: float, seed: int, tmp: Path
                ) -> tuple[bool, float, int, str]:
    """As :func:`one_run`, with the CLI: two processes, start-up and connecting included."""
    dup = reorder = 0.05 if loss > 0 else 0.0
    path, back = tmp / "m.waypoints", tmp / "back.waypoints"
    path.write_text(format_wpl(Mission(items=tuple(items), home=HomePosition(HOME_LAT, HOME_LON, 488.0))))
    with LossyProxy(("127.0.0.1", gcs_port), loss=loss, duplicate=dup, reorder=reorder, seed=seed) as proxy:
        t0 = time.perf_counter()
        retries = 0
        for argv in (["mission", "upload", str(path)], ["mission", "download", str(back)]):
            r = subprocess.run([sys.executable, "-m", "groundstation", "--connect", proxy.url, "--json", *argv],
                               capture_output=True, text=True, timeout=300)
            if r.returncode != 0:
                return False, time.perf_counter() - t0, retries, r.stderr.strip()[-200:]
            retries += int(json.loads(r.stdout).get("retries", 0))
        dt = time.perf_counter() - t0
    diff = same_items(parse_mission(back.read_text(), "wpl", str(back)).items, items)
    return not diff, dt, retries, "; ".join(diff[:3])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--items", type=int, default=100)
    ap.add_argument("--losses", default="0,0.05,0.25")
    ap.add_argument("--cli", action="store_true", help="time the CLI processes instead of the client calls")
    args = ap.parse_args()
    losses = [float(x) for x in args.losses.split(",")]
    items = mission(args.items)
    medians: dict[float, float] = {}
    ok_all = True
    with tempfile.TemporaryDirectory() as tmp:
        config = LaunchConfig(speed="1", sim_port_base=free_port_base(), gcs_port_base=free_port_base(),
                              default_outs=False, log_dir=Path(tmp), ready_timeout_s=60.0)
        with Stack(config) as stack:
            stack.wait_ready()
            port = config.ports(0).gcs_port
            for loss in losses:
                results = [one_cli_run(port, items, loss, seed, Path(tmp)) if args.cli
                           else one_run(port, items, loss, seed) for seed in range(args.runs)]
                done = [r for r in results if r[0]]
                times = [r[1] for r in done]
                med = statistics.median(times) if times else float("nan")
                medians[loss] = med
                ok_all &= len(done) == len(results)
                print(f"loss {100 * loss:4.0f} % each way: {len(done)}/{len(results)} completed, "
                      f"median {med:.2f} s, worst {max(times, default=float('nan')):.2f} s, retries median "
                      f"{statistics.median([r[2] for r in done]) if done else float('nan'):.0f}", flush=True)
                for r in results:
                    if not r[0]:
                        print(f"  failed after {r[1]:.1f} s: {r[3]}")
    if 0.25 in medians:
        print(f"goal 25 %: 10/10 and median <= {GOAL_25_MEDIAN_S:g} s: "
              f"{'met' if ok_all and medians[0.25] <= GOAL_25_MEDIAN_S else 'NOT met'}")
    if 0.05 in medians and 0.0 in medians:
        ratio = medians[0.05] / medians[0.0]
        print(f"goal 5 %: within {GOAL_5_RATIO:g}x lossless: {ratio:.2f}x "
              f"({'met' if ratio <= GOAL_5_RATIO else 'NOT met'})")
    return 0 if ok_all else 1


if __name__ == "__main__":
    raise SystemExit(main())
