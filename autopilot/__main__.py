"""``python -m autopilot``: the flight-stack process (entry point: parse arguments, wire objects, run).

Endpoints and numbering (ARCHITECTURE.md, processes and links), instance N (default 0):

- simulator: UDP ``127.0.0.1:4560+N`` (``--sim HOST:PORT``);
- system id N+1, component id 1;
- UDP out to ``127.0.0.1:14550`` (QGroundControl, MAVProxy) and ``127.0.0.1:14540+N`` (MAVSDK; N <= 9,
  as PX4: above 9 that port would collide with 14550, so it is left out), plus every ``--out udp:HOST:PORT``;
  ``--no-default-outs`` drops the two defaults (tests);
- UDP server on ``BIND:5760+10N`` (``--gcs-port P``; 0 = any free port, logged; ``--no-gcs-server``);
- ``--serial DEVICE[:BAUD]`` (default 57600 baud).

``--personality px4|generic`` (default ``px4``): the MAVLink identity ground stations see
(:mod:`autopilot.shell.personality`): ``px4`` is what QGroundControl's PX4 plugin flies; ``generic`` is
``MAV_AUTOPILOT_GENERIC``.

MAVLink 2 message signing is off unless a key is given (``--signing-key``, ``--signing-key-file``, or
SETUP_SIGNING on a secure link); what it does is described in :mod:`autopilot.shell.signing`.

``python -m autopilot replay LOG`` re-runs the estimator on a simulator frame log instead
(:mod:`autopilot.shell.replay`).

Exit codes: 0 after SIGINT/SIGTERM, 2 for bad input (an option, a file, a port in use) with one
error line naming the option and the value.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, NoReturn

from autopilot.cli_args import int_in, positive

if TYPE_CHECKING:
    from autopilot.flight.core import AutopilotCore
    from autopilot.flight.script import ScriptedStart
    from autopilot.model.params import ParamStore
    from autopilot.shell.loop import AutopilotShell, ShellConfig
    from autopilot.shell.signing import SigningManager
    from autopilot.shell.storage import VehicleStorage

PROG = "python -m autopilot"
log = logging.getLogger("autopilot")

SIM_PORT_BASE = 4560
GCS_SERVER_PORT_BASE = 5760
GCS_SERVER_PORT_STEP = 10
QGC_PORT = 14550
MAVSDK_PORT_BASE = 14540
MAX_MAVSDK_INSTANCE = 9
MAX_INSTANCE = 254
"""sysid = N + 1 <= 255."""


class UsageError(Exception):
    """Bad input: printed as one ``autopilot: error: ...`` line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"autopilot: error: {message} (see {self.prog} --help)\n")


