"""The compiled hot path (mypyc) and its pure-Python fallback: one place says which modules are compiled.

``COMPILED_MODULES`` lists the pure modules that ``setup.py`` compiles with mypyc at install time when a C
compiler is present (``make`` does it; ``QUADPILOT_COMPILE=0`` at install turns it off). They are compiled
from the same source that runs as pure Python, into one extension group (``autopilot.native_build``), and
give bit-identical results (a test flies the golden flights both ways and compares the log bytes).

Which one runs is decided once per process, before the first of them is imported:

- ``QUADPILOT_PURE=1`` in the environment: pure Python (the switch for comparisons and debugging);
- otherwise compiled, if every listed module has its extension next to its source and no source is newer
  than its extension; if any is missing or stale (a source edited after the build), all of them run as
  pure Python, and :func:`status` says why. All or none: the compiled modules call each other natively, so
  a mix of a stale compiled module and a fresh pure one would not run the edited code.

:func:`install` puts a finder in front of the import system that, in the pure case, loads the listed
modules from their ``.py`` sources; ``autopilot/__init__.py`` and ``sitl/__init__.py`` call it.
:func:`status` is what the processes log at start and print with ``--version``.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

COMPILED_MODULES: tuple[str, ...] = (
    # the plant (the simulator's per-frame cost)
    "sitl.physics.dynamics",
    "sitl.physics.aero",
    "sitl.physics.sensors",
    "sitl.physics.wind",
    "sitl.hil_frames",
    # the lockstep frames on both sides
    "autopilot.hil.codec",
    # the flight stack's per-frame math. Left pure on purpose: modules with typing.Protocol classes that
    # must stay runtime-checkable, the fast-init records, and validated configs (sitl.physics.plant's
    # PlantConfig: compiled, a wrong type raises a TypeError that does not name the field, before the
    # config's own check can)
    "autopilot.model.frames",
    "autopilot.control.feedback_linearization",
    "autopilot.control.adaptive",
    "autopilot.control.geometric",
    "autopilot.control.mixer",
)
"""Compiled by mypyc when built; dotted names (setup.py reads this tuple)."""

PURE_ENV = "QUADPILOT_PURE"
"""Environment variable: ``1`` runs every listed module as pure Python."""

_ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class NativeStatus:
    compiled: tuple[str, ...]
    """The listed modules that run compiled in this process (empty when pure)."""
    pure_reason: str | None
    """Why they run as pure Python (None when compiled)."""

    def describe(self) -> str:
        if self.compiled:
            return f"compiled (mypyc): {len(self.compiled)} modules: {', '.join(self.compiled)}"
        return f"pure Python ({self.pure_reason})"


def _source(mod: str) -> Path:
    return _ROOT.joinpath(*mod.split(".")).with_suffix(".py")


def _extension(mod: str) -> Path | None:
    src = _source(mod)
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        cand = src.with_name(src.stem + suffix)
        if cand.exists():
            return cand
    return None


def _decide(modules: Sequence[str]) -> str | None:
    """None when the compiled build can run, else the reason for pure Python."""
    if os.environ.get(PURE_ENV, "").strip().lower() in ("1", "yes", "true", "on"):
        return f"{PURE_ENV}=1"
    for mod in modules:
        ext = _extension(mod)
        if ext is None:
            return "not compiled" if mod == modules[0] else f"no compiled build of {mod}"
        if _source(mod).stat().st_mtime_ns > ext.stat().st_mtime_ns:
            return f"compiled build is stale: {mod} was edited after it (rebuild with make)"
    return None


class _PureFinder(importlib.abc.MetaPathFinder):
    """Loads the listed modules from their sources, ahead of the compiled extensions beside them."""

    def __init__(self, modules: Sequence[str]) -> None:
        self.modules = frozenset(modules)

    def find_spec(self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in self.modules:
            return None
        return importlib.util.spec_from_file_location(fullname, _source(fullname))


_status: NativeStatus | None = None


def install() -> NativeStatus:
    """Decide compiled or pure for this process (once) and install the pure finder if needed."""
    global _status
    if _status is None:
        reason = _decide(COMPILED_MODULES)
        if reason is not None:
            sys.meta_path.insert(0, _PureFinder(COMPILED_MODULES))
            _status = NativeStatus((), reason)
        else:
            _status = NativeStatus(COMPILED_MODULES, None)
    return _status


def status() -> NativeStatus:
    """Which modules run compiled in this process, and why not when they do not."""
    return install()
