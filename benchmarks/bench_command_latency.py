"""Command-to-ACK latency of the autopilot process, seen by a pymavlink ground station (ms, median / p95 / max).

A stack (``python -m sitl`` + ``python -m autopilot``, tests/system/stack.py) runs at a given speed; the
ground station on the autopilot's UDP server port sends COMMAND_LONGs one at a time and times each
COMMAND_ACK (wall clock, ``time.perf_counter``). Commands: GET_MESSAGE_INTERVAL (answered from the
stream table) and DO_CHANGE_SPEED with "no change" (goes through the command handler to the core).
Variants: the simulator paced at real time (1x) and running flat out (--speed max) while the vehicle
holds on the ground, so the loop also answers 500+ frames per second.

    python benchmarks/bench_command_latency.py [--n N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "system"))

from pymavlink.dialects.v20 import common as m2  # noqa: E402
from stack import Stack  # noqa: E402


def measure(speed: str, n: int, workdir: Path) -> list[tuple[str, list[float]]]:
    out: list[tuple[str, list[float]]] = []
    with Stack(workdir, speed=speed) as st, st.client() as c:
        assert c.wait_heartbeat() is not None
        for name, cmd, params in (
            ("GET_MESSAGE_INTERVAL", m2.MAV_CMD_GET_MESSAGE_INTERVAL, [m2.MAVLINK_MSG_ID_ATTITUDE]),
            ("DO_CHANGE_SPEED (no change)", m2.MAV_CMD_DO_CHANGE_SPEED, [1, -1, -1]),
        ):
            times: list[float] = []
            for _ in range(n):
                t0 = time.perf_counter()
                c.command_long(cmd, params)
                ack = c.recv("COMMAND_ACK", 5.0, cond=lambda m, cmd=cmd: m.command == cmd)  # type: ignore[misc]
                if ack is None:
                    raise RuntimeError(f"no COMMAND_ACK for {name}")
                times.append(1e3 * (time.perf_counter() - t0))
                time.sleep(0.005)
            out.append((name, times))
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=300, help="commands per variant (default 300)")
    args = p.parse_args()
    print(f"python {sys.version.split()[0]}; {args.n} commands per row, one at a time, over UDP 127.0.0.1")
    print(f"{'simulator':<12}{'command':<30}{'median ms':>10}{'p95 ms':>9}{'max ms':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for speed in ("1", "max"):
            for name, times in measure(speed, args.n, Path(tmp) / f"speed-{speed}"):
                times.sort()
                p95 = times[min(len(times) - 1, int(0.95 * len(times)))]
                print(f"{speed + 'x' if speed != 'max' else 'max':<12}{name:<30}{statistics.median(times):>10.2f}"
                      f"{p95:>9.2f}{times[-1]:>9.2f}")
    print("requirement: every command ACKed within 0.5 s (MAVLINK_REQUIREMENTS.md section 3)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
