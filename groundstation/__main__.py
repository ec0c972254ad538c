"""``python -m groundstation``: the ground-station CLI (argument parsing and wiring only).

    python -m groundstation [--connect URL] [--instance N] [--sysid S] [--json] [--timeout S] [--tlog FILE] COMMAND

``--connect`` takes a pymavlink connection string (default ``udpout:127.0.0.1:5760``, the autopilot's server
port; ``--instance N`` selects 5760+10N). ``--timeout`` is how long to wait for the vehicle's heartbeat.

Commands: status, watch, mission {upload,download,clear,start,check}, fence {upload,download,clear},
rally {upload,download,clear}, arm, disarm, takeoff, land, rtl, hold, mode, goto, param {list,get,set,save,load},
wait {mission-complete,landed,disarmed}, launch, demo. ``fence`` and ``rally`` read and write the ``geoFence`` and
``rallyPoints`` sections of a QGroundControl ``.plan`` file; ``mission upload x.plan`` uploads the mission and,
when the file has those sections, the fence and rally lists too (as QGroundControl does: an empty section clears).

Exit codes: 0 success; 1 the vehicle refused or did not answer (the reason, a MAV_RESULT or MISSION_ACK
type name, is printed); 2 usage or input error (nothing is sent to the vehicle). ``--json`` prints data as
JSON on stdout (errors too, as ``{"error": ..., "exit_code": ...}``); messages for people go to stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from groundstation.client import (
    MAV_MISSION_TYPE_FENCE,
    MAV_MISSION_TYPE_RALLY,
    ClientError,
    RefusedError,
    VehicleClient,
    default_url,
    mission_result_name,
)
from groundstation.missionfile import (
    Mission,
    MissionFileError,
    format_mission,
    mission_format,
    parse_mission,
)
from groundstation.modes import CLI_MODE_NAMES, ModeError
from groundstation.paramfile import ParamFileError, format_param_file, format_value, parse_param_file

if TYPE_CHECKING:
    from rich.console import Console

    from groundstation.telemetry import VehicleSnapshot

EXIT_OK = 0
EXIT_VEHICLE = 1
EXIT_USAGE = 2
WAIT_CONDITIONS = ("mission-complete", "landed", "disarmed")
STATUS_MESSAGES = (33, 1, 147, 24, 245, 42, 242, 162)
"""Requested once for `status` (GLOBAL_POSITION_INT, SYS_STATUS, BATTERY_STATUS, GPS_RAW_INT, EXTENDED_SYS_STATE,
MISSION_CURRENT, HOME_POSITION, FENCE_STATUS) so the answer does not wait for the 1 Hz streams."""
STATUS_COLLECT_S = 1.5


class UsageError(Exception):
    """Bad input found after parsing (exit 2)."""


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not finite")
    return value


def _positive_float(text: str) -> float:
    value = _finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return value


def _instance(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 0 <= value <= 5000:
        raise argparse.ArgumentTypeError(f"instance {value} is outside 0..5000")
    return value


def _sysid(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= value <= 255:
        raise argparse.ArgumentTypeError(f"system id {value} is outside 1..255")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m groundstation",
        description="quadpilot ground station: a MAVLink command-line client for any MAVLink vehicle.",
        epilog="Exit codes: 0 success, 1 the vehicle refused or timed out (reason printed), 2 usage or input error.")
    parser.add_argument("--connect", metavar="URL", default=None,
                        help="pymavlink connection string (default udpout:127.0.0.1:5760+10*INSTANCE: the autopilot's"
                             " server port; e.g. udpin:0.0.0.0:14550, tcp:HOST:PORT, /dev/ttyUSB0)")
    parser.add_argument("--instance", type=_instance, default=0, metavar="N",
                        help="vehicle instance N: the default URL becomes udpout:127.0.0.1:5760+10N")
    parser.add_argument("--sysid", type=_sysid, default=None, metavar="S",
                        help="talk to system id S only (default: the first vehicle heard)")
    parser.add_argument("--json", action="store_true", help="print data as JSON on stdout")
    parser.add_argument("--timeout", dest="link_timeout_s", type=_positive_float, default=5.0, metavar="S",
                        help="seconds to wait for the vehicle's heartbeat (default 5)")
    parser.add_argument("--tlog", metavar="FILE", default=None, help="write every received message to a .tlog")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def add(name: str, help_text: str) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.add_argument("--json", action="store_true", default=argparse.SUPPRESS, help="print data as JSON")
        return p

    add("status", "mode, armed, landed state, position, battery, GPS, mission progress")
    watch = add("watch", "a live, refreshing view of the status until Ctrl-C")
    watch.add_argument("--rate", type=_positive_float, default=4.0, metavar="HZ", help="refresh rate (default 4)")
    watch.add_argument("--duration", type=_positive_float, default=None, metavar="S", help=argparse.SUPPRESS)

    _add_mission_parser(add)
    _add_list_parsers(add)

    _add_flight_parsers(add)

    _add_param_parser(add)

    wait = add("wait", "block until the condition holds; exit 0, or 1 on timeout")
    wait.add_argument("condition", choices=WAIT_CONDITIONS)
    wait.add_argument("--timeout", dest="wait_timeout_s", type=_positive_float, default=None, metavar="S",
                      help="give up after S seconds (exit 1); default: no limit")

    _add_process_parsers(sub)
    return parser


def _add_mission_parser(add: Callable[[str, str], argparse.ArgumentParser]) -> None:
    """``mission upload|download|check|clear|start``."""
    mission = add("mission", "upload, download, clear or start the mission")
    msub = mission.add_subparsers(dest="mission_command", metavar="ACTION", required=True)
    up = msub.add_parser("upload", help="upload a QGC WPL 110 (.waypoints, .txt) or QGroundControl .plan file")
    up.add_argument("file", metavar="FILE")
    up.add_argument("--json", action="store_true", default=argparse.SUPPRESS)
    down = msub.add_parser("download", help="download the mission to FILE (format from the extension)")
    down.add_argument("file", metavar="FILE")
    down.add_argument("--json", action="store_true", default=argparse.SUPPRESS)
    check = msub.add_parser("check", help="read and check FILE without connecting (exit 2 if it has an error)")
    check.add_argument("file", metavar="FILE")
    check.add_argument("--json", action="store_true", default=argparse.SUPPRESS)
    for name, text in (("clear", "clear the vehicle's mission"), ("start", "start the mission (MISSION_START)")):
        p = msub.add_parser(name, help=text)
        p.add_argument("--json", action="store_true", default=argparse.SUPPRESS)


def _add_list_parsers(add: Callable[[str, str], argparse.ArgumentParser]) -> None:
    """``fence`` and ``rally`` {upload FILE, download FILE, clear}."""
    for list_name, what in (("fence", "the geofence"), ("rally", "the rally points")):
        lst = add(list_name, f"upload, download or clear {what} (a QGroundControl .plan file)")
        lsub = lst.add_subparsers(dest="list_command", metavar="ACTION", required=True)
        for name, text in (("upload", f"upload {what} of a .plan file"),
                           ("download", f"download {what} to a .plan file"), ("clear", f"clear {what}")):
            p = lsub.add_parser(name, help=text)
            if name != "clear":
                p.add_argument("file", metavar="FILE")
            p.add_argument("--json", action="store_true", default=argparse.SUPPRESS)


def _add_flight_parsers(add: Callable[[str, str], argparse.ArgumentParser]) -> None:
    """The flight commands: arm, disarm, takeoff, land, rtl, hold, mode, goto."""
    add("arm", "arm the motors")
    disarm = add("disarm", "disarm the motors")
    disarm.add_argument("--force", action="store_true", help="force disarm, even in the air (kill)")
    takeoff = add("takeoff", "take off to ALT_M metres above home (default: the vehicle's takeoff altitude)")
    takeoff.add_argument("alt_m", type=_positive_float, nargs="?", default=None, metavar="ALT_M")
    add("land", "land where the vehicle is")
    add("rtl", "return to launch (and land)")
    add("hold", "hold position (HOLD/LOITER)")
    mode = add("mode", f"set the flight mode: {', '.join(CLI_MODE_NAMES)} (aliases LOITER=HOLD, AUTO=MISSION)")
    mode.add_argument("name", metavar="NAME")
    goto = add("goto", "fly to LAT LON ALT (DO_REPOSITION; ALT above mean sea level unless --relative)")
    goto.add_argument("lat", type=_finite_float, metavar="LAT", help="latitude, degrees")
    goto.add_argument("lon", type=_finite_float, metavar="LON", help="longitude, degrees")
    goto.add_argument("alt", type=_finite_float, metavar="ALT", help="altitude, metres (AMSL, or above home)")
    goto.add_argument("--relative", action="store_true", help="ALT is metres above home")


def _add_param_parser(add: Callable[[str, str], argparse.ArgumentParser]) -> None:
    """``param list|get|set|save|load``."""
    param = add("param", "list, get, set, save or load parameters")
    psub = param.add_subparsers(dest="param_command", metavar="ACTION", required=True)
    for name, text in (("list", "list all parameters"),):
        p = psub.add_parser(name, help=text)
        p.add_argument("--json", action="store_true", default=argparse.SUPPRESS)
    pget = psub.add_parser("get", help="print one parameter")
    pget.add_argument("name", metavar="NAME")
    pget.add_argument("--json", action="store_true", default=argparse.SUPPRESS)
    pset = psub.add_parser("set", help="set one parameter (the vehicle's echo is checked)")
    pset.add_argument("name", metavar="NAME")
    pset.add_argument("value", type=_finite_float, metavar="VALUE")
    pset.add_argument("--json", action="store_true", default=argparse.SUPPRESS)
    psave = psub.add_parser("save", help="save all parameters to FILE (QGroundControl .params format)")
    psave.add_argument("file", metavar="FILE")
    psave.add_argument("--json", action="store_true", default=argparse.SUPPRESS)
    pload = psub.add_parser("load", help="set the parameters in FILE (QGC .params or MAVProxy NAME VALUE)")
    pload.add_argument("file", metavar="FILE")
    pload.add_argument("--json", action="store_true", default=argparse.SUPPRESS)


def _add_process_parsers(sub: Any) -> None:
    """``launch`` and ``demo``: the commands that start processes."""
    from groundstation.launcher import add_launch_arguments
    launch = sub.add_parser("launch", help="start sitl and autopilot processes (N vehicles) until Ctrl-C",
                            description="Start `python -m sitl` and `python -m autopilot` per instance, wait until "
                                        "each vehicle's heartbeat is heard, print how to connect ground stations, "
                                        "and stop everything on Ctrl-C/SIGTERM or when a process dies.")
    add_launch_arguments(launch)
    demo = sub.add_parser("demo", help="fly an example mission on a fresh stack and write a plot and a .tlog",
                          description="The `make demo` flow: start the stack faster than real time, upload a "
                                      "mission, arm, start, wait for the landing, print a flight summary, write "
                                      "a plot (PNG) and a telemetry log (.tlog), stop the stack.")
    from groundstation.demo import add_demo_arguments
    add_demo_arguments(demo)


# ------------------------------------------------------------------------------------------------ helpers


def _clean(value: Any) -> Any:
    """JSON-safe: NaN/inf -> None, tuples -> lists, frozensets -> sorted lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, (set, frozenset)):
        return sorted(_clean(v) for v in value)
    return value


