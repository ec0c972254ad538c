"""Persistent vehicle storage: one file per mission list type (mission, fence, rally).

A vehicle keeps its lists in one place (``--storage DIR``; see ``autopilot.__main__`` for the default),
as PX4 keeps ``dataman`` and ArduPilot its EEPROM/``eeprom.bin`` beside the parameters: a list uploaded
over MAVLink survives a restart, also after ``kill -9``.

Files, keyed by MAV_MISSION_TYPE (:class:`~autopilot.mission.items.MissionType`): ``mission.json``,
``fence.json``, ``rally.json`` in ``DIR``. The format is JSON, one object::

    {"format": "quadpilot-mission-list", "version": 1, "mission_type": 0, "count": N,
     "crc32": C, "items": [{"seq": 0, "frame": 6, "command": 16, ... , "z": 10.0}, ...]}

Every MISSION_ITEM_INT field is stored exactly as uploaded (integers for x/y, floats with Python's
shortest round-trip text; NaN as ``null``), so a download after a restart is identical to the upload.
``crc32`` (zlib.crc32 of the canonical JSON of ``items``) and ``count`` catch a damaged or truncated file.

Writing is atomic (:func:`atomic_write`): a temporary file in the same directory, flush, fsync, rename
over the old file, fsync the directory. A crash leaves the old or the new list, never half of one.

Reading never raises for bad content: :meth:`VehicleStorage.load` returns a :class:`LoadResult` whose
``error`` names the file and what is wrong (not JSON, truncated, checksum mismatch, a field out of range,
an item the vehicle cannot fly); the caller reports it (stderr and STATUSTEXT) and starts with an empty
list. A missing file is an empty list, no error.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import tempfile
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from autopilot.mission.items import MissionItem, MissionItemError, MissionType, validate_item

log = logging.getLogger("autopilot")
MAV_SEVERITY_ERROR: Final = 3

FORMAT: Final = "quadpilot-mission-list"
VERSION: Final = 1
FILE_NAMES: Final = {MissionType.MISSION: "mission.json", MissionType.FENCE: "fence.json",
                     MissionType.RALLY: "rally.json"}
"""The file of each list type, inside the storage directory."""
PARAMS_FILE_NAME: Final = "params.params"
"""The parameter file inside a storage directory when ``--params`` is not given."""

_INT_FIELDS: Final = ("seq", "frame", "command", "current", "autocontinue", "x", "y")
_FLOAT_FIELDS: Final = ("param1", "param2", "param3", "param4", "z")
_INT_RANGES: Final = {"seq": (0, 65535), "frame": (0, 255), "command": (0, 65535), "current": (0, 255),
                      "autocontinue": (0, 255), "x": (-(2**31), 2**31 - 1), "y": (-(2**31), 2**31 - 1)}

Validator = Callable[[MissionItem], object]
"""Checks one loaded item (e.g. :func:`autopilot.mission.items.validate_item`); raises MissionItemError."""


class StorageError(ValueError):
    """A stored list that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True, slots=True)
class LoadResult:
    """What :meth:`VehicleStorage.load` found: the items (empty on error) and the error text, if any."""

    items: tuple[MissionItem, ...]
    reason: str | None = None
    """What is wrong with the file (None: the list is good, or there is none)."""
    path: Path | None = None

    @property
    def error(self) -> str | None:
        """The file and what is wrong with it, for the log; None when the list is usable."""
        return None if self.reason is None else f"{self.path}: {self.reason}"


