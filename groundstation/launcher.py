"""Start the simulator and the autopilot together: ``python -m groundstation launch`` (an I/O shell: processes).

Per instance i (0..N-1) the launcher starts ``python -m sitl --instance i`` and ``python -m autopilot --instance i``
(each on its own ports, system id i+1; ARCHITECTURE.md), waits until each vehicle is up and is its own (the sim
and autopilot children it started hold their UDP ports, read from Linux ``/proc``, and system id i+1's HEARTBEAT
arrives from the server port its autopilot holds), prints how to connect ground stations, and stops everything
cleanly on Ctrl-C or SIGTERM, or when a process dies (saying which, with its exit status and the end of its log;
exit status 1).

Ports (defaults as ARCHITECTURE.md; every one can be moved so parallel stacks never collide):
  sim (sitl ``--port``, autopilot ``--sim``)    4560 + i      or ``--sim-port P``: P + i
  autopilot server (autopilot ``--gcs-port``)   5760 + 10 i   or ``--gcs-port P``: P + 10 i
  the autopilot also sends to UDP 14550 (QGroundControl, MAVProxy) and 14540 + i (MAVSDK), plus every ``--out``.

Before starting anything it checks that every port a child must bind is free, and fails at once naming the port
(and the process holding it) when one is taken: another stack on the default ports is never mistaken for ours.

The launcher runs the packages as ``python -m`` processes; it imports neither of them.
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import IO, Any

from groundstation.client import SERVER_PORT_BASE, LinkError, VehicleClient

SIM_PORT_BASE = 4560
QGC_PORT = 14550
MAVSDK_PORT_BASE = 14540
STOP_TIMEOUT_S = 5.0
PR_SET_PDEATHSIG = 1


class LaunchError(RuntimeError):
    """A process died or a vehicle did not become ready."""


@dataclass(frozen=True)
class InstancePorts:
    """The ports of one instance: the sim's UDP port and the autopilot's server port (127.0.0.1)."""

    instance: int
    sysid: int
    sim_port: int
    gcs_port: int

    @property
    def gcs_url(self) -> str:
        return f"udpout:127.0.0.1:{self.gcs_port}"


@dataclass(frozen=True)
class LaunchConfig:
    """What to start. ``speed``: sitl's ``--speed`` (1, K or max). ``*_args``: extra options passed verbatim."""

    instances: int = 1
    speed: str = "1"
    sim_port_base: int | None = None
    gcs_port_base: int | None = None
    outs: tuple[str, ...] = ()
    default_outs: bool = True
    seed: int | None = None
    controller: str | None = None
    sitl_args: tuple[str, ...] = ()
    autopilot_args: tuple[str, ...] = ()
    log_dir: Path | None = None
    ready_timeout_s: float = 30.0
    python: str = field(default_factory=lambda: sys.executable)

    def __post_init__(self) -> None:
        if self.instances < 1:
            raise ValueError(f"instances must be >= 1, got {self.instances}")
        if self.ready_timeout_s <= 0:
            raise ValueError(f"ready_timeout_s must be > 0, got {self.ready_timeout_s}")

    def ports(self, instance: int) -> InstancePorts:
        sim = (self.sim_port_base if self.sim_port_base is not None else SIM_PORT_BASE) + instance
        gcs = (self.gcs_port_base if self.gcs_port_base is not None else SERVER_PORT_BASE) + 10 * instance
        return InstancePorts(instance=instance, sysid=instance + 1, sim_port=sim, gcs_port=gcs)

    def sitl_command(self, instance: int) -> list[str]:
        cmd = [self.python, "-m", "sitl", "--instance", str(instance), "--speed", self.speed]
        if self.sim_port_base is not None:
            cmd += ["--port", str(self.ports(instance).sim_port)]
        if self.seed is not None:
            cmd += ["--seed", str(self.seed + instance)]
        return cmd + list(self.sitl_args)

    def autopilot_command(self, instance: int) -> list[str]:
        ports = self.ports(instance)
        cmd = [self.python, "-m", "autopilot", "--instance", str(instance)]
        if self.sim_port_base is not None:
            cmd += ["--sim", f"127.0.0.1:{ports.sim_port}"]
        if self.gcs_port_base is not None:
            cmd += ["--gcs-port", str(ports.gcs_port)]
        for out in self.outs:
            cmd += ["--out", out]
        if not self.default_outs:
            cmd.append("--no-default-outs")
        if self.controller is not None:
            cmd += ["--controller", self.controller]
        return cmd + list(self.autopilot_args)