class Cli:
    """One CLI run: the parsed arguments, the output consoles and (lazily) the vehicle connection."""

    def __init__(self, args: argparse.Namespace) -> None:
        self.args = args
        self.json: bool = bool(args.json)
        self.url: str = args.connect or default_url(args.instance)
        self._client: VehicleClient | None = None
        self._out: Console | None = None
        self._err: Console | None = None

    @property
    def out(self) -> Console:
        if self._out is None:
            from rich.console import Console
            self._out = Console(highlight=False)
        return self._out

    @property
    def err(self) -> Console:
        if self._err is None:
            from rich.console import Console
            self._err = Console(stderr=True, highlight=False)
        return self._err

    def client(self) -> VehicleClient:
        if self._client is None:
            client = VehicleClient(self.url, sysid=self.args.sysid, tlog=self.args.tlog)
            self._client = client
            client.connect(self.args.link_timeout_s)
        return self._client

    def close(self) -> None:
        if self._client is not None:
            self._client.close()

    def emit(self, data: Any, text: str | None = None) -> None:
        """Data: JSON on stdout with --json, else ``text`` for people (stdout)."""
        if self.json:
            print(json.dumps(_clean(data), indent=2, sort_keys=False))
        elif text is not None:
            self.out.print(text, markup=False, highlight=False, soft_wrap=True)

    def note(self, text: str) -> None:
        """A message for people, on stderr."""
        self.err.print(text, markup=False, highlight=False, soft_wrap=True)


