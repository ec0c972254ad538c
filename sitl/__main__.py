"""``python -m sitl``: the simulator process (entry point: parse, wire, run).

Commands (the first argument; ``serve`` when it is omitted, so ``python -m sitl --speed max`` serves):

- ``serve``: the lockstep server of :mod:`sitl.lockstep` on UDP ``127.0.0.1:4560 + N``.
- ``demo``: the scripted flight of :mod:`sitl.scenario`, in-process, printed as a table (``--figure``: its
  landing with and without ground effect).
- ``effects``: the bare plant's open-loop responses with each rotor aero effect on and off, as a figure.
- ``paper``: the paper's experiments (:mod:`sitl.experiments.paper`).
- ``sweep``: sweeps of in-process flights, serially or on Dask (:mod:`sitl.experiments.sweep`).

A new command is one more entry in :data:`COMMANDS` (name -> help, options, run).

Exit codes: 0 after a clean stop (SIGINT/SIGTERM or ``--max-time``), 2 for bad input (an option,
the airframe file, a port in use) with one error line naming the option or key and the value.
"""

from __future__ import annotations

import argparse
import logging
import math
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, NoReturn

import numpy as np

from autopilot.cli_args import int_in, number_in, positive
from autopilot.model.frames import DEFAULT_HOME, GeoPoint, Vec3
from autopilot.model.vehicle import AirframeError, load_airframe
from sitl.aero_args import add_aero_arguments
from sitl.physics import faults

if TYPE_CHECKING:
    from sitl.physics.plant import PlantConfig

PROG = "python -m sitl"
log = logging.getLogger("sitl")