@dataclass
class Child:
    """One started process."""

    name: str
    instance: int
    command: list[str]
    process: subprocess.Popen[bytes]
    log_path: Path | None
    log_file: IO[bytes] | None = None

    @property
    def label(self) -> str:
        return f"{self.name} (instance {self.instance}, pid {self.process.pid})"

    def log_tail(self, lines: int = 15) -> str:
        if self.log_path is None or not self.log_path.exists():
            return ""
        text = self.log_path.read_text(encoding="utf-8", errors="replace").splitlines()
        return "\n".join(text[-lines:])


def free_port_base(count: int = 1, stride: int = 1, attempts: int = 100) -> int:
    """A port P such that P + k*stride (k < count) are all free UDP ports on 127.0.0.1 right now (for tests and
    the demo, so parallel stacks never collide; the ports are released again before they are used)."""
    for _ in range(attempts):
        socks: list[socket.socket] = []
        try:
            first = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            socks.append(first)
            first.bind(("127.0.0.1", 0))
            base = int(first.getsockname()[1])
            if base + (count - 1) * stride > 65535:
                continue
            for k in range(1, count):
                s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(s)
                s.bind(("127.0.0.1", base + k * stride))
            return base
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise OSError(f"no {count} free UDP ports {stride} apart on 127.0.0.1")


def _udp_inodes_by_port() -> dict[int, set[str]]:
    """Local UDP port -> socket inodes bound to it (Linux ``/proc/net/udp``, ``udp6``); {} without /proc."""
    ports: dict[int, set[str]] = {}
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            fields = row.split()
            if len(fields) > 9:
                ports.setdefault(int(fields[1].rsplit(":", 1)[1], 16), set()).add(fields[9])
    return ports


def _socket_inodes(pid: int) -> set[str] | None:
    """The socket inodes process ``pid`` holds (``/proc/PID/fd``); None when that cannot be read."""
    try:
        fds = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return None
    inodes = set()
    for fd in fds:
        with contextlib.suppress(OSError):
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
            if target.startswith("socket:["):
                inodes.add(target[8:-1])
    return inodes


def holds_udp_port(pid: int, port: int) -> bool | None:
    """True if process ``pid`` has a socket bound to UDP ``port``; None if this cannot be known (no /proc)."""
    inodes = _socket_inodes(pid)
    if inodes is None or not Path("/proc/net/udp").exists():
        return None
    return bool(inodes & _udp_inodes_by_port().get(port, set()))