def _read_mission(path: str) -> Mission:
    """The mission in ``path``; UsageError (exit 2) for a bad name, an unreadable or a wrong file."""
    try:
        fmt = mission_format(path)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UsageError(f"{path}: cannot read: {exc}") from None
    try:
        return parse_mission(text, fmt, source=path)
    except MissionFileError as exc:
        raise UsageError(f"refused before sending anything: {exc}") from None


def _write_atomically(path: str, text: str) -> None:
    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise UsageError(f"{path}: cannot write: {exc}") from None


def _ack_data(command: str, ack: Any) -> dict[str, Any]:
    return {"command": command, "result": ack.result_name}


# ------------------------------------------------------------------------------------------------ commands


def cmd_status(cli: Cli) -> int:
    from groundstation.display import status_table
    from groundstation.telemetry import snapshot_dict

    client = cli.client()
    for message_id in STATUS_MESSAGES:
        client.request_message(message_id)

    def complete(s: VehicleSnapshot) -> bool:
        fence_known = s.fence is not None and (not s.fence.present or s.fence.breach_status is not None)
        return (s.position is not None and s.battery is not None and s.gps is not None and s.landed_state is not None
                and s.mission.seq is not None and s.home is not None and fence_known)

    client.wait_until(complete, STATUS_COLLECT_S)
    snap = client.snapshot
    if cli.json:
        cli.emit(snapshot_dict(snap))
    else:
        cli.out.print(status_table(snap, title=f"{cli.url}"))
    return EXIT_OK


