"""``python -m groundstation demo`` (what ``make demo`` runs): one mission flown end to end, judged, plotted.

The flow: start ``sitl`` and ``autopilot`` with the launcher, the sim faster than real time (``--speed``, default
10), on free ports; connect the MAVLink client (the CLI's code) with a telemetry log; ask for faster position
streams; upload the example mission (default ``examples/missions/square.waypoints``, which ends with
RETURN_TO_LAUNCH); arm (retried while the vehicle's pre-arm checks still fail); start the mission; record
telemetry until the vehicle has landed and disarmed; print the flight summary (duration, distance flown,
waypoints reached, max and RMS tracking error, see :mod:`groundstation.summary`); write ``flight.png`` (top
view with waypoints and path, altitude vs time, tracking error vs time), ``flight.tlog`` (every received message
with its timestamp, for pymavlink's mavlogdump.py), ``summary.json`` and the processes' logs into ``--out``;
stop the stack. Exit status 0 when the vehicle landed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from groundstation.client import ClientError, RefusedError, VehicleClient
from groundstation.launcher import LaunchConfig, LaunchError, Stack, free_port_base
from groundstation.missionfile import RELATIVE_ALT_FRAMES, HomePosition, Mission, mission_format, parse_mission
from groundstation.summary import (
    FlightSummary,
    SetpointSample,
    TrackSample,
    Vec3,
    ned_from_geodetic,
    path_deviations,
    planned_path,
    summarize,
    summary_rows,
)
from groundstation.telemetry import VehicleSnapshot

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MISSION = REPO_ROOT / "examples" / "missions" / "square.waypoints"
DEFAULT_OUT = Path("demo-out")
STREAM_RATES_HZ = {33: 50.0, 32: 50.0, 85: 50.0, 245: 5.0, 42: 5.0}
"""GLOBAL_POSITION_INT, LOCAL_POSITION_NED, POSITION_TARGET_LOCAL_NED at 50 Hz, EXTENDED_SYS_STATE and
MISSION_CURRENT at 5 Hz (wall clock): at --speed 10 a position every 0.2 s of flight."""
ARM_TIMEOUT_S = 30.0
RTL_ALT_PARAM = "RTL_RETURN_ALT"
MAX_LABELS = 24
"""The top view names the mission items' seq numbers when there are at most this many places."""


@dataclass
class FlightRecorder:
    """Collects positions and setpoints from the client's message hook (all in the vehicle's time)."""

    home: HomePosition
    client: VehicleClient
    samples: list[TrackSample] = field(default_factory=list)
    setpoint_errors: list[SetpointSample] = field(default_factory=list)
    _local: dict[int, Vec3] = field(default_factory=dict)
    _target: dict[int, Vec3] = field(default_factory=dict)

    def __call__(self, msg: Any) -> None:
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            snap = self.client.tracker.snapshot()
            pos = ned_from_geodetic(msg.lat / 1e7, msg.lon / 1e7, self.home.alt_amsl_m + msg.relative_alt / 1000.0,
                                    self.home)
            t_s = msg.time_boot_ms / 1000.0
            if self.samples and t_s <= self.samples[-1].t_s:
                return  # a repeat (answer to a request) or an older message
            self.samples.append(TrackSample(t_s, pos, bool(snap.armed), snap.landed_state))
        elif kind == "LOCAL_POSITION_NED":
            self._pair(msg.time_boot_ms, (msg.x, msg.y, msg.z), self._local, self._target)
        elif kind == "POSITION_TARGET_LOCAL_NED":
            if any(math.isnan(v) for v in (msg.x, msg.y, msg.z)):
                return
            self._pair(msg.time_boot_ms, (msg.x, msg.y, msg.z), self._target, self._local)

    def _pair(self, t_ms: int, value: Vec3, mine: dict[int, Vec3], other: dict[int, Vec3]) -> None:
        if t_ms in other:
            err = math.dist(value, other.pop(t_ms))
            self.setpoint_errors.append(SetpointSample(t_ms / 1000.0, err))
        else:
            mine[t_ms] = value
            if len(mine) > 200:
                for key in sorted(mine)[:100]:
                    del mine[key]