class UsageError(Exception):
    """Bad input: printed as one ``sitl: error: ...`` line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        self.exit(2, f"sitl: error: {message} (see {self.prog} --help)\n")


# ---- argument types: each raises ArgumentTypeError with the value in the message -------------------------

def _floats(text: str, n: int, what: str) -> list[float]:
    parts = text.split(",")
    if len(parts) != n:
        raise argparse.ArgumentTypeError(f"expected {what} ({n} comma-separated numbers), got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what} (numbers), got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return values


def _home(text: str) -> GeoPoint:
    lat, lon, alt = _floats(text, 3, "LAT,LON,ALT")
    try:
        return GeoPoint(lat, lon, alt)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc} in {text!r}") from None


def _vec3(text: str) -> Vec3:
    n, e, d = _floats(text, 3, "N,E,D in m/s")
    return (n, e, d)


def _gust(text: str) -> tuple[float, float, Vec3]:
    start, duration, n, e, d = _floats(text, 5, "START,DURATION,N,E,D (s, s, m/s)")
    if start < 0.0 or duration <= 0.0:
        raise argparse.ArgumentTypeError(f"START must be >= 0 and DURATION > 0 s, got {text!r}")
    return (start, duration, (n, e, d))


def _fault(text: str) -> faults.Fault:
    try:
        return faults.parse_fault(text)
    except faults.FaultError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _nonnegative(text: str) -> float:
    return number_in(text, 0.0, 1e6)


def _speed(text: str) -> float | None:
    if text == "max":
        return None
    try:
        return positive(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"expected 'max' or a factor > 0 (1 = real time), got {text!r}") from None


# ---- serve ------------------------------------------------------------------------------------------------

def configure_serve(p: argparse.ArgumentParser) -> None:
    p.add_argument("--instance", type=int_in(0, 60975), default=0, metavar="N",
                   help="instance number: listen on UDP 4560+N (default 0)")
    p.add_argument("--port", type=int_in(0, 65535), default=None, metavar="P",
                   help="listen on this UDP port instead of 4560+N (0: any free port, logged)")
    p.add_argument("--bind", default="127.0.0.1", metavar="ADDR", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--speed", type=_speed, default=1.0, metavar="1|K|max",
                   help="pace to K x real time, or 'max' for no pacing (default 1); the flight is the same")
    p.add_argument("--seed", type=int_in(0, 2**63 - 1), default=0, metavar="S",
                   help="seed of all randomness (default 0)")
    p.add_argument("--home", type=_home, default=DEFAULT_HOME, metavar="LAT,LON,ALT",
                   help="geodetic origin, degrees and m AMSL (default 47.397742,8.545594,488)")
    p.add_argument("--airframe", type=Path, default=None, metavar="FILE",
                   help="airframe TOML file (default: the paper's quad_x_paper)")
    p.add_argument("--wind", type=_vec3, default=(0.0, 0.0, 0.0), metavar="N,E,D", help="mean wind, m/s NED")
    p.add_argument("--turbulence", type=_nonnegative, default=0.0, metavar="SIGMA",
                   help="Dryden turbulence intensity (horizontal sigma, m/s); 0 = none")
    p.add_argument("--gust", type=_gust, action="append", default=[], metavar="START,DURATION,N,E,D",
                   help="a 1-cosine gust: start s, duration s, peak m/s NED (repeatable)")
    p.add_argument("--frame-rate", type=positive, default=500.0, metavar="HZ",
                   help="lockstep frames per simulated second (default 500)")
    p.add_argument("--physics-rate", type=positive, default=1000.0, metavar="HZ",
                   help="RK4 steps per simulated second, a multiple of the frame rate (default 1000)")
    p.add_argument("--no-noise", action="store_true", help="exact sensors: no noise, no bias")
    add_aero_arguments(p)
    p.add_argument("--fault", type=_fault, action="append", default=[], metavar="SPEC",
                   help=f"a scheduled fault, repeatable: {faults.SYNTAX} (s, m; see sitl.physics.faults)")
    p.add_argument("--log", type=Path, default=None, metavar="FILE",
                   help="write ground truth, commands and sensors per frame (CSV) to FILE")
    p.add_argument("--timeout-ms", type=positive, default=100.0, metavar="MS",
                   help="resend the frame when no reply came within MS wall-clock ms (default 100)")
    p.add_argument("--max-time", type=positive, default=None, metavar="S",
                   help="stop after S simulated seconds")
    p.add_argument("--on-new-peer", choices=("reset", "continue"), default="reset",
                   help="when a new autopilot address takes over from a silent one: reset the plant "
                        "(default) or continue the flight")
    p.add_argument("--pin-cpu", type=int_in(0, 4095), default=None, metavar="K",
                   help="pin this process to CPU K (os.sched_setaffinity)")


def frame_period_usec(frame_rate_hz: float, physics_rate_hz: float) -> int:
    """Frame period in us: whole microseconds and a whole number of physics periods, else UsageError."""
    frame = 1e6 / frame_rate_hz
    physics = 1e6 / physics_rate_hz
    if abs(frame - round(frame)) > 1e-6 or round(frame) < 1:
        raise UsageError(f"argument --frame-rate: {frame_rate_hz:g} Hz gives a frame period of {frame:g} us, "
                         f"not a whole number of microseconds")
    if abs(physics - round(physics)) > 1e-6 or round(physics) < 1:
        raise UsageError(f"argument --physics-rate: {physics_rate_hz:g} Hz gives a physics period of "
                         f"{physics:g} us, not a whole number of microseconds")
    if round(frame) % round(physics) != 0:
        raise UsageError(f"argument --frame-rate: {frame_rate_hz:g} Hz ({round(frame)} us) is not a whole number "
                         f"of physics periods ({round(physics)} us at --physics-rate {physics_rate_hz:g})")
    return round(frame)


def _plant_config(args: argparse.Namespace) -> PlantConfig:
    """The plant's configuration from the wind, noise, physics-rate and home options."""
    from sitl.physics.plant import Gust, PlantConfig, WindConfig

    try:
        wind = WindConfig(
            mean_ned_m_s=args.wind,
            turbulence="dryden" if args.turbulence > 0.0 else "none",
            turbulence_intensity_m_s=args.turbulence,
            gusts=tuple(Gust(start, duration, peak) for start, duration, peak in args.gust),
        )
    except ValueError as exc:
        raise UsageError(f"wind options: {exc}") from None
    try:
        return PlantConfig(physics_rate_hz=args.physics_rate, noise=not args.no_noise, wind=wind, home=args.home,
                           aero_effects=args.aero_effects, faults=tuple(args.fault))
    except ValueError as exc:
        raise UsageError(f"plant options: {exc}") from None