def udp_port_holder(port: int) -> str:
    """Who holds UDP ``port`` on this machine, as text for an error message ("" if unknown)."""
    inodes = _udp_inodes_by_port().get(port)
    if not inodes:
        return ""
    with contextlib.suppress(OSError):
        for entry in os.listdir("/proc"):
            if entry.isdigit() and (_socket_inodes(int(entry)) or set()) & inodes:
                with contextlib.suppress(OSError):
                    cmd = Path(f"/proc/{entry}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
                    return f" by pid {entry} ({cmd.strip()[:80]})"
                return f" by pid {entry}"
    return ""


def check_port_free(port: int, what: str) -> None:
    """LaunchError naming ``port`` (and, on Linux, the process holding it) if UDP ``port`` cannot be bound."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError as exc:
            raise LaunchError(f"UDP port {port} ({what}) is already in use{udp_port_holder(port)}: {exc.strerror}; "
                              "stop the other stack, or choose other ports (--sim-port, --gcs-port of "
                              "the launcher, --port and --gcs-port of sitl and autopilot)") from None


def _die_with_parent() -> None:
    """In the child, before exec: SIGTERM when the launcher dies (Linux), so no process is left behind."""
    with contextlib.suppress(Exception):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


class Stack:
    """The processes of a launch. Use as a context manager (``start`` on enter, ``stop`` on exit)."""

    def __init__(self, config: LaunchConfig) -> None:
        self.config = config
        self.children: list[Child] = []

    def __enter__(self) -> Stack:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _spawn(self, name: str, instance: int, command: list[str]) -> Child:
        log_path = None
        log_file: IO[bytes] | None = None
        stdout: Any = None
        if self.config.log_dir is not None:
            self.config.log_dir.mkdir(parents=True, exist_ok=True)
            log_path = self.config.log_dir / f"{name}-{instance}.log"
            log_file = open(log_path, "wb")  # noqa: SIM115  (closed in stop())
            stdout = log_file
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=stdout,
                                   stderr=subprocess.STDOUT if stdout is not None else None, env=env,
                                   start_new_session=True, preexec_fn=_die_with_parent)  # noqa: PLW1509
        child = Child(name, instance, command, process, log_path, log_file)
        self.children.append(child)
        return child

    def check_ports(self) -> None:
        """LaunchError at once, naming the port, when a port a child must bind is taken (another stack)."""
        for i in range(self.config.instances):
            p = self.config.ports(i)
            check_port_free(p.sim_port, f"instance {i}'s sim")
            check_port_free(p.gcs_port, f"instance {i}'s autopilot server")

    def start(self) -> None:
        """Check the ports, then start every sim, then every autopilot (the autopilot talks first, so its sim
        must be listening)."""
        self.check_ports()
        for i in range(self.config.instances):
            self._spawn("sitl", i, self.config.sitl_command(i))
        for i in range(self.config.instances):
            self._spawn("autopilot", i, self.config.autopilot_command(i))

    def dead(self) -> Child | None:
        """The first child that has exited, or None."""
        for child in self.children:
            if child.process.poll() is not None:
                return child
        return None

    def death_report(self, child: Child) -> str:
        code = child.process.returncode
        if code is not None and code < 0:
            how = f"killed by signal {signal.Signals(-code).name}"
        else:
            how = f"exit status {code}"
        tail = child.log_tail()
        where = f"\n--- last lines of {child.log_path} ---\n{tail}" if tail else ""
        return f"{child.label} died ({how}){where}"

    def child(self, name: str, instance: int) -> Child:
        return next(c for c in self.children if c.name == name and c.instance == instance)

    def _check_alive(self) -> None:
        child = self.dead()
        if child is not None:
            raise LaunchError(self.death_report(child))

    def _wait_bound(self, child: Child, port: int, deadline: float) -> None:
        """Until ``child`` itself holds UDP ``port`` (so whatever answers there is ours); LaunchError if a child
        dies first or the deadline passes. Without /proc (not Linux) this check is skipped."""
        while True:
            self._check_alive()
            held = holds_udp_port(child.process.pid, port)
            if held is None or held:
                return
            if time.monotonic() > deadline:
                raise LaunchError(f"{child.label} has not bound UDP port {port} within "
                                  f"{self.config.ready_timeout_s:g} s{self._held_by(port)}")
            time.sleep(0.02)

    @staticmethod
    def _held_by(port: int) -> str:
        holder = udp_port_holder(port)
        return f" (the port is held{holder})" if holder else ""

    def wait_ready(self) -> None:
        """Wait until every vehicle is up and is ours: its sim and autopilot children hold their own ports, and
        the HEARTBEAT of system id i+1 arrives on the server port the autopilot child holds. LaunchError if a
        process dies first or ``ready_timeout_s`` passes."""
        deadline = time.monotonic() + self.config.ready_timeout_s
        for i in range(self.config.instances):
            ports = self.config.ports(i)
            self._wait_bound(self.child("sitl", i), ports.sim_port, deadline)
            self._wait_bound(self.child("autopilot", i), ports.gcs_port, deadline)
            with VehicleClient(ports.gcs_url, sysid=ports.sysid) as probe:
                while True:
                    self._check_alive()
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        raise LaunchError(f"vehicle {ports.sysid} (instance {i}) sent no heartbeat on "
                                          f"{ports.gcs_url} within {self.config.ready_timeout_s:g} s")
                    try:
                        probe.connect(min(0.5, remaining))
                    except LinkError:
                        continue
                    self._check_alive()  # the heartbeat came from the port our autopilot holds, if it still runs
                    break

    def stop(self, timeout_s: float = STOP_TIMEOUT_S) -> dict[str, int | None]:
        """SIGTERM every process (autopilots first), wait up to ``timeout_s``, then SIGKILL what is left.
        Returns each child's exit status by label."""
        for child in sorted(self.children, key=lambda c: c.name != "autopilot"):
            if child.process.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(child.process.pid, signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        for child in self.children:
            try:
                child.process.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(child.process.pid, signal.SIGKILL)
                child.process.wait()
        codes = {}
        for child in self.children:
            if child.log_file is not None:
                child.log_file.close()
                child.log_file = None
            codes[child.label] = child.process.returncode
        return codes


def connection_help(config: LaunchConfig) -> str:
    """How to connect the groundstation CLI, QGroundControl, MAVProxy and MAVSDK to the launched vehicles."""
    lines = []
    for i in range(config.instances):
        p = config.ports(i)
        cli_args = f"--instance {i}" if config.gcs_port_base is None else f"--connect {p.gcs_url}"
        lines += [
            f"vehicle {p.sysid} (instance {i}, system id {p.sysid}): sim 127.0.0.1:{p.sim_port}, "
            f"autopilot server 127.0.0.1:{p.gcs_port}",
            f"  groundstation:  python -m groundstation {cli_args} status",
            f"  MAVProxy:       mavproxy.py --master {p.gcs_url}"
            + (f"   (or --master udp:127.0.0.1:{QGC_PORT})" if config.default_outs else ""),
        ]
        if config.default_outs:
            lines.append(f"  MAVSDK:         udpin://0.0.0.0:{MAVSDK_PORT_BASE + i}   (mavsdk-python < 4: "
                         f"udp://:{MAVSDK_PORT_BASE + i})")
    if config.default_outs:
        lines.append(f"QGroundControl: start it; it listens on UDP {QGC_PORT}, where every vehicle sends "
                     "(vehicles are told apart by system id).")
    else:
        lines.append(f"(--no-default-outs: nothing is sent to UDP {QGC_PORT} or {MAVSDK_PORT_BASE}+i; "
                     "connect to the server ports above, or add --out udp:127.0.0.1:PORT)")
    return "\n".join(lines)


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into KeyboardInterrupt while the launcher runs, so both stop the stack the same way."""

    def handler(_signum: int, _frame: FrameType | None) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_launch(config: LaunchConfig, out: IO[str] = sys.stdout) -> int:
    """Start, wait until ready, print the connection help, run until Ctrl-C/SIGTERM (0) or a death (1)."""

    def say(text: str) -> None:
        print(text, file=out, flush=True)

    stack = Stack(config)
    with _sigterm_as_interrupt():
        try:
            stack.start()
            for started in stack.children:
                say(f"started {started.label}: {shlex.join(started.command)}")
            stack.wait_ready()
            for i in range(config.instances):
                p = config.ports(i)
                say(f"vehicle {p.sysid} is ours: sitl pid {stack.child('sitl', i).process.pid} holds UDP "
                    f"{p.sim_port}, autopilot pid {stack.child('autopilot', i).process.pid} holds UDP {p.gcs_port}, "
                    f"where system id {p.sysid}'s heartbeat comes from")
            say(f"ready: {config.instances} vehicle(s) at sim speed {config.speed}")
            say(connection_help(config))
            say("Ctrl-C stops everything.")
            while True:
                child = stack.dead()
                if child is not None:
                    say(f"error: {stack.death_report(child)}")
                    say("stopping the other processes")
                    stack.stop()
                    return 1
                time.sleep(0.2)
        except LaunchError as exc:
            say(f"error: {exc}")
            stack.stop()
            return 1
        except KeyboardInterrupt:
            say("stopping")
            codes = stack.stop()
            unclean = {k: v for k, v in codes.items() if v not in (0, -signal.SIGTERM, None)}
            for label, code in unclean.items():
                say(f"warning: {label} exited with status {code}")
            say("stopped")
            return 0
        finally:
            stack.stop()


def _port(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"port {value} is outside 1..65535")
    return value


def _count(text: str) -> int:
    value = int(text)
    if not 1 <= value <= 100:
        raise argparse.ArgumentTypeError(f"{value} is outside 1..100")
    return value


def _speed(text: str) -> str:
    if text == "max":
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"speed {text!r} is not a number or 'max'") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"speed {text!r} must be > 0")
    return text


def add_launch_arguments(p: argparse.ArgumentParser) -> None:
    """The launch options (shared by ``launch`` and ``demo``)."""
    p.add_argument("--instances", type=_count, default=1, metavar="N", help="number of vehicles (default 1)")
    p.add_argument("--speed", type=_speed, default="1", metavar="1|K|max", help="sim speed (default 1: real time)")
    p.add_argument("--sim-port", type=_port, default=None, metavar="P",
                   help=f"sim UDP port of instance 0 (instance i: P+i; default {SIM_PORT_BASE}+i)")
    p.add_argument("--gcs-port", type=_port, default=None, metavar="P",
                   help=f"autopilot server port of instance 0 (instance i: P+10i; default {SERVER_PORT_BASE}+10i)")
    p.add_argument("--out", action="append", default=[], metavar="udp:HOST:PORT",
                   help="an extra MAVLink destination for every autopilot (repeatable)")
    p.add_argument("--no-default-outs", action="store_true",
                   help=f"the autopilots do not send to UDP {QGC_PORT} and {MAVSDK_PORT_BASE}+i")
    p.add_argument("--seed", type=int, default=None, metavar="S", help="sim seed (instance i gets S+i)")
    p.add_argument("--controller", default=None, metavar="NAME", help="autopilot controller (fl, adaptive, geometric)")
    p.add_argument("--sitl-args", default="", metavar="'ARGS'",
                   help="more options for every sitl, one quoted string (write --sitl-args='--no-noise ...')")
    p.add_argument("--autopilot-args", default="", metavar="'ARGS'",
                   help="more options for every autopilot, one quoted string (write --autopilot-args='--x ...')")
    p.add_argument("--log-dir", type=Path, default=None, metavar="DIR",
                   help="write each process's output to DIR/<name>-<instance>.log (default: this terminal)")
    p.add_argument("--ready-timeout", type=float, default=30.0, metavar="S",
                   help="seconds to wait for every vehicle's heartbeat (default 30)")


def config_from_args(args: argparse.Namespace) -> LaunchConfig:
    return LaunchConfig(instances=args.instances, speed=args.speed, sim_port_base=args.sim_port,
                        gcs_port_base=args.gcs_port, outs=tuple(args.out), default_outs=not args.no_default_outs,
                        seed=args.seed, controller=args.controller,
                        sitl_args=tuple(shlex.split(args.sitl_args)),
                        autopilot_args=tuple(shlex.split(args.autopilot_args)), log_dir=args.log_dir,
                        ready_timeout_s=args.ready_timeout)


def run_launch_cli(args: argparse.Namespace) -> int:
    try:
        config = config_from_args(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return run_launch(config)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m groundstation launch")
    add_launch_arguments(parser)
    return run_launch_cli(parser.parse_args(argv))