def _host_port(text: str) -> tuple[str, int]:
    from autopilot.shell.endpoints import parse_host_port

    try:
        return parse_host_port(text, "address")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _udp_url(text: str) -> tuple[str, int]:
    from autopilot.shell.endpoints import parse_udp_url

    if not (text.startswith("udp:") or text.startswith("udpout:")):
        raise argparse.ArgumentTypeError(f"expected udp:HOST:PORT, got {text!r}")
    try:
        return parse_udp_url(text, f"address {text!r}")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _serial(text: str) -> tuple[str, int]:
    from autopilot.shell.endpoints import parse_serial_spec

    try:
        return parse_serial_spec(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _endpoint_selectors(text: str) -> tuple[str, ...]:
    from autopilot.shell.signing import ENDPOINT_KINDS

    out = tuple(s.strip() for s in text.split(",") if s.strip())
    for s in out:
        if s not in ENDPOINT_KINDS and not any(s.startswith(k + ":") for k in ENDPOINT_KINDS):
            raise argparse.ArgumentTypeError(f"{s!r} is neither an endpoint kind ({', '.join(ENDPOINT_KINDS)}) "
                                             f"nor an endpoint name such as udp-out:127.0.0.1:14550")
    return out


def _signing_key(text: str) -> bytes:
    from autopilot.shell.signing import SigningKeyError, parse_key

    try:
        return parse_key(text)
    except SigningKeyError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="quadpilot flight stack: flies the vehicle of `python -m sitl` in lockstep "
                                       "and talks MAVLink 2 to ground stations (QGroundControl, MAVProxy, MAVSDK).")
    p.add_argument("--instance", type=int_in(0, MAX_INSTANCE), default=0, metavar="N",
                   help="instance number: system id N+1, default ports offset by N (default 0)")
    p.add_argument("--sim", type=_host_port, default=None, metavar="HOST:PORT",
                   help="the simulator's UDP address (default 127.0.0.1:4560+N)")
    p.add_argument("--out", type=_udp_url, action="append", default=[], metavar="udp:HOST:PORT",
                   help="also send MAVLink to this UDP address (repeatable); defaults 127.0.0.1:14550 and "
                        "127.0.0.1:14540+N are always included unless --no-default-outs")
    p.add_argument("--no-default-outs", action="store_true", help="do not send to 14550 and 14540+N")
    p.add_argument("--gcs-port", type=int_in(0, 65535), default=None, metavar="P",
                   help="UDP port where ground stations connect (default 5760+10N; 0 = any free port, logged)")
    p.add_argument("--no-gcs-server", action="store_true", help="no UDP server endpoint")
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                   help="local address of the ground-station sockets (default 127.0.0.1)")
    p.add_argument("--serial", type=_serial, default=None, metavar="DEVICE[:BAUD]",
                   help="a serial MAVLink endpoint (pyserial; default 57600 baud)")
    p.add_argument("--personality", choices=("px4", "generic"), default="px4",
                   help="MAVLink identity: px4 (default; QGroundControl's PX4 plugin: modes, guided actions, "
                        "Start Mission) or generic (MAV_AUTOPILOT_GENERIC)")
    p.add_argument("--controller", default="fl", metavar="NAME",
                   help="the position/attitude controller: fl (feedback linearization, default), adaptive, geometric")
    p.add_argument("--airframe", type=Path, default=None, metavar="FILE",
                   help="airframe TOML (the nominal model; default: the paper's quad_x_paper)")
    p.add_argument("--params", type=Path, default=None, metavar="FILE",
                   help="parameter file: loaded at start if it exists, rewritten (atomically) on every PARAM_SET "
                        "(default with --storage: DIR/params.params); without --storage, uploaded missions are "
                        "kept beside it as STEM.mission.json")
    p.add_argument("--storage", type=Path, default=None, metavar="DIR",
                   help="this vehicle's storage: parameters (params.params, unless --params) and uploaded "
                        "missions (mission.json), kept across restarts; created if missing (default: none, "
                        "unless --params)")
    p.add_argument("--mission", type=Path, default=None, metavar="FILE",
                   help="load this mission at start (QGC WPL 110 .waypoints; every line is an item)")
    p.add_argument("--script", type=Path, default=None, metavar="FILE",
                   help="timed commands in simulated time (a scripted start for repeatable flights)")
    p.add_argument("--stall-timeout", type=positive, default=1.0, metavar="S",
                   help="report the simulator as stalled after S wall-clock seconds without frames (default 1)")
    p.add_argument("--pin-cpu", type=int_in(0, 4095), default=None, metavar="K",
                   help="pin this process to CPU K (os.sched_setaffinity)")
    _add_signing_arguments(p)
    p.add_argument("--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR"),
                   help="stderr log level (default INFO)")
    return p


def _add_signing_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("MAVLink 2 message signing (off unless a key is given; MAVSDK cannot sign)")
    g.add_argument("--signing-key", type=_signing_key, default=None, metavar="HEX64",
                   help="sign and verify with this 32-byte key (64 hex digits; visible to `ps`: prefer "
                        "--signing-key-file); wins over the key file's content")
    g.add_argument("--signing-key-file", type=Path, default=None, metavar="FILE",
                   help="the key (64 hex digits), if the file exists; a key set by SETUP_SIGNING is saved "
                        "there (mode 0600). The signing timestamp is kept in FILE.timestamp (else next to "
                        "--params, as PARAMS.signing-timestamp)")
    g.add_argument("--signing-allow-unsigned", action="store_true",
                   help="accept unsigned frames on signed links too (signed ones are still verified); "
                        "RADIO_STATUS is always accepted unsigned")
    g.add_argument("--signing-links", type=_endpoint_selectors, default=None, metavar="LIST",
                   help="comma-separated endpoint kinds (udp-out, udp-server, serial) or names whose links "
                        "sign and verify while a key is set (default: all)")
    g.add_argument("--signing-secure-links", type=_endpoint_selectors, default=("serial",), metavar="LIST",
                   help="endpoint kinds or names where SETUP_SIGNING (addressed to us) may set the key "
                        "(default: serial)")


