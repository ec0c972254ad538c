"""Two-process lockstep real-time factor while flying a mission in MISSION mode, telemetry streaming, --speed max.

``python -m sitl --speed max --max-time T`` and ``python -m autopilot --mission F --script S`` (the scripted
start arms and starts the mission at set simulated times) fly a 6-item mission; a pymavlink ground station
on the autopilot's UDP server port receives the default telemetry streams the whole time. The real-time
factor is simulated time over wall time, both from the simulator's start-to-stop log lines. Variants: the
two processes left to the scheduler, and both pinned to one CPU (``--pin-cpu 0`` in both; cross-core
wake-ups cost tens of microseconds on small VMs).

Also printed, to see where a frame's time goes: the same flight in-process (:func:`sitl.runner.run_in_process`,
no sockets) with the flight core's ``step`` timed separately from the plant and codec, and the autopilot
process's own busy time per frame (its shutdown summary).

    python benchmarks/bench_autopilot_rtf.py [--sim-time S] [--reps R]
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
import threading
import time
from datetime import datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "system"))

from stack import Stack  # noqa: E402

MISSION = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t47.397742\t8.545594\t488.000000\t1
1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t5.000000\t1
2\t0\t3\t16\t0\t0\t0\t0\t47.397900\t8.545594\t5.000000\t1
3\t0\t3\t16\t0\t0\t0\t0\t47.397900\t8.545830\t6.000000\t1
4\t0\t3\t16\t0\t0\t0\t0\t47.397742\t8.545830\t6.000000\t1
5\t0\t3\t20\t0\t0\t0\t0\t0\t0\t0\t1
"""
SCRIPT = """
[[command]]
at_s = 0.5
action = "mission_start"

[[command]]
at_s = 1.0
action = "arm"
retry_s = 15.0  # on the EKF (EST_SOURCE = 1) arming waits for its GPS checks, about 10.4 s
"""
_STAMP = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) .*autopilot at ", re.M)
_STOP = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) .*(?:stopped|max-time): t=([0-9.]+) s, (\d+) frames", re.M)
_BUSY = re.compile(r"CPU ([0-9.]+) s \((\d+) us per frame\)")


def _t(stamp: str) -> float:
    return datetime.strptime(stamp, "%Y-%m-%d %H:%M:%S,%f").timestamp()


def run_two_process(workdir: Path, sim_time_s: float, pin: bool) -> tuple[float, float, int, str]:
    """(real-time factor, frames per wall second, telemetry messages received, autopilot busy summary)."""
    mission, script = workdir / "m.waypoints", workdir / "s.toml"
    mission.write_text(MISSION)
    script.write_text(SCRIPT)
    pin_args = ["--pin-cpu", "0"] if pin else []
    stack = Stack(workdir / "stack", speed="max", sim_args=["--max-time", str(sim_time_s), *pin_args],
                  autopilot_args=["--mission", str(mission), "--script", str(script), *pin_args])
    received = [0]
    with stack:
        stop = threading.Event()
        with stack.client() as gcs:
            def listen() -> None:
                while not stop.is_set():
                    if gcs.recv(None, 0.2) is not None:
                        received[0] += 1
            t = threading.Thread(target=listen, daemon=True)
            t.start()
            assert stack.sim is not None
            stack.sim.wait(timeout=sim_time_s * 10 + 120)
            stop.set()
            t.join()
    sim_log = stack.sim_log.read_text()
    start = _STAMP.search(sim_log)
    end = _STOP.search(sim_log)
    if start is None or end is None:
        raise RuntimeError(f"cannot read the simulator's log:\n{sim_log[-2000:]}")
    wall = _t(end.group(1)) - _t(start.group(1))
    busy = _BUSY.search(stack.log_text())
    busy_text = f"CPU {busy.group(2)} us/frame" if busy else "?"
    return float(end.group(2)) / wall, int(end.group(3)) / wall, received[0], busy_text


def in_process_breakdown(workdir: Path, sim_time_s: float) -> tuple[float, float, float]:
    """(in-process RTF, core.step us per frame, everything else us per frame) for the same flight."""
    from autopilot.flight.core import AutopilotCore
    from autopilot.model.vehicle import load_airframe
    from sitl import runner
    from sitl.physics.plant import PlantConfig

    mission, script = workdir / "m.waypoints", workdir / "s.toml"
    spent = [0.0, 0]
    original = AutopilotCore.step

    def timed(self: AutopilotCore, frame):  # type: ignore[no-untyped-def]
        t0 = time.perf_counter()
        out = original(self, frame)
        spent[0] += time.perf_counter() - t0
        spent[1] += 1
        return out

    AutopilotCore.step = timed  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        runner.run_in_process(load_airframe(), PlantConfig(), 0, "fl", sim_time_s, mission_file=mission,
                              script_file=script)
        wall = time.perf_counter() - t0
    finally:
        AutopilotCore.step = original  # type: ignore[method-assign]
    frames = max(1, int(spent[1]))
    core_us = 1e6 * spent[0] / frames
    return sim_time_s / wall, core_us, 1e6 * wall / frames - core_us


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sim-time", type=float, default=40.0, help="simulated seconds per run (default 40)")
    p.add_argument("--reps", type=int, default=2, help="runs per variant (median reported)")
    args = p.parse_args()
    print(f"python {sys.version.split()[0]}; mission flight of {args.sim_time:g} s simulated time at --speed max, "
          f"500 Hz frames, 1 kHz physics, default telemetry to one pymavlink ground station; median of {args.reps}")
    print(f"{'variant':<34}{'RTF':>8}{'frames/s':>10}{'telemetry msgs':>16}  autopilot process")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for pin in (False, True):
            rtfs, rates, msgs, busy = [], [], [], ""
            for rep in range(args.reps):
                d = work / f"{'pinned' if pin else 'free'}{rep}"
                d.mkdir()
                rtf, rate, n, busy = run_two_process(d, args.sim_time, pin)
                rtfs.append(rtf)
                rates.append(rate)
                msgs.append(n)
            name = "two processes, pinned to CPU 0" if pin else "two processes, unpinned"
            print(f"{name:<34}{statistics.median(rtfs):>8.2f}{statistics.median(rates):>10,.0f}"
                  f"{int(statistics.median(msgs)):>16,}  {busy}")
        d = work / "inproc"
        d.mkdir()
        (d / "m.waypoints").write_text(MISSION)
        (d / "s.toml").write_text(SCRIPT)
        rtf, core_us, rest_us = in_process_breakdown(d, args.sim_time)
        print(f"{'in-process (sitl.runner), no sockets':<34}{rtf:>8.2f}{500 * rtf:>10,.0f}{'-':>16}  "
              f"core.step {core_us:.0f} us/frame, plant+codec+rest {rest_us:.0f} us/frame")
    print("goal: >= 50x real time (25,000 frames/s) for the two-process lockstep")
    return 0


if __name__ == "__main__":
    sys.exit(main())