def cmd_watch(cli: Cli) -> int:
    from groundstation.watch import run_watch

    return run_watch(cli.client(), cli.out, cli.args.rate, cli.args.duration)


def cmd_mission(cli: Cli) -> int:
    action = cli.args.mission_command
    if action == "check":
        mission = _read_mission(cli.args.file)
        for note in mission.notes:
            cli.note(f"note: {note}")
        cli.emit({"file": cli.args.file, "items": len(mission.items), "home": _clean(asdict(mission.home))
                  if mission.home else None}, f"{cli.args.file}: {len(mission.items)} mission items, ok")
        return EXIT_OK
    if action == "upload":
        return _mission_upload(cli)
    if action == "download":
        return _mission_download(cli)
    client = cli.client()
    if action == "clear":
        client.clear_mission()
        cli.emit({"command": "mission clear", "result": "MAV_MISSION_ACCEPTED"}, "mission cleared")
        return EXIT_OK
    ack = client.start_mission()
    cli.emit(_ack_data("mission start", ack), "mission started")
    return EXIT_OK


def _transfer_data(client: VehicleClient) -> dict[str, Any]:
    """The last transfer's retries and round trip, for --json output."""
    t = client.last_transfer
    if t is None:
        return {}
    return {"retries": t.retries, "rtt_ms": None if t.srtt_ms is None else round(t.srtt_ms, 2),
            "seconds": round(t.elapsed_s, 3)}


def _transfer_text(client: VehicleClient) -> str:
    """`` (3 retries, RTT 1.2 ms, 0.42 s)``: how the last transfer went (lossy links), for the text output."""
    t = client.last_transfer
    return "" if t is None else f" ({t.summary()})"