def resolve_outs(instance: int, extra: Sequence[tuple[str, int]], defaults: bool) -> tuple[tuple[str, int], ...]:
    """The UDP out targets: the defaults of ARCHITECTURE.md (unless dropped), then ``extra``, no duplicates."""
    outs: list[tuple[str, int]] = []
    if defaults:
        outs.append(("127.0.0.1", QGC_PORT))
        if instance <= MAX_MAVSDK_INSTANCE:
            outs.append(("127.0.0.1", MAVSDK_PORT_BASE + instance))
    for target in extra:
        if target not in outs:
            outs.append(target)
    return tuple(outs)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["replay"]:
        from autopilot.shell.replay import main as replay_main
        return replay_main(argv[1:])
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=getattr(logging, args.log_level), stream=sys.stderr,
                        format="%(asctime)s %(name)s %(levelname)s: %(message)s")
    try:
        return run(args)
    except UsageError as exc:
        print(f"autopilot: error: {exc}", file=sys.stderr)
        return 2


def run(args: argparse.Namespace) -> int:
    # Imported here so that --help and argument errors stay fast.
    from autopilot.shell.endpoints import EndpointError
    from autopilot.shell.loop import AutopilotShell, FrameHook

    storage, args.params = _storage(args.storage, args.params)
    core, store = _build_core(args)
    signing = _signing_manager(args)
    before_step: FrameHook | None = None
    if args.mission is not None or args.script is not None:
        before_step = _scripted_start(core, args.mission, args.script)
    config = _shell_config(args, storage)
    if args.pin_cpu is not None:
        _pin_cpu(args.pin_cpu)
    try:
        shell = AutopilotShell(config, core, store, before_step=before_step)
    except (EndpointError, OSError) as exc:
        raise UsageError(str(exc.strerror or exc) if isinstance(exc, EndpointError) else str(exc)) from None
    shell.hub.set_signing(signing)
    if signing.active:
        log.info("message signing on (key from %s) on %s; unsigned frames %s", signing.key_source,
                 ", ".join(signing.options.signed_links),
                 "accepted" if args.signing_allow_unsigned else "rejected (except RADIO_STATUS)")
    _serve(shell)
    return 0


def _build_core(args: argparse.Namespace) -> tuple[AutopilotCore, ParamStore]:
    """The flight core with its airframe, controller and parameters (``--params`` loaded when it exists)."""
    from autopilot.control import CONTROLLER_NAMES
    from autopilot.flight.core import AutopilotCore
    from autopilot.flight.param_table import make_param_store
    from autopilot.model.vehicle import AirframeError, load_airframe
    from autopilot.shell.param_file import ParamFileError, load_params

    if args.controller not in CONTROLLER_NAMES:
        raise UsageError(f"argument --controller: unknown controller {args.controller!r}; choose one of "
                         f"{', '.join(CONTROLLER_NAMES)}")
    try:
        airframe = load_airframe(args.airframe)
    except AirframeError as exc:
        raise UsageError(f"argument --airframe: {exc}") from None
    store = make_param_store()
    if args.params is not None and args.params.exists():
        try:
            applied = load_params(args.params, store)
        except (OSError, ParamFileError) as exc:
            raise UsageError(f"argument --params: {exc}") from None
        log.info("parameters: %d values loaded from %s", applied, args.params)
    return AutopilotCore(airframe, store, controller=args.controller), store


def _signing_manager(args: argparse.Namespace) -> SigningManager:
    """Message signing as the ``--signing-*`` options ask."""
    from autopilot.shell.signing import ENDPOINT_KINDS, SigningKeyError, SigningManager, SigningOptions

    try:
        return SigningManager(SigningOptions(
            key=args.signing_key, key_file=args.signing_key_file,
            timestamp_file=SigningOptions.default_timestamp_file(args.signing_key_file, args.params),
            allow_unsigned=args.signing_allow_unsigned,
            signed_links=args.signing_links if args.signing_links is not None else ENDPOINT_KINDS,
            secure_links=args.signing_secure_links))
    except SigningKeyError as exc:
        raise UsageError(f"argument --signing-key-file: {exc}") from None


