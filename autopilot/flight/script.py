"""Scripted commands at set simulated times: flights that repeat exactly (ARCHITECTURE.md, Time).

A ground station's commands land at wall-clock moments, so a flight driven by one does not repeat bit for bit.
A script gives the commands at simulated times instead. It is a TOML file of ``[[command]]`` tables::

    [[command]]
    at_s = 1.0            # simulated time (s) at which it applies
    action = "arm"
    retry_s = 2.0         # optional: if refused, try again every frame for up to this long (default 0: once)

    [[command]]
    at_s = 2.0
    action = "takeoff"
    alt_m = 3.0           # optional: above home (default MIS_TAKEOFF_ALT)

Actions and their keys: ``arm``; ``disarm`` (``force`` = true/false); ``takeoff`` (``alt_m``); ``land``;
``rtl``; ``hold``; ``mission_start`` (``seq``: first item, optional); ``mode`` (``name``: a
:class:`~autopilot.flight.modes.FlightMode` name); ``set_current`` (``seq``); ``speed`` (``speed_m_s``);
``reposition`` (``lat_deg``, ``lon_deg``, ``alt_m`` AMSL optional); ``param`` (``name``, ``value``).

Where it applies, the same in the autopilot process and the in-process runner (so both fly bit-identical
flights): :class:`ScriptedStart` is called with each *new* frame (repeated frames are not new) **right
before** ``core.step(frame)``. It first installs the mission (on the first frame), then applies, in file
order, every command whose ``at_s`` is <= the frame's time and that has not been applied yet (and retries the
refused ones with ``retry_s`` left). A command therefore acts at the core's last frame time (the frame before),
and its effect is in the reply to this frame. A simulator reset (time going backwards or FIELDS_RESET) starts
the script again from its first command.

Pure: parsing takes the text; :func:`load_script` reads the file first. No clocks.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from autopilot.flight.commands import (
    Arm,
    ChangeSpeed,
    Command,
    CommandSource,
    Disarm,
    Hold,
    Land,
    Reposition,
    ReturnToLaunch,
    SetCurrentItem,
    SetMode,
    SetParam,
    StartMission,
    Takeoff,
)
from autopilot.flight.modes import CommandResult, FlightMode
from autopilot.hil.records import SimFrame
from autopilot.mission.items import MissionItem

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

if TYPE_CHECKING:
    from autopilot.flight.core import AutopilotCore

ACTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    # action: (required keys, optional keys)
    "arm": ((), ()),
    "disarm": ((), ("force",)),
    "takeoff": ((), ("alt_m",)),
    "land": ((), ()),
    "rtl": ((), ()),
    "hold": ((), ()),
    "mission_start": ((), ("seq",)),
    "mode": (("name",), ()),
    "set_current": (("seq",), ()),
    "speed": (("speed_m_s",), ()),
    "reposition": (("lat_deg", "lon_deg"), ("alt_m",)),
    "param": (("name", "value"), ()),
}
_COMMON = ("at_s", "action", "retry_s")
_S = CommandSource.SCRIPT
_DECODERS: dict[str, Callable[[dict[str, Any]], Command]] = {
    # action -> its command record, from the validated keys
    "arm": lambda a: Arm(_S),
    "disarm": lambda a: Disarm(bool(a.get("force", False)), _S),
    "takeoff": lambda a: Takeoff(a.get("alt_m"), _S),
    "land": lambda a: Land(_S),
    "rtl": lambda a: ReturnToLaunch(_S),
    "hold": lambda a: Hold(_S),
    "mission_start": lambda a: StartMission(a.get("seq"), _S),
    "mode": lambda a: SetMode(FlightMode.from_name(a["name"]), _S),
    "set_current": lambda a: SetCurrentItem(int(a["seq"]), _S),
    "speed": lambda a: ChangeSpeed(float(a["speed_m_s"]), source=_S),
    "reposition": lambda a: Reposition(float(a["lat_deg"]), float(a["lon_deg"]), a.get("alt_m"), _S),
    "param": lambda a: SetParam(str(a["name"]), float(a["value"]), _S),
}
if set(_DECODERS) != set(ACTIONS):  # pragma: no cover - a programming error, caught at import
    raise ImportError("script actions and their decoders differ")


class ScriptError(ValueError):
    """An invalid script; names the source, the command (1-based) and the key."""


@dataclass(frozen=True, slots=True)
class ScriptCommand:
    """One timed command. ``args`` holds the action's keys (see the module docstring), validated."""

    index: int
    """Position in the file (1-based), for messages."""
    at_s: float
    action: str
    args: tuple[tuple[str, Any], ...] = ()
    retry_s: float = 0.0
    command: Command = field(default=Arm(CommandSource.SCRIPT), compare=False)
    """The record the action decodes into (:mod:`autopilot.flight.commands`), built by :func:`parse_script`."""

    def arg(self, key: str, default: Any = None) -> Any:
        for k, v in self.args:
            if k == key:
                return v
        return default


