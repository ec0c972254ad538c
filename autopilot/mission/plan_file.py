"""Read a QGC WPL 110 waypoint file into mission items (the autopilot's ``--mission`` for scripted flights).

The format (mavlink.io "File Formats", as QGroundControl and MAVProxy write it): a first line
``QGC WPL 110``, then one item per line, fields separated by tabs (any whitespace is accepted here)::

    INDEX  CURRENT  FRAME  COMMAND  P1  P2  P3  P4  X/LAT  Y/LON  Z/ALT  AUTOCONTINUE

Indices must run 0, 1, 2, ... Every line becomes one :class:`~autopilot.mission.items.MissionItem` with
that seq, including line 0 (MAVProxy's ``wp load`` uploads it too: usually home, frame 0, AMSL), so a
scripted flight flies exactly what a MAVProxy upload of the same file flies. Latitude/longitude (degrees)
become degE7 for global frames; for other frames x and y are the raw integer params 5 and 6. Each item is
checked with :func:`~autopilot.mission.items.validate_item`. Blank lines and lines starting with ``#`` are
skipped. Errors raise :class:`PlanFileError` naming the file, line and field.

Pure parsing: :func:`parse_plan` takes the text; :func:`load_plan` reads the file first.
(The ground station has its own parser: it must not import the autopilot.)
"""

from __future__ import annotations

import math
from pathlib import Path

from autopilot.mission.items import GLOBAL_FRAMES, MissionItem, MissionItemError, deg_to_e7, validate_item

HEADER = "QGC WPL 110"
FIELDS = ("index", "current", "frame", "command", "param1", "param2", "param3", "param4", "x", "y", "z",
          "autocontinue")


class PlanFileError(ValueError):
    """A waypoint file that cannot be flown; names the source, line (1-based) and field."""

    def __init__(self, source: str, line: int, field: str, message: str) -> None:
        super().__init__(f"{source}:{line}: {field}: {message}")
        self.source = source
        self.line = line
        self.field = field


def _int(text: str, source: str, line: int, field: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise PlanFileError(source, line, field, f"{text!r} is not a number") from None
    if not math.isfinite(value) or value != int(value):
        raise PlanFileError(source, line, field, f"{text!r} is not an integer")
    return int(value)


def _float(text: str, source: str, line: int, field: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise PlanFileError(source, line, field, f"{text!r} is not a number") from None


def parse_plan(text: str, source: str = "<mission>") -> list[MissionItem]:
    """The mission items of a QGC WPL 110 text (see the module docstring)."""
    lines = text.splitlines()
    first = next((i for i, raw in enumerate(lines) if raw.strip()), None)
    if first is None:
        raise PlanFileError(source, 1, "header", f"empty file (expected {HEADER!r})")
    if lines[first].split() != HEADER.split():
        raise PlanFileError(source, first + 1, "header", f"expected {HEADER!r}, got {lines[first].strip()!r}")
    items: list[MissionItem] = []
    for number, raw in enumerate(lines[first + 1:], start=first + 2):
        stripped = raw.strip()
        if not stripped or stripped.startswith("#"):
            continue
        parts = stripped.split()
        if len(parts) != len(FIELDS):
            raise PlanFileError(source, number, "fields", f"expected {len(FIELDS)} fields, got {len(parts)}")
        index = _int(parts[0], source, number, "index")
        if index != len(items):
            raise PlanFileError(source, number, "index", f"expected {len(items)}, got {index}")
        current = _int(parts[1], source, number, "current")
        frame = _int(parts[2], source, number, "frame")
        command = _int(parts[3], source, number, "command")
        p1, p2, p3, p4 = (_float(parts[4 + k], source, number, f"param{k + 1}") for k in range(4))
        x_val = _float(parts[8], source, number, "x")
        y_val = _float(parts[9], source, number, "y")
        z = _float(parts[10], source, number, "z")
        autocontinue = _int(parts[11], source, number, "autocontinue")
        try:
            if frame in GLOBAL_FRAMES:
                x, y = deg_to_e7(x_val), deg_to_e7(y_val)
            else:
                x, y = int(round(x_val)), int(round(y_val))
        except (ValueError, OverflowError) as exc:
            raise PlanFileError(source, number, "x/y", str(exc)) from None
        item = MissionItem(seq=index, frame=frame, command=command, current=current, autocontinue=autocontinue,
                           param1=p1, param2=p2, param3=p3, param4=p4, x=x, y=y, z=z)
        try:
            validate_item(item)
        except MissionItemError as exc:
            raise PlanFileError(source, number, exc.field, exc.message) from None
        items.append(item)
    return items


def load_plan(path: str | Path) -> list[MissionItem]:
    """Read and parse a QGC WPL 110 file; OSError becomes a :class:`PlanFileError` naming the file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanFileError(str(p), 0, "file", f"cannot read: {exc.strerror or exc}") from None
    return parse_plan(text, str(p))