def _mission_upload(cli: Cli) -> int:
    from groundstation.display import PROGRESS_MIN_ITEMS, TransferProgress

    path = cli.args.file
    mission = _read_mission(path)  # refused here, before connecting, if the file has an error
    for note in mission.notes:
        cli.note(f"note: {note}")
    client = cli.client()
    lists: dict[str, int] = {}
    for kind, items in (("fence", mission.fence), ("rally", mission.rally)):
        if items is not None:  # the .plan's geoFence / rallyPoints first: the mission is checked against the fence
            _upload_list(cli, kind, items, path)
            lists[kind] = len(items)
    show = (not cli.json and len(mission.items) >= PROGRESS_MIN_ITEMS and cli.err.is_terminal)
    try:
        with TransferProgress(cli.err, f"uploading {Path(path).name}", show) as bar:
            client.upload_mission(mission.items, progress=bar.update)
    except RefusedError as exc:
        if exc.seq is not None:
            raise RefusedError(f"{exc} (item {exc.seq} is {mission.location_of(exc.seq)} of {path}); the vehicle "
                               "keeps its previous mission", exc.result, exc.seq) from None
        raise
    data: dict[str, Any] = {"file": path, "items": len(mission.items), "system_id": client.sysid,
                            "result": "MAV_MISSION_ACCEPTED", **{f"{k}_items": n for k, n in lists.items()},
                            **_transfer_data(client)}
    texts = [f"uploaded {len(mission.items)} mission items from {path} to system {client.sysid}"
             f"{_transfer_text(client)}"]
    texts += [f"uploaded {n} {_LIST_WHAT[k]} from {path} to system {client.sysid}" for k, n in lists.items()]
    cli.emit(data, "\n".join(texts))
    return EXIT_OK


_LIST_TYPES = {"fence": MAV_MISSION_TYPE_FENCE, "rally": MAV_MISSION_TYPE_RALLY}
_LIST_WHAT = {"fence": "fence items", "rally": "rally points"}


def _upload_list(cli: Cli, kind: str, items: Sequence[Any], path: str) -> None:
    """Upload the fence or rally list ``items`` (RefusedError naming the list and the item)."""
    client = cli.client()
    try:
        client.upload_mission(items, mission_type=_LIST_TYPES[kind])
    except RefusedError as exc:
        at = f" at item {exc.seq}" if exc.seq is not None else ""
        why = mission_result_name(exc.result) if exc.result is not None else str(exc)
        raise RefusedError(f"{kind} upload refused{at}: {why}; the vehicle keeps its previous {kind}",
                           exc.result, exc.seq) from None


def cmd_list(kind: str) -> Callable[[Cli], int]:
    """``fence`` / ``rally`` {upload,download,clear}: the fence or rally list, in a .plan's section."""
    def run(cli: Cli) -> int:
        action = cli.args.list_command
        if action == "upload":
            mission = _read_mission(cli.args.file)
            items = mission.fence if kind == "fence" else mission.rally
            if items is None:
                raise UsageError(f"{cli.args.file}: no {'geoFence' if kind == 'fence' else 'rallyPoints'} section")
            _upload_list(cli, kind, items, cli.args.file)
            cli.emit({"file": cli.args.file, "list": kind, "items": len(items), "system_id": cli.client().sysid,
                      "result": "MAV_MISSION_ACCEPTED"},
                     f"uploaded {len(items)} {_LIST_WHAT[kind]} from {cli.args.file} to system {cli.client().sysid}")
            return EXIT_OK
        client = cli.client()
        if action == "clear":
            client.clear_mission(mission_type=_LIST_TYPES[kind])
            cli.emit({"command": f"{kind} clear", "result": "MAV_MISSION_ACCEPTED"}, f"{kind} cleared")
            return EXIT_OK
        path = cli.args.file
        if mission_format(path) != "plan":
            raise UsageError(f"{path}: {kind} lists are written to a QGroundControl .plan file")
        items = tuple(client.download_mission(mission_type=_LIST_TYPES[kind]))
        mission = Mission(items=(), fence=items if kind == "fence" else None, rally=items if kind == "rally" else None)
        _write_atomically(path, format_mission(mission, "plan"))
        cli.emit({"file": path, "list": kind, "items": len(items), "system_id": client.sysid},
                 f"downloaded {len(items)} {_LIST_WHAT[kind]} from system {client.sysid} to {path}")
        return EXIT_OK
    return run