def run_serve(args: argparse.Namespace) -> int:
    # imported here: `python -m sitl demo` and `--help` need none of it
    from sitl.framelog import FrameLog
    from sitl.lockstep import SIM_PORT_BASE, LockstepConfig, LockstepServer, pin_to_cpu
    from sitl.physics.plant import Plant

    try:
        airframe = load_airframe(args.airframe)
    except AirframeError as exc:
        raise UsageError(f"argument --airframe: {exc}") from None
    period_usec = frame_period_usec(args.frame_rate, args.physics_rate)
    port = args.port if args.port is not None else SIM_PORT_BASE + args.instance
    plant_config = _plant_config(args)
    config = LockstepConfig(
        host=args.bind, port=port, frame_period_usec=period_usec, timeout_s=args.timeout_ms / 1000.0,
        speed=args.speed, max_time_usec=None if args.max_time is None else max(1, round(args.max_time * 1e6)),
        on_new_peer=args.on_new_peer,
    )
    if args.pin_cpu is not None:
        try:
            pin_to_cpu(args.pin_cpu)
        except (ValueError, OSError) as exc:
            raise UsageError(f"argument --pin-cpu: {exc}") from None
    try:
        plant = Plant(airframe, plant_config, np.random.default_rng(args.seed))
    except ValueError as exc:  # an effect asked for that the airframe file does not describe
        raise UsageError(f"argument --aero: {exc}") from None
    try:
        server = LockstepServer(plant, args.home, config)
    except OSError as exc:
        raise UsageError(str(exc.strerror or exc)) from None
    try:
        if args.log is not None:
            try:
                server.frame_log = FrameLog(args.log)
            except OSError as exc:
                raise UsageError(f"argument --log: cannot write {str(args.log)!r}: {exc.strerror or exc}") from None

        def stop(signum: int, _frame: FrameType | None) -> None:
            log.info("%s: stopping", signal.Signals(signum).name)
            server.request_stop()

        signal.signal(signal.SIGINT, stop)
        signal.signal(signal.SIGTERM, stop)
        log.info("airframe %s, seed %d, %g Hz frames, %g Hz physics, speed %s, noise %s, aero effects %s",
                 airframe.name, args.seed, args.frame_rate, args.physics_rate,
                 "max" if args.speed is None else f"{args.speed:g}x", "off" if args.no_noise else "on",
                 ",".join(plant.dynamics.params.rotor_aero.enabled) or "none")
        reason = server.run()
        log.info("%s: %s", reason, server.summary())
    finally:
        server.close()
    return 0


# ---- demo -------------------------------------------------------------------------------------------------

def configure_demo(p: argparse.ArgumentParser) -> None:
    p.add_argument("--airframe", type=Path, default=None, metavar="FILE", help="airframe TOML file")
    p.add_argument("--seed", type=int_in(0, 2**63 - 1), default=0, metavar="S", help="seed (default 0)")
    add_aero_arguments(p)
    p.add_argument("--figure", type=Path, default=None, metavar="FILE",
                   help="also fly the demo with and without ground effect (the other effects as chosen) and "
                        "write the landing of both to FILE (PNG)")