def write_plot(path: Path, samples: Sequence[TrackSample], plan: Sequence[Vec3], waypoints: Mapping[int, Vec3],
               deviations: Sequence[float], setpoint_errors: Sequence[SetpointSample], title: str) -> None:
    """flight.png: top view (path, plan, waypoints), altitude vs time, tracking error vs time (matplotlib, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_top, ax_alt, ax_err) = plt.subplots(1, 3, figsize=(16, 5.2), constrained_layout=True)
    t0 = samples[0].t_s if samples else 0.0
    ax_top.plot([p[1] for p in plan], [p[0] for p in plan], "--", color="0.5", label="planned path")
    ax_top.plot([s.pos_ned_m[1] for s in samples], [s.pos_ned_m[0] for s in samples], color="tab:blue",
                label="flown")
    ax_top.scatter([w[1] for w in waypoints.values()], [w[0] for w in waypoints.values()], color="tab:red",
                   zorder=3, label="mission items (seq)")
    labels: dict[tuple[float, float], list[str]] = {}
    for seq, w in waypoints.items():
        labels.setdefault((round(w[0], 1), round(w[1], 1)), []).append(str(seq))
    if len(labels) <= MAX_LABELS:
        for (north, east), seqs in labels.items():
            ax_top.annotate(",".join(seqs), (east, north), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax_top.plot([0], [0], marker="^", color="black", linestyle="none", label="home")
    ax_top.set_xlabel("east of home [m]")
    ax_top.set_ylabel("north of home [m]")
    ax_top.set_title("top view")
    ax_top.set_aspect("equal", adjustable="datalim")
    ax_top.legend(loc="best", fontsize=8)
    ax_top.grid(True, alpha=0.3)
    ax_alt.plot([s.t_s - t0 for s in samples], [-s.pos_ned_m[2] for s in samples], color="tab:green")
    ax_alt.set_xlabel("time [s]")
    ax_alt.set_ylabel("altitude above home [m]")
    ax_alt.set_title("altitude")
    ax_alt.grid(True, alpha=0.3)
    ax_err.plot([s.t_s - t0 for s in samples], list(deviations), color="tab:orange",
                label="distance to planned path")
    if setpoint_errors:
        ax_err.plot([e.t_s - t0 for e in setpoint_errors], [e.error_m for e in setpoint_errors], color="tab:purple",
                    label="|position - setpoint|")
    ax_err.set_xlabel("time [s]")
    ax_err.set_ylabel("tracking error [m]")
    ax_err.set_title("tracking error")
    ax_err.legend(loc="best", fontsize=8)
    ax_err.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _arm_when_ready(client: VehicleClient, say: Any, timeout_s: float = ARM_TIMEOUT_S) -> None:
    """Arm, retrying while the vehicle refuses (pre-arm checks: GPS, home, sim link still coming up)."""
    deadline = time.monotonic() + timeout_s
    last: RefusedError | None = None
    while time.monotonic() < deadline:
        try:
            client.arm()
            return
        except RefusedError as exc:
            if last is None:
                say(f"  arming refused ({exc}); retrying until the pre-arm checks pass")
            last = exc
            client.pump(0.5)
    texts = "; ".join(t.text for t in client.snapshot.status_texts[-3:])
    raise RefusedError(f"{last} for {timeout_s:g} s{(': ' + texts) if texts else ''}")


def read_mission(path: Path) -> Mission:
    return parse_mission(path.read_text(encoding="utf-8"), mission_format(path), source=str(path))


@dataclass
class FlightResult:
    """What the ground station saw of one flight."""

    home: HomePosition
    rtl_alt_m: float | None
    recorder: FlightRecorder
    landed: bool
    reached: int
    wall_s: float


def fly_mission(client: VehicleClient, mission: Mission, name: str, timeout_s: float, say: Any) -> FlightResult:
    """Upload, arm, start, record until landed and disarmed (or ``timeout_s`` of wall-clock time)."""
    for msg_id, rate in STREAM_RATES_HZ.items():
        with contextlib.suppress(ClientError):
            client.set_message_interval(msg_id, rate, wait_ack=True)
    home_msg = client.home_position(timeout_s=10.0)
    home = (HomePosition(home_msg.lat_deg, home_msg.lon_deg, home_msg.alt_amsl_m) if home_msg
            else mission.home or HomePosition(47.397742, 8.545594, 488.0))
    rtl_alt = None
    with contextlib.suppress(ClientError):
        rtl_alt = client.param_get(RTL_ALT_PARAM).value  # PX4's name; used for the planned path only
    say(f"uploading {name}: {len(mission.items)} items")
    client.upload_mission(mission.items)
    recorder = FlightRecorder(home, client)
    client.message_hooks.append(recorder)
    say("arming")
    _arm_when_ready(client, say)
    client.tracker.reset_mission_progress()
    say("starting the mission")
    client.start_mission()
    flight_started = time.monotonic()
    airborne = [False]
    last_seq: list[int | None] = [None]

    def done(s: VehicleSnapshot) -> bool:
        if s.landed_state in (2, 3, 4):
            airborne[0] = True
        return airborne[0] and s.on_ground and s.armed is False

    def progress(s: VehicleSnapshot) -> None:
        if s.mission.seq != last_seq[0]:
            last_seq[0] = s.mission.seq
            alt = f"{s.position.alt_rel_m:.1f} m" if s.position else "-"
            say(f"  mission item {s.mission.seq} of {s.mission.total}, mode {s.mode}, altitude {alt}")

    landed = client.wait_until(done, timeout_s, on_update=progress)
    if not landed:
        s = client.snapshot
        say(f"error: no landing within {timeout_s:g} s (mode {s.mode}, landed state {s.landed_name})")
    return FlightResult(home, rtl_alt, recorder, landed, len(client.snapshot.mission.reached),
                        time.monotonic() - flight_started)


def report(flight: FlightResult, mission: Mission, mission_path: Path, out_dir: Path, speed: str, total_s: float,
           out: Any) -> FlightSummary:
    """Print the summary table; write flight.png and summary.json."""
    from rich.console import Console

    from groundstation.display import summary_table

    home = flight.home
    plan = planned_path(mission.items, home, flight.rtl_alt_m)
    waypoints = {seq: ned_from_geodetic(i.x, i.y, home.alt_amsl_m, home)[:2]
                 + (-(i.z if i.frame in RELATIVE_ALT_FRAMES else i.z - home.alt_amsl_m),)
                 for seq, i in enumerate(mission.items)
                 if i.is_global and i.has_location and not (i.x == 0.0 and i.y == 0.0)}
    samples = flight.recorder.samples
    summary = summarize(samples, plan, flight.reached, len(mission.items), flight.recorder.setpoint_errors)
    rows = summary_rows(summary) + [("wall-clock time", f"{flight.wall_s:.1f} s of flight at --speed {speed}, "
                                                        f"{total_s:.1f} s in all")]
    Console(file=out, highlight=False).print(summary_table(rows, title=f"flight summary: {mission_path.name}"))
    if samples:
        write_plot(out_dir / "flight.png", samples, plan, waypoints, path_deviations(samples, plan),
                   flight.recorder.setpoint_errors,
                   f"{mission_path.name}: {summary.distance_m:.0f} m in {summary.duration_s:.0f} s; tracking error "
                   f"max {summary.max_tracking_error_m:.2f} m, RMS {summary.rms_tracking_error_m:.2f} m "
                   f"({summary.tracking_source})")
    (out_dir / "summary.json").write_text(json.dumps({**asdict(summary), "tracking_source": summary.tracking_source,
                                                      "mission": str(mission_path), "speed": speed}, indent=2) + "\n")
    return summary


def run_demo(mission_path: Path, out_dir: Path, speed: str = "10", timeout_s: float = 120.0,
             controller: str | None = None, out: Any = sys.stdout) -> tuple[int, FlightSummary | None]:
    """The whole demo (see the module docstring); returns (exit status, summary)."""

    def say(text: str) -> None:
        print(text, file=out, flush=True)

    started = time.monotonic()
    mission = read_mission(mission_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    config = LaunchConfig(instances=1, speed=speed, sim_port_base=free_port_base(),
                          gcs_port_base=free_port_base(), controller=controller, log_dir=out_dir / "logs",
                          ready_timeout_s=60.0)
    ports = config.ports(0)
    say(f"starting sitl (--speed {speed}) and autopilot; their logs go to {out_dir / 'logs'}")
    with Stack(config) as stack:
        try:
            stack.wait_ready()
            say(f"vehicle ready on {ports.gcs_url} after {time.monotonic() - started:.1f} s")
            with VehicleClient(ports.gcs_url, sysid=ports.sysid, tlog=out_dir / "flight.tlog") as client:
                client.connect(10.0)
                flight = fly_mission(client, mission, mission_path.name, timeout_s, say)
        except (LaunchError, ClientError) as exc:
            say(f"error: {exc}")
            return 1, None
    say("stack stopped")
    summary = report(flight, mission, mission_path, out_dir, speed, time.monotonic() - started, out)
    say(f"wrote {out_dir / 'flight.png'}, {out_dir / 'flight.tlog'} (read it with: mavlogdump.py "
        f"{out_dir / 'flight.tlog'}), {out_dir / 'summary.json'}")
    return (0 if flight.landed and summary.landed else 1), summary


def add_demo_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, default=DEFAULT_OUT, metavar="DIR",
                   help=f"where the plot, the .tlog and the logs go (default {DEFAULT_OUT})")
    p.add_argument("--mission", type=Path, default=DEFAULT_MISSION, metavar="FILE",
                   help="mission file to fly (default examples/missions/square.waypoints)")
    p.add_argument("--speed", default="10", metavar="K|max", help="sim speed (default 10x real time)")
    p.add_argument("--flight-timeout", type=float, default=120.0, metavar="S",
                   help="wall-clock seconds to wait for the landing (default 120)")
    p.add_argument("--controller", default=None, metavar="NAME", help="autopilot controller")


def run_demo_cli(args: argparse.Namespace) -> int:
    try:
        code, _ = run_demo(args.mission, args.out, speed=args.speed, timeout_s=args.flight_timeout,
                           controller=args.controller)
    except (OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return code