def atomic_write(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically: temporary file, fsync, rename, fsync of the directory. OSError."""
    directory = path.parent if str(path.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    try:
        dfd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


def _item_to_json(item: MissionItem) -> dict[str, Any]:
    out: dict[str, Any] = {name: int(getattr(item, name)) for name in _INT_FIELDS}
    for name in _FLOAT_FIELDS:
        value = float(getattr(item, name))
        out[name] = None if math.isnan(value) else value
    return out


def _canonical(items_json: list[dict[str, Any]]) -> bytes:
    return json.dumps(items_json, sort_keys=True, separators=(",", ":"), allow_nan=True).encode("ascii")


def format_list(mission_type: MissionType, items: Sequence[MissionItem]) -> str:
    """The file text of one list (see the module docstring)."""
    items_json = [_item_to_json(it) for it in items]
    doc = {"format": FORMAT, "version": VERSION, "mission_type": int(mission_type), "count": len(items_json),
           "crc32": zlib.crc32(_canonical(items_json)), "items": items_json}
    return json.dumps(doc, indent=1, allow_nan=True) + "\n"


def _item_from_json(raw: Any, index: int, mission_type: MissionType) -> MissionItem:
    if not isinstance(raw, dict):
        raise StorageError(f"item {index}: expected an object, got {type(raw).__name__}")
    kwargs: dict[str, Any] = {}
    for name in _INT_FIELDS:
        value = raw.get(name)
        if not isinstance(value, int) or isinstance(value, bool):
            raise StorageError(f"item {index}: {name} must be an integer, got {value!r}")
        lo, hi = _INT_RANGES[name]
        if not lo <= value <= hi:
            raise StorageError(f"item {index}: {name} {value} not in [{lo}, {hi}]")
        kwargs[name] = value
    for name in _FLOAT_FIELDS:
        value = raw.get(name, "missing")
        if value is None:
            kwargs[name] = math.nan
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            kwargs[name] = float(value)
        else:
            raise StorageError(f"item {index}: {name} must be a number or null, got {value!r}")
    if kwargs["seq"] != index:
        raise StorageError(f"item {index}: seq is {kwargs['seq']}, expected {index}")
    return MissionItem(mission_type=int(mission_type), **kwargs)


def parse_list(text: str, mission_type: MissionType, validate: Validator | None = None) -> list[MissionItem]:
    """The items of a stored list; raises :class:`StorageError` naming what is wrong."""
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise StorageError(f"not valid JSON (truncated or damaged?): {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise StorageError(f"not a {FORMAT} file")
    if doc.get("version") != VERSION:
        raise StorageError(f"version {doc.get('version')!r} not supported (expected {VERSION})")
    if doc.get("mission_type") != int(mission_type):
        raise StorageError(f"mission_type is {doc.get('mission_type')!r}, expected {int(mission_type)}")
    items_json = doc.get("items")
    if not isinstance(items_json, list):
        raise StorageError("'items' is not a list")
    if doc.get("count") != len(items_json):
        raise StorageError(f"count is {doc.get('count')!r} but {len(items_json)} items are stored (truncated?)")
    if doc.get("crc32") != zlib.crc32(_canonical(items_json)):
        raise StorageError("checksum mismatch: the items were damaged")
    items = [_item_from_json(raw, i, mission_type) for i, raw in enumerate(items_json)]
    if validate is not None:
        for item in items:
            try:
                validate(item)
            except MissionItemError as exc:
                raise StorageError(f"item {item.seq}: {exc.result.name}: {exc}") from None
    return items


class VehicleStorage:
    """The list files of one vehicle in ``directory`` (created on the first save if missing).

    ``prefix`` goes before each file name (``vehicle1.`` -> ``vehicle1.mission.json``): the lists kept
    beside a ``--params vehicle1.params`` file stay apart from another vehicle's in the same folder.
    """

    def __init__(self, directory: Path, prefix: str = "") -> None:
        self.directory = Path(directory)
        self.prefix = prefix

    @classmethod
    def beside_params(cls, params_path: Path) -> VehicleStorage:
        """The storage of a vehicle started with only ``--params FILE``: ``FILE``'s folder, prefix ``STEM.``."""
        return cls(params_path.parent, f"{params_path.stem}.")

    def path(self, mission_type: MissionType) -> Path:
        try:
            return self.directory / (self.prefix + FILE_NAMES[MissionType(mission_type)])
        except (KeyError, ValueError):
            raise ValueError(f"no storage for mission_type {mission_type!r}") from None

    def load(self, mission_type: MissionType, validate: Validator | None = None) -> LoadResult:
        """The stored list (empty if there is none); never raises for bad content (see the module docstring)."""
        path = self.path(mission_type)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return LoadResult((), None, path)
        except (OSError, UnicodeDecodeError) as exc:
            return LoadResult((), f"cannot read: {getattr(exc, 'strerror', None) or exc}", path)
        try:
            return LoadResult(tuple(parse_list(text, mission_type, validate)), None, path)
        except StorageError as exc:
            return LoadResult((), str(exc), path)

    def save(self, mission_type: MissionType, items: Sequence[MissionItem]) -> Path:
        """Store ``items`` as the list of ``mission_type`` atomically (an empty list is stored too). OSError."""
        path = self.path(mission_type)
        self.directory.mkdir(parents=True, exist_ok=True)
        atomic_write(path, format_list(mission_type, items))
        return path


_LIST_NAMES: Final = {MissionType.MISSION: "mission", MissionType.FENCE: "fence", MissionType.RALLY: "rally"}


class StoredMission:
    """The shell's use of a storage for the mission (and the fence and rally lists, ``mission_type``): loaded
    once at start, saved on every change, and what was wrong with a damaged file kept to be repeated
    (STATUSTEXT) to every ground station that connects.

    ``report(severity, text)``: a failed save (stderr and STATUSTEXT, the shell's report).
    """

    def __init__(self, storage: VehicleStorage | None, report: Callable[[int, str], None]) -> None:
        self.storage = storage
        self._report = report
        self.errors: list[str] = []
        """STATUSTEXT texts for ground stations (a damaged file at start)."""
        self._links_seen = -1

    def errors_due(self, links: int) -> list[str]:
        """:attr:`errors`, when the number of ground-station links grew since the last call (one connected)."""
        due = self.errors if links > self._links_seen else []
        self._links_seen = links
        return due

    def load(self, mission_type: MissionType = MissionType.MISSION,
             validate: Validator = validate_item) -> tuple[MissionItem, ...]:
        """The stored list (validated; empty if none, or if the file is damaged: then logged and kept in
        :attr:`errors`)."""
        if self.storage is None:
            return ()
        result = self.storage.load(mission_type, validate)
        if result.error is not None:
            self.unusable(mission_type, f"{result.error}", result.reason or "")
            return ()
        if result.items:
            log.info("%s of %d items loaded from %s", _LIST_NAMES[mission_type], len(result.items), result.path)
        return result.items

    def unusable(self, mission_type: MissionType, error: str, reason: str) -> None:
        """A stored list that cannot be used (logged, and kept for the ground stations)."""
        name = _LIST_NAMES[mission_type]
        log.error("stored %s unusable, starting empty: %s", name, error)
        self.errors.append(f"Stored {name} unusable, {name} empty: {reason}")

    def save(self, items: Sequence[MissionItem], mission_type: MissionType = MissionType.MISSION) -> None:
        if self.storage is None:
            return
        try:
            self.storage.save(mission_type, items)
        except OSError as exc:
            self._report(MAV_SEVERITY_ERROR, f"cannot store the {_LIST_NAMES[mission_type]} in "
                                             f"{self.storage.directory}: {exc.strerror or exc}")