def run_demo(args: argparse.Namespace) -> int:
    from sitl.physics.plant import PlantConfig
    from sitl.scenario import format_report, run_demo

    try:
        airframe = load_airframe(args.airframe)
    except AirframeError as exc:
        raise UsageError(f"argument --airframe: {exc}") from None
    effects = args.aero_effects if args.aero_effects is not None else airframe.rotor_aero.enabled
    try:
        report = run_demo(airframe, seed=args.seed, config=PlantConfig(aero_effects=effects))
    except ValueError as exc:
        raise UsageError(f"argument --aero: {exc}") from None
    print(format_report(report, airframe.name, effects))
    if args.figure is not None:
        from sitl.demo_figure import write_ground_effect_figure

        others = tuple(e for e in effects if e != "ground_effect")
        try:
            runs = [(on, run_demo(airframe, seed=args.seed, config=PlantConfig(aero_effects=e)))
                    for on, e in ((True, ("ground_effect", *others)), (False, others))]
            path = write_ground_effect_figure(runs, airframe, others, args.figure)
        except ValueError as exc:
            raise UsageError(f"argument --figure: {exc}") from None
        except OSError as exc:
            raise UsageError(f"argument --figure: cannot write {str(args.figure)!r}: {exc.strerror or exc}") from None
        print(f"wrote {path}")
    return 0


def configure_effects(p: argparse.ArgumentParser) -> None:
    p.add_argument("--airframe", type=Path, default=None, metavar="FILE", help="airframe TOML file")
    p.add_argument("--figure", type=Path, required=True, metavar="FILE", help="the PNG to write")


def run_effects(args: argparse.Namespace) -> int:
    from sitl.aero_figure import write_effects_figure

    try:
        airframe = load_airframe(args.airframe)
    except AirframeError as exc:
        raise UsageError(f"argument --airframe: {exc}") from None
    try:
        print(f"wrote {write_effects_figure(airframe, args.figure)}")
    except ValueError as exc:
        raise UsageError(f"argument --airframe: {exc}") from None
    except OSError as exc:
        raise UsageError(f"argument --figure: cannot write {str(args.figure)!r}: {exc.strerror or exc}") from None
    return 0


def configure_paper(p: argparse.ArgumentParser) -> None:
    from sitl.experiments import paper

    paper.add_arguments(p)


def run_paper(args: argparse.Namespace) -> int:
    from sitl.experiments import paper

    return paper.run(args)


def configure_sweep(p: argparse.ArgumentParser) -> None:
    from sitl.experiments.sweep import driver

    driver.add_arguments(p)


def run_sweep(args: argparse.Namespace) -> int:
    from sitl.experiments.sweep import driver

    return driver.run(args)


# ---- commands ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Command:
    help: str
    configure: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


COMMANDS: dict[str, Command] = {
    "serve": Command("serve the plant to an autopilot in lockstep over UDP (the default)", configure_serve,
                     run_serve),
    "demo": Command("fly the bare plant through a scripted climb, hover and landing; print a table",
                    configure_demo, run_demo),
    "effects": Command("draw the bare plant's open-loop responses with each rotor aero effect on and off (a PNG)",
                       configure_effects, run_effects),
    "paper": Command("run the paper's experiments in-process on the 6-DOF plant; write figures and metrics.json",
                     configure_paper, run_paper),
    "sweep": Command("Monte-Carlo and parameter sweeps of in-process flights, serially or on Dask; write results.csv",
                     configure_sweep, run_sweep),
}
DEFAULT_COMMAND = "serve"


def _overview() -> str:
    width = max(len(n) for n in COMMANDS)
    lines = [f"usage: {PROG} [COMMAND] [options]", "", "commands:"]
    lines += [f"  {name:<{width}}  {cmd.help}" for name, cmd in COMMANDS.items()]
    lines += ["", f"Without a COMMAND: {DEFAULT_COMMAND}. Options of a command: {PROG} COMMAND --help.", ""]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    if args_list and args_list[0] in COMMANDS:
        name, rest = args_list[0], args_list[1:]
    else:
        name, rest = DEFAULT_COMMAND, args_list
    command = COMMANDS[name]
    parser = _Parser(prog=f"{PROG} {name}", description=command.help,
                     epilog=_overview() if name == DEFAULT_COMMAND else None,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    command.configure(parser)
    args = parser.parse_args(rest)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s %(name)s: %(message)s")
    try:
        return command.run(args)
    except UsageError as exc:
        print(f"sitl: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