def _shell_config(args: argparse.Namespace, storage: VehicleStorage | None) -> ShellConfig:
    """The I/O shell's addresses and timeouts: ARCHITECTURE.md's defaults for instance N, or the options'."""
    from autopilot.shell.loop import ShellConfig
    from autopilot.shell.personality import Personality

    n = args.instance
    return ShellConfig(
        sysid=n + 1, compid=1,
        sim_address=args.sim if args.sim is not None else ("127.0.0.1", SIM_PORT_BASE + n),
        outs=resolve_outs(n, args.out, not args.no_default_outs),
        bind_host=args.bind,
        gcs_port=None if args.no_gcs_server else (
            args.gcs_port if args.gcs_port is not None else GCS_SERVER_PORT_BASE + GCS_SERVER_PORT_STEP * n),
        serial=args.serial,
        params_path=args.params,
        storage=storage,
        stall_timeout_s=args.stall_timeout,
        personality=Personality.from_name(args.personality),
    )


def _pin_cpu(cpu: int) -> None:
    """``--pin-cpu``: run on that CPU only."""
    try:
        available = sorted(os.sched_getaffinity(0))
        if cpu not in available:
            raise UsageError(f"argument --pin-cpu: {cpu} is not one of the CPUs this process may use "
                             f"{available}")
        os.sched_setaffinity(0, {cpu})
    except OSError as exc:
        raise UsageError(f"argument --pin-cpu: {exc}") from None


def _serve(shell: AutopilotShell) -> None:
    """Run the shell until SIGINT/SIGTERM; then save, close and log the run's counters."""
    def stop(signum: int, _frame: FrameType | None) -> None:
        log.info("%s: stopping", signal.Signals(signum).name)
        shell.request_stop()

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    for ep in shell.endpoints:
        log.info("MAVLink endpoint %s", ep.name)
    cpu0 = time.process_time()
    try:
        shell.run()
    finally:
        cpu_s = time.process_time() - cpu0
        shell.hub.save_signing()
        shell.close()
        s = shell.sim.stats
        t = shell.hub.totals()
        per_frame_us = 1e6 * cpu_s / s.frames if s.frames else 0.0
        log.info("stopped: %d frames, %d repeats, %d resets, %d core errors; CPU %.1f s (%.0f us per frame); "
                 "%d commands acknowledged; ground-station messages %d, bad %d, unknown %d, for others %d, "
                 "rejected by signing %d",
                 s.frames, s.repeats, s.resets, s.core_errors, cpu_s, per_frame_us,
                 shell.dispatcher.commands_acked, t.messages, t.bad_data, t.unknown, t.foreign, t.signing_rejected)


def _storage(directory: Path | None, params: Path | None) -> tuple[VehicleStorage | None, Path | None]:
    """The vehicle's storage and parameter file from ``--storage`` and ``--params`` (see their help)."""
    from autopilot.shell.storage import PARAMS_FILE_NAME, VehicleStorage

    if directory is None:
        return (None if params is None else VehicleStorage.beside_params(params)), params
    if directory.exists() and not directory.is_dir():
        raise UsageError(f"argument --storage: {directory} exists and is not a directory")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"argument --storage: cannot create {directory}: {exc.strerror or exc}") from None
    log.info("storage: %s", directory)
    return VehicleStorage(directory), params if params is not None else directory / PARAMS_FILE_NAME


def _scripted_start(core: AutopilotCore, mission: Path | None, script: Path | None) -> ScriptedStart:
    """The scripted start of :mod:`autopilot.flight.script`: a mission and timed commands in simulated time,
    applied right before each new frame's step (the in-process runner does the same)."""
    from autopilot.flight.script import ScriptedStart, ScriptError, load_script
    from autopilot.mission.plan_file import PlanFileError, load_plan

    items = None
    if mission is not None:
        try:
            items = load_plan(mission)
        except (OSError, PlanFileError) as exc:
            raise UsageError(f"argument --mission: {exc}") from None
        log.info("mission: %d items from %s (installed on the first frame)", len(items), mission)
    steps = None
    if script is not None:
        try:
            steps = load_script(script)
        except ScriptError as exc:
            raise UsageError(f"argument --script: {exc}") from None
        log.info("script: %d timed commands from %s", len(steps), script)
    return ScriptedStart(core, items, steps)


if __name__ == "__main__":
    sys.exit(main())
