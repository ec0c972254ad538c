"""Soak: missions back to back for an hour of simulated time at ``--speed max``, with ground stations polling.

Starts ``python -m sitl --speed max`` and ``python -m autopilot`` (the launcher, free ports). One client (the CLI's
:class:`groundstation.client.VehicleClient`) flies ``examples/missions/square.waypoints`` (take off, four
waypoints, RTL) again and again: upload, download and compare, arm, start, wait until landed and disarmed. A
second client polls all the time from a thread (parameters, a mission download every few seconds, telemetry).
Printed at the end (issue 15, item 4):

  - simulated time flown, missions started and completed (every waypoint reached, landed, disarmed);
  - memory: the RSS of both processes after warm-up (the first ``--warmup`` simulated seconds) and at the end,
    growth in %  (goal <= 10 %);
  - resends: the simulator's frame resends and the autopilot's repeated frames (a resend storm would show
    thousands), and the retries the clients needed.

    python benchmarks/soak.py [--sim-hours 1] [--warmup 600]
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from groundstation.client import ClientError, RefusedError, VehicleClient
from groundstation.launcher import LaunchConfig, Stack, free_port_base
from groundstation.missionfile import parse_mission, same_items

ROOT = Path(__file__).resolve().parents[1]
MISSION = ROOT / "examples" / "missions" / "square.waypoints"
GOAL_GROWTH_PCT = 10.0


def rss_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


@dataclass
class SimClock:
    """The vehicle's simulated time from GLOBAL_POSITION_INT.time_boot_ms (a message hook)."""

    t_s: float = 0.0
    reached: list[int] = field(default_factory=list)

    def __call__(self, msg: Any) -> None:
        if msg.get_type() == "GLOBAL_POSITION_INT":
            self.t_s = max(self.t_s, msg.time_boot_ms / 1000.0)
        elif msg.get_type() == "MISSION_ITEM_REACHED":
            self.reached.append(msg.seq)


class Poller(threading.Thread):
    """A second ground station: parameters and mission downloads in a loop, until stopped."""

    def __init__(self, url: str) -> None:
        super().__init__(daemon=True)
        self.url = url
        self.stop = threading.Event()
        self.polls = 0
        self.errors: list[str] = []
        self.retries = 0

    def run(self) -> None:
        with VehicleClient(self.url, sysid=1, source_system=254) as c:
            c.connect(30.0)
            while not self.stop.is_set():
                try:
                    c.param_get("MPC_XY_CRUISE")
                    self.retries += c.last_transfer.retries if c.last_transfer else 0
                    if self.polls % 5 == 0:
                        c.download_mission()
                        self.retries += c.last_transfer.retries if c.last_transfer else 0
                    self.polls += 1
                except ClientError as exc:
                    self.errors.append(str(exc))
                c.pump(1.0)


def arm(c: VehicleClient) -> None:
    deadline = time.monotonic() + 60.0
    while True:
        try:
            c.arm()
            return
        except RefusedError:
            if time.monotonic() > deadline:
                raise
            c.pump(0.5)


def fly(c: VehicleClient, clock: SimClock, items: list[Any]) -> tuple[bool, int]:
    """One mission: (completed, client retries)."""
    c.upload_mission(items)
    retries = c.last_transfer.retries if c.last_transfer else 0
    got = c.download_mission()
    retries += c.last_transfer.retries if c.last_transfer else 0
    if same_items(got, items):
        return False, retries
    clock.reached.clear()
    arm(c)
    c.start_mission()
    airborne = c.wait_until(lambda s: s.landed_state in (2, 3, 4), 120.0)
    down = airborne and c.wait_until(lambda s: s.armed is False and s.landed_state == 1, 600.0)
    waypoints = {i for i, it in enumerate(items) if it.command == 16}
    return bool(down and waypoints <= set(clock.reached)), retries


def resend_counts(log_dir: Path) -> tuple[int, str]:
    sim = sum(len(re.findall(r"resending", p.read_text(errors="replace"))) for p in log_dir.glob("sitl-*.log"))
    ap = " ".join(re.findall(r"stopped: .*", "".join(p.read_text(errors="replace")
                                                        for p in log_dir.glob("autopilot-*.log"))))
    return sim, ap


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sim-hours", type=float, default=1.0)
    ap.add_argument("--warmup", type=float, default=600.0, help="simulated seconds before the memory baseline")
    args = ap.parse_args()
    items = list(parse_mission(MISSION.read_text(), "wpl", str(MISSION)).items)
    target_s = 3600.0 * args.sim_hours
    with tempfile.TemporaryDirectory() as tmp:
        log_dir = Path(tmp)
        config = LaunchConfig(speed="max", sim_port_base=free_port_base(), gcs_port_base=free_port_base(),
                              default_outs=False, log_dir=log_dir, ready_timeout_s=60.0)
        stack = Stack(config)
        stack.start()
        try:
            stack.wait_ready()
            pids = {name: stack.child(name, 0).process.pid for name in ("sitl", "autopilot")}
            url = config.ports(0).gcs_url
            poller = Poller(url)
            poller.start()
            clock = SimClock()
            started = completed = retries = 0
            baseline: dict[str, int] | None = None
            samples: list[dict[str, int]] = []
            wall0 = time.monotonic()
            with VehicleClient(url, sysid=1) as c:
                c.message_hooks.append(clock)
                c.connect(30.0)
                while clock.t_s < target_s:
                    started += 1
                    ok, r = fly(c, clock, items)
                    completed += ok
                    retries += r
                    rss = {name: rss_kib(pid) for name, pid in pids.items()}
                    samples.append(rss)
                    if baseline is None and clock.t_s >= args.warmup:
                        baseline = rss
                    print(f"mission {started}: {'completed' if ok else 'NOT completed'}; sim {clock.t_s:.0f} s, "
                          f"wall {time.monotonic() - wall0:.0f} s; RSS sitl {rss['sitl']} KiB, autopilot "
                          f"{rss['autopilot']} KiB", flush=True)
            poller.stop.set()
            poller.join(10.0)
            wall = time.monotonic() - wall0
        finally:
            stack.stop()
        sim_resends, ap_summary = resend_counts(log_dir)
    final = {name: max(s[name] for s in samples[-3:]) for name in pids}
    base = baseline or samples[0]
    print(f"\nsimulated {clock.t_s:.0f} s in {wall:.0f} s wall ({clock.t_s / wall:.1f}x real time)")
    print(f"missions: {completed}/{started} completed (every waypoint reached, landed, disarmed)")
    for name in pids:
        growth = 100.0 * (final[name] - base[name]) / base[name]
        print(f"memory {name}: {base[name]} KiB after warm-up -> {final[name]} KiB at the end: {growth:+.1f} % "
              f"({'ok' if growth <= GOAL_GROWTH_PCT else 'NOT ok'}, goal <= {GOAL_GROWTH_PCT:g} %)")
    print(f"resends: simulator frame resends {sim_resends}; autopilot: {ap_summary or '(no summary line)'}")
    print(f"client retries: flying client {retries}, poller {poller.retries} in {poller.polls} polls, "
          f"poller errors {len(poller.errors)}" + (f" (first: {poller.errors[0]})" if poller.errors else ""))
    print(f"RSS samples (autopilot KiB): median {statistics.median(s['autopilot'] for s in samples):.0f}")
    return 0 if completed == started else 1


if __name__ == "__main__":
    sys.exit(main())
