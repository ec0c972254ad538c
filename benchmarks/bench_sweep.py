"""Sweep throughput: runs per minute serially and on a Dask LocalCluster of 2 workers, and Dask's overhead per run.

Goal: >= 1.7x the serial runs per minute on 2 workers (issue 13), on this 2-core machine.

What is timed (:func:`sitl.experiments.sweep.driver.run_sweep`, the code ``python -m sitl sweep`` runs):
the same ``--runs`` runs (the paper's helix, FL and adaptive from the paper's wrong parameters, random wind and
turbulence, ``--duration`` simulated seconds each), written to a fresh results.csv each time,

- serially in-process (``--workers 0``);
- on a LocalCluster of 1 and of 2 worker processes (``--workers 1``, ``--workers 2``): from the first submitted
  run to the last row written; the cluster's start-up (process spawn, imports) is reported apart;

and Dask's overhead per run two ways: (1-worker wall - serial wall) / runs (scheduling, pickling a RunConfig
and a RunRow, the round trip to the worker process); and the round trip of a no-op task on the 1-worker
cluster (median of batches of 200). The load average (``os.getloadavg``, what ``uptime`` prints) is printed
before and after: the machine is shared, and other processes take cores from the workers. With the kernel's
autogroup scheduling on (printed), CPU time is shared per session, not per process: on a busy machine the
workers of one sweep share one session's slice, and a second worker adds little wall-clock speed. So the
CPU time per run is measured too (serially; in the Dask task; in the whole worker processes; in the
scheduler and client), which does not depend on the load, and the speed-up two free cores would give is
estimated from it (2 x serial CPU per run / Dask's CPU per run), labelled as an estimate.

    python benchmarks/bench_sweep.py [--runs N] [--duration S]
"""

from __future__ import annotations

import argparse
import importlib
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from rich.console import Console  # noqa: E402

from sitl.experiments.sweep.driver import run_sweep  # noqa: E402
from sitl.experiments.sweep.expand import RunConfig, expand  # noqa: E402
from sitl.experiments.sweep.run import run_one  # noqa: E402
from sitl.experiments.sweep.spec import parse_spec  # noqa: E402

SPEC = """
[sweep]
name = "bench"
duration_s = {duration}
samples = {samples}
sample_seed = 7

[base]
nominal = "paper"

[grid]
controller = ["fl", "adaptive"]

[random]
wind_speed_m_s = {{uniform = [0.0, 3.0]}}
wind_from_deg = {{uniform = [0.0, 360.0]}}
turbulence_m_s = {{uniform = [0.0, 0.5]}}
"""


def load() -> str:
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def timed_sweep(spec_text: str, workers: int) -> tuple[float, float, int]:
    """(total wall s, sweep wall s without cluster start-up, runs flown) in a fresh directory."""
    spec = parse_spec(spec_text, "bench.toml")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        outcome = run_sweep(spec, Path(tmp), workers=workers, console=Console(quiet=True), quiet=True)
        total = time.perf_counter() - t0
    if outcome.failed:
        raise SystemExit(f"{outcome.failed} runs failed: the benchmark's runs must fly")
    return total, outcome.wall_s, outcome.flown


def _noop(x: int) -> int:
    return x


def noop_round_trip_s(batches: int = 5, size: int = 200) -> float:
    """Median per-task time of no-op tasks on a 1-worker LocalCluster (submitted in batches, gathered)."""
    from dask.distributed import Client, LocalCluster, as_completed

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        client.submit(_noop, -1, pure=False).result()  # warm up
        per_task = []
        for b in range(batches):
            t0 = time.perf_counter()
            futures = client.map(_noop, range(b * size, (b + 1) * size), pure=False)
            for _ in as_completed(futures):
                pass
            per_task.append((time.perf_counter() - t0) / size)
    return statistics.median(per_task)


def _cpu_timed(config: RunConfig) -> float:
    """Fly one run on a worker; the CPU time of the task's thread (the flight itself)."""
    t0 = time.thread_time()
    run_one(config)
    return time.thread_time() - t0


def cpu_accounting(spec_text: str) -> tuple[float, float, float, float]:
    """CPU seconds per run: (serial, in the Dask task, whole worker processes, scheduler and client process),
    the same runs on a 2-worker LocalCluster. Unlike wall time, CPU time does not depend on how busy the
    machine is, so (whole - task) is Dask's CPU cost per run on the workers, whatever the load."""
    from dask.distributed import Client, LocalCluster

    configs = expand(parse_spec(spec_text, "bench.toml"))
    t0 = time.process_time()
    for c in configs:
        run_one(c)
    serial = (time.process_time() - t0) / len(configs)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address="127.0.0.1:0") as cluster, Client(cluster) as client:
        client.run(importlib.import_module, run_one.__module__)
        before = client.run(time.process_time)
        main0 = time.process_time()
        task = sum(client.gather(client.map(_cpu_timed, configs, pure=False)))
        main = time.process_time() - main0
        after = client.run(time.process_time)
    whole = sum(after[w] - before[w] for w in after)
    n = len(configs)
    return serial, task / n, whole / n, main / n


def autogroup() -> str:
    try:
        on = Path("/proc/sys/kernel/sched_autogroup_enabled").read_text().strip() == "1"
    except OSError:
        return "unknown"
    return "on (CPU is shared per session: the workers of one sweep share one session's slice)" if on else "off"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=16, help="runs per sweep (even: two controllers), default 16")
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run, default 10")
    args = parser.parse_args()
    spec_text = SPEC.format(duration=args.duration, samples=max(1, args.runs // 2))
    print(f"bench_sweep: {args.runs} runs of {args.duration:g} s (helix, FL and adaptive, random wind); {load()}")
    results = {}
    for workers in (0, 1, 2):
        total, wall, n = timed_sweep(spec_text, workers)
        results[workers] = (total, wall, n)
        name = "serial in-process" if workers == 0 else f"LocalCluster, {workers} worker{'s' * (workers > 1)}"
        startup = f", cluster start-up and shutdown {total - wall:.1f} s" if workers else ""
        print(f"  {name:<24} {n / wall * 60.0:7.1f} runs/min  ({wall:.1f} s for {n} runs{startup}); {load()}")
    serial, one, two = (results[w][1] for w in (0, 1, 2))
    n = results[0][2]
    print(f"  speed-up on 2 workers: {serial / two:.2f}x serial (goal >= 1.7x), {one / two:.2f}x one worker")
    print(f"  Dask overhead per run: {(one - serial) / n * 1e3:.1f} ms (1-worker wall - serial wall, per run; "
          f"a run is {serial / n * 1e3:.0f} ms serially)")
    print(f"  no-op task round trip on 1 worker: {noop_round_trip_s() * 1e3:.2f} ms per task; {load()}")
    serial_cpu, task_cpu, worker_cpu, main_cpu = cpu_accounting(spec_text)
    print(f"  CPU per run: serial {serial_cpu * 1e3:.0f} ms; on 2 workers {task_cpu * 1e3:.0f} ms in the task, "
          f"{worker_cpu * 1e3:.0f} ms in the whole worker process (Dask's CPU on the workers: "
          f"{(worker_cpu - task_cpu) * 1e3:.0f} ms per run), {main_cpu * 1e3:.0f} ms in the scheduler and client")
    bound = 2.0 * serial_cpu / (worker_cpu + main_cpu)
    print(f"  with both cores free (CPU-bound estimate from the CPU times, not a wall measurement): "
          f"{bound:.2f}x serial on 2 workers")
    print(f"  kernel autogroup scheduling: {autogroup()}; {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