def _mission_download(cli: Cli) -> int:
    from groundstation.display import PROGRESS_MIN_ITEMS, TransferProgress
    from groundstation.missionfile import HomePosition

    path = cli.args.file
    try:
        fmt = mission_format(path)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    client = cli.client()
    with TransferProgress(cli.err, "downloading", not cli.json and cli.err.is_terminal) as bar:
        items = client.download_mission(progress=lambda done, total: bar.update(done, total)
                                        if total >= PROGRESS_MIN_ITEMS else None)
    home = client.home_position()
    if home is None:
        cli.note("warning: the vehicle sent no HOME_POSITION; home is written as 0, 0, 0")
    mission = Mission(items=tuple(items),
                      home=HomePosition(home.lat_deg, home.lon_deg, home.alt_amsl_m) if home is not None else None)
    ident = client.identity
    text = format_mission(mission, fmt, firmware_type=ident.autopilot if ident else 0,
                          vehicle_type=ident.vehicle_type if ident else 2)
    _write_atomically(path, text)
    transfer = _transfer_data(client), _transfer_text(client)
    cli.emit({"file": path, "items": len(items), "system_id": client.sysid,
              "home": _clean(asdict(mission.home)) if mission.home else None, **transfer[0]},
             f"downloaded {len(items)} mission items from system {client.sysid} to {path}{transfer[1]}")
    return EXIT_OK


def _simple(name: str, call: Callable[[VehicleClient], Any], done: str) -> Callable[[Cli], int]:
    def run(cli: Cli) -> int:
        ack = call(cli.client())
        cli.emit(_ack_data(name, ack), done)
        return EXIT_OK
    return run


def cmd_disarm(cli: Cli) -> int:
    ack = cli.client().disarm(force=cli.args.force)
    cli.emit(_ack_data("disarm", ack), "disarmed" if not cli.args.force else "force-disarmed")
    return EXIT_OK


def cmd_takeoff(cli: Cli) -> int:
    ack = cli.client().takeoff(cli.args.alt_m)
    alt = f" to {cli.args.alt_m:g} m above home" if cli.args.alt_m is not None else ""
    cli.emit({**_ack_data("takeoff", ack), "alt_rel_m": cli.args.alt_m}, f"taking off{alt}")
    return EXIT_OK


def cmd_mode(cli: Cli) -> int:
    name = cli.args.name
    try:
        ack = cli.client().set_mode(name)
    except ModeError as exc:
        raise UsageError(str(exc)) from None
    cli.emit({**_ack_data("mode", ack), "mode": name.upper()}, f"mode {name.upper()}")
    return EXIT_OK


def cmd_goto(cli: Cli) -> int:
    a = cli.args
    if not -90.0 <= a.lat <= 90.0:
        raise UsageError(f"goto: latitude {a.lat} is outside -90..90")
    if not -180.0 <= a.lon <= 180.0:
        raise UsageError(f"goto: longitude {a.lon} is outside -180..180")
    ack = cli.client().goto(a.lat, a.lon, a.alt, relative=a.relative)
    ref = "above home" if a.relative else "AMSL"
    cli.emit({**_ack_data("goto", ack), "lat_deg": a.lat, "lon_deg": a.lon, "alt_m": a.alt,
              "alt_reference": "home" if a.relative else "amsl"},
             f"going to {a.lat:.7f}, {a.lon:.7f}, {a.alt:g} m {ref}")
    return EXIT_OK