def _number(value: Any, where: str, key: str, integer: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScriptError(f"{where}: '{key}' must be a finite number, got {value!r}")
    if integer and value != int(value):
        raise ScriptError(f"{where}: '{key}' must be an integer, got {value!r}")
    return value


def _check_command(raw: Any, index: int, source: str) -> ScriptCommand:
    where = f"{source}: command {index}"
    if not isinstance(raw, dict):
        raise ScriptError(f"{where}: must be a table, got {raw!r}")
    action = raw.get("action")
    if action not in ACTIONS:
        raise ScriptError(f"{where}: 'action' must be one of {', '.join(ACTIONS)}, got {action!r}")
    if "at_s" not in raw:
        raise ScriptError(f"{where}: missing key 'at_s'")
    at_s = float(_number(raw["at_s"], where, "at_s"))
    if at_s < 0.0:
        raise ScriptError(f"{where}: 'at_s' must be >= 0, got {at_s!r}")
    retry_s = float(_number(raw.get("retry_s", 0.0), where, "retry_s"))
    if retry_s < 0.0:
        raise ScriptError(f"{where}: 'retry_s' must be >= 0, got {retry_s!r}")
    required, optional = ACTIONS[action]
    for key in raw:
        if key not in _COMMON and key not in required and key not in optional:
            raise ScriptError(f"{where}: unknown key {key!r} for action {action!r} "
                              f"(allowed: {', '.join(required + optional) or 'none'})")
    args: list[tuple[str, Any]] = []
    for key in required + optional:
        if key not in raw:
            if key in required:
                raise ScriptError(f"{where}: action {action!r} needs key {key!r}")
            continue
        value = raw[key]
        if key == "name" and action == "mode":
            if not isinstance(value, str):
                raise ScriptError(f"{where}: 'name' must be a string, got {value!r}")
            try:
                FlightMode.from_name(value)
            except ValueError as exc:
                raise ScriptError(f"{where}: {exc}") from None
        elif key == "name":
            if not isinstance(value, str) or not value:
                raise ScriptError(f"{where}: 'name' must be a parameter name, got {value!r}")
        elif key == "force":
            if not isinstance(value, bool):
                raise ScriptError(f"{where}: 'force' must be true or false, got {value!r}")
        elif key == "seq":
            value = int(_number(value, where, key, integer=True))
            if value < 0:
                raise ScriptError(f"{where}: 'seq' must be >= 0, got {value!r}")
        else:
            value = float(_number(value, where, key))
        args.append((key, value))
    return ScriptCommand(index, at_s, action, tuple(args), retry_s, _DECODERS[action](dict(args)))


def parse_script(text: str, source: str = "<script>") -> Script:
    """A script from TOML text (see the module docstring); raises :class:`ScriptError`."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScriptError(f"{source}: not valid TOML: {exc}") from None
    unknown = [k for k in doc if k != "command"]
    if unknown:
        raise ScriptError(f"{source}: unknown top-level key(s) {unknown!r} (only [[command]] tables)")
    raw = doc.get("command", [])
    if not isinstance(raw, list):
        raise ScriptError(f"{source}: 'command' must be an array of tables ([[command]])")
    return Script([_check_command(c, i + 1, source) for i, c in enumerate(raw)])


def load_script(path: str | Path) -> Script:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScriptError(f"{p}: cannot read script: {exc.strerror or exc}") from None
    return parse_script(text, str(p))


class Script:
    """Timed commands in file order; :meth:`due` hands out each once its time has come."""

    def __init__(self, commands: Sequence[ScriptCommand]) -> None:
        self.commands = tuple(commands)
        self.restart()

    def restart(self) -> None:
        self._done = [False] * len(self.commands)

    def __len__(self) -> int:
        return len(self.commands)

    @property
    def finished(self) -> bool:
        return all(self._done)

    def due(self, time_s: float) -> list[ScriptCommand]:
        """Commands with ``at_s <= time_s`` not yet marked done, in file order (call :meth:`done` on each
        one that succeeded or ran out of retries)."""
        return [c for i, c in enumerate(self.commands) if not self._done[i] and c.at_s <= time_s]

    def done(self, cmd: ScriptCommand) -> None:
        self._done[cmd.index - 1] = True


def apply(core: AutopilotCore, cmd: ScriptCommand) -> CommandResult:
    """Apply one command to the core (its record, decoded at parse time, through ``core.apply``)."""
    return core.apply(cmd.command)


@dataclass(frozen=True, slots=True)
class AppliedCommand:
    time_usec: int
    """The frame before whose step it was applied."""
    command: ScriptCommand
    result: CommandResult
    final: bool
    """False while a refused command still has retries left."""


class ScriptedStart:
    """The frame hook of a scripted flight: a mission and a script, applied right before each ``core.step``.

    Call it with each new frame (``hook(frame)``) immediately before ``core.step(frame)``: the autopilot's
    loop does (its ``before_step``), and so must the in-process runner. ``log`` records every application.
    """

    def __init__(self, core: AutopilotCore, mission: Sequence[MissionItem] | None = None,
                 script: Script | None = None) -> None:
        self.core = core
        self.mission = tuple(mission) if mission is not None else None
        self.script = script if script is not None else Script(())
        self.log: list[AppliedCommand] = []
        self._last_usec: int | None = None
        self._mission_installed = False

    def __call__(self, frame: SimFrame) -> None:
        t_us = frame.time_usec
        if self._last_usec is not None and (frame.is_reset or t_us < self._last_usec):
            self.script.restart()
        self._last_usec = t_us
        if not self._mission_installed and self.mission is not None:
            self.core.set_mission(self.mission)
            self._mission_installed = True
        t_s = t_us * 1e-6
        for cmd in self.script.due(t_s):
            result = apply(self.core, cmd)
            final = result.accepted or t_s >= cmd.at_s + cmd.retry_s
            if final:
                self.script.done(cmd)
            if final or not self.log or self.log[-1].command is not cmd:
                self.log.append(AppliedCommand(t_us, cmd, result, final))
