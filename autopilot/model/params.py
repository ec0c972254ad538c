"""Parameters: declared once, with unit, default and range (PX4's parameter YAML, ArduPilot's @Units/@Range).

Each module that has tunable values declares a tuple of :class:`ParamSpec` next to the code that
uses them (e.g. ``autopilot.control.feedback_linearization.PARAMS``); :mod:`autopilot.flight.param_table`
collects them into the one table the vehicle exposes as MAVLink parameters (all REAL32, names of at
most 16 characters, stable). :class:`ParamStore` holds the current values; persistence to a file is
the shell's job.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass

_NAME_RE = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")


class ParamError(ValueError):
    """An unknown parameter name, or a value outside the declared range. The message names both."""


@dataclass(frozen=True, slots=True)
class ParamSpec:
    name: str
    """At most 16 characters, upper case (MAVLink param_id)."""
    default: float
    min: float
    max: float
    unit: str
    description: str

    def __post_init__(self) -> None:
        if not _NAME_RE.match(self.name):
            raise ValueError(f"parameter name {self.name!r} must be 1-16 of A-Z, 0-9, _ starting with a letter")
        if not (self.min <= self.default <= self.max):
            raise ValueError(f"parameter {self.name}: default {self.default} outside [{self.min}, {self.max}]")

    def check(self, value: float) -> float:
        v = float(value)
        if not math.isfinite(v) or v < self.min or v > self.max:
            raise ParamError(f"parameter {self.name} = {value!r} is out of range [{self.min}, {self.max}] {self.unit}")
        return v


class ParamStore:
    """Current values of a fixed table of parameters, in declaration order (stable MAVLink indices).

    ``version`` increases on every change, so consumers can rebuild derived gains only when needed.
    """

    def __init__(self, specs: Iterable[ParamSpec]) -> None:
        self._specs: dict[str, ParamSpec] = {}
        for spec in specs:
            if spec.name in self._specs:
                raise ValueError(f"parameter {spec.name} declared twice")
            self._specs[spec.name] = spec
        self._names = list(self._specs)
        self._values: dict[str, float] = {n: s.default for n, s in self._specs.items()}
        self.version = 0

    def __len__(self) -> int:
        return len(self._names)

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._specs

    def spec(self, name: str) -> ParamSpec:
        try:
            return self._specs[name]
        except KeyError:
            raise ParamError(f"unknown parameter {name!r}") from None

    def index_of(self, name: str) -> int:
        self.spec(name)
        return self._names.index(name)

    def name_at(self, index: int) -> str:
        if not 0 <= index < len(self._names):
            raise ParamError(f"parameter index {index} out of range 0..{len(self._names) - 1}")
        return self._names[index]

    def get(self, name: str) -> float:
        self.spec(name)
        return self._values[name]

    def __getitem__(self, name: str) -> float:
        return self.get(name)

    def set(self, name: str, value: float) -> float:
        """Set a value after checking its range; returns the stored value. Raises :class:`ParamError`."""
        v = self.spec(name).check(value)
        if self._values[name] != v:
            self._values[name] = v
            self.version += 1
        return v

    def update(self, values: Mapping[str, float]) -> None:
        """Set several values atomically: all are checked before any is stored."""
        checked = {n: self.spec(n).check(v) for n, v in values.items()}
        for n, v in checked.items():
            if self._values[n] != v:
                self._values[n] = v
                self.version += 1

    def values(self) -> dict[str, float]:
        return dict(self._values)