def cmd_param(cli: Cli) -> int:
    from groundstation.display import param_table

    action = cli.args.param_command
    if action == "load":
        try:
            wanted = parse_param_file(Path(cli.args.file).read_text(encoding="utf-8"), source=cli.args.file)
        except (OSError, UnicodeDecodeError) as exc:
            raise UsageError(f"{cli.args.file}: cannot read: {exc}") from None
        except ParamFileError as exc:
            raise UsageError(f"refused before sending anything: {exc}") from None
    if action in ("get", "set"):
        from groundstation.paramfile import check_name
        try:
            check_name(cli.args.name)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    client = cli.client()
    if action == "list":
        params = client.param_list()
        if cli.json:
            cli.emit([asdict(p) for p in params])
        else:
            cli.out.print(param_table(params))
        return EXIT_OK
    if action == "get":
        p = client.param_get(cli.args.name)
        cli.emit(asdict(p), f"{p.name} = {format_value(p.value, p.param_type)}")
        return EXIT_OK
    if action == "set":
        p = client.param_set(cli.args.name, cli.args.value)
        cli.emit(asdict(p), f"{p.name} = {format_value(p.value, p.param_type)}")
        return EXIT_OK
    if action == "save":
        params = client.param_list()
        _write_atomically(cli.args.file, format_param_file(params, client.sysid or 1, client.compid))
        cli.emit({"file": cli.args.file, "params": len(params), **_transfer_data(client)},
                 f"saved {len(params)} parameters to {cli.args.file}{_transfer_text(client)}")
        return EXIT_OK
    current = {p.name: p for p in client.param_list()}
    unknown = [p.name for p in wanted if p.name not in current]
    if unknown:
        raise UsageError(f"{cli.args.file}: the vehicle has no parameter {', '.join(unknown)}; nothing was set")
    changed = 0
    for p in wanted:
        have = current[p.name]
        from groundstation.paramfile import values_equal
        if values_equal(have.value, p.value, have.param_type):
            continue
        client.param_set(p.name, p.value, known=have)
        changed += 1
    cli.emit({"file": cli.args.file, "params": len(wanted), "changed": changed},
             f"loaded {cli.args.file}: {changed} parameters set, {len(wanted) - changed} already had that value")
    return EXIT_OK


def cmd_wait(cli: Cli) -> int:
    condition = cli.args.condition
    client = cli.client()
    seen_airborne = [False]

    def holds(s: VehicleSnapshot) -> bool:
        if condition == "mission-complete":
            return s.mission.complete
        if condition == "disarmed":
            return s.armed is False
        if s.landed_state is not None and not s.on_ground and s.landed_state != 0:
            seen_airborne[0] = True
        # landed: on the ground and either disarmed or touched down after being airborne while we waited
        return s.on_ground and (s.armed is False or seen_airborne[0])

    for message_id in (245, 42):  # EXTENDED_SYS_STATE, MISSION_CURRENT: an answer without waiting for the streams
        client.request_message(message_id)
    if client.wait_until(holds, cli.args.wait_timeout_s):
        cli.emit({"condition": condition, "result": "ok"}, f"{condition}")
        return EXIT_OK
    s = client.snapshot
    raise WaitTimeoutError(f"wait {condition}: timed out after {cli.args.wait_timeout_s:g} s (mode {s.mode}, "
                       f"armed {s.armed}, landed state {s.landed_name}, mission {s.mission.state_name} "
                       f"item {s.mission.seq}/{s.mission.total})")


class WaitTimeoutError(ClientError):
    pass


def cmd_launch(cli: Cli) -> int:
    from groundstation.launcher import run_launch_cli

    return run_launch_cli(cli.args)


def cmd_demo(cli: Cli) -> int:
    from groundstation.demo import run_demo_cli

    return run_demo_cli(cli.args)


COMMANDS: dict[str, Callable[[Cli], int]] = {
    "status": cmd_status,
    "watch": cmd_watch,
    "mission": cmd_mission,
    "fence": cmd_list("fence"),
    "rally": cmd_list("rally"),
    "arm": _simple("arm", lambda c: c.arm(), "armed"),
    "disarm": cmd_disarm,
    "takeoff": cmd_takeoff,
    "land": _simple("land", lambda c: c.land(), "landing"),
    "rtl": _simple("rtl", lambda c: c.return_to_launch(), "returning to launch"),
    "hold": _simple("hold", lambda c: c.hold(), "holding position"),
    "mode": cmd_mode,
    "goto": cmd_goto,
    "param": cmd_param,
    "wait": cmd_wait,
    "launch": cmd_launch,
    "demo": cmd_demo,
}


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    cli = Cli(args)
    try:
        return COMMANDS[args.command](cli)
    except UsageError as exc:
        _report(cli, str(exc), EXIT_USAGE)
        return EXIT_USAGE
    except ClientError as exc:
        _report(cli, str(exc), EXIT_VEHICLE)
        return EXIT_VEHICLE
    except KeyboardInterrupt:
        cli.note("interrupted")
        return 130
    finally:
        cli.close()


def _report(cli: Cli, message: str, code: int) -> None:
    if cli.json:
        print(json.dumps({"error": message, "exit_code": code}))
    print(f"error: {message}", file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
