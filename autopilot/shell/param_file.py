"""Parameter persistence for ``--params FILE``: loaded at start, rewritten atomically after every change.

Format: QGroundControl's ``.params`` layout, one parameter per line, tab separated
``SYSID COMPID NAME VALUE TYPE`` (TYPE 9 = REAL32) under ``#`` comment lines; reading also accepts
MAVProxy's ``NAME VALUE`` lines (``param save``), with spaces, tabs or a comma between the fields.
Values are written with Python's shortest round-trip representation, so a save/load cycle is exact.

Loading: a line that cannot be read raises :class:`ParamFileError` (file and line named); a name the
vehicle does not have, or a value outside its range, is skipped with a warning (files outlive
parameter tables). Saving writes a temporary file in the same directory, flushes and fsyncs it, then
``os.replace``s it over the old one: a crash leaves either the old or the new file, never half of one.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

from autopilot.model.params import ParamError, ParamStore
from autopilot.shell.storage import atomic_write

log = logging.getLogger(__name__)

MAV_PARAM_TYPE_REAL32 = 9


class ParamFileError(ValueError):
    """A parameter file line that cannot be read; the message names the file, line and text."""


def read_param_file(path: str | Path) -> dict[str, float]:
    """NAME -> value from a parameter file (no checks against a table). Raises OSError, ParamFileError."""
    p = Path(path)
    values: dict[str, float] = {}
    for lineno, raw in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.replace(",", " ").split()
        if len(fields) >= 4 and fields[0].isdigit() and fields[1].isdigit():
            name, value_text = fields[2], fields[3]  # QGC: sysid compid name value [type]
        elif len(fields) >= 2:
            name, value_text = fields[0], fields[1]  # MAVProxy: name value
        else:
            raise ParamFileError(f"{p}:{lineno}: expected 'NAME VALUE' or 'SYSID COMPID NAME VALUE TYPE', got {raw!r}")
        try:
            value = float(value_text)
        except ValueError:
            raise ParamFileError(f"{p}:{lineno}: value of {name} is not a number: {value_text!r}") from None
        if not math.isfinite(value):
            raise ParamFileError(f"{p}:{lineno}: value of {name} is not finite: {value_text!r}")
        values[name] = value
    return values


def load_params(path: str | Path, store: ParamStore) -> int:
    """Apply a parameter file to ``store``; returns how many values were applied.

    Unknown names and out-of-range values are skipped with a warning. Raises OSError (unreadable file)
    and :class:`ParamFileError` (malformed line).
    """
    applied = 0
    for name, value in read_param_file(path).items():
        if name not in store:
            log.warning("%s: unknown parameter %s skipped", path, name)
            continue
        try:
            store.set(name, value)
        except ParamError as exc:
            log.warning("%s: %s; kept %s = %g", path, exc, name, store.get(name))
            continue
        applied += 1
    return applied


def format_params(store: ParamStore, sysid: int, compid: int) -> str:
    lines = ["# quadpilot parameters (QGroundControl .params layout)",
             "# SYSID\tCOMPID\tNAME\tVALUE\tTYPE"]
    for name in store:
        lines.append(f"{sysid}\t{compid}\t{name}\t{store.get(name)!r}\t{MAV_PARAM_TYPE_REAL32}")
    return "\n".join(lines) + "\n"


def save_params(path: str | Path, store: ParamStore, sysid: int = 1, compid: int = 1) -> None:
    """Write every parameter to ``path`` atomically (:func:`autopilot.shell.storage.atomic_write`). OSError."""
    atomic_write(Path(path), format_params(store, sysid, compid))
