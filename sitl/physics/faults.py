"""Scheduled faults in the plant's sensor and motor paths (deterministic: simulated time only).

``python -m sitl --fault SPEC`` (repeatable), :func:`parse_fault`:

- ``gps_off:T:D``: no GPS fix is delivered from ``T`` for ``D`` seconds (a receiver outage);
- ``gps_offset:T:D:N,E``: every fix delivered from ``T`` for ``D`` seconds is moved ``N`` m north and ``E`` m
  east (a glitch: multipath, a spoofer);
- ``motor:T:INDEX[:EFFICIENCY]``: from ``T`` on, motor ``INDEX`` (0..3, the airframe's motor index) gives
  ``EFFICIENCY`` (0..1, default 0: dead) of its commanded thrust: its rotor-speed target is scaled by
  ``sqrt(EFFICIENCY)`` (thrust goes as speed squared).

Times are simulated seconds since the plant's start (or its last reset). Errors name the bad token.

Pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from autopilot.model.frames import EARTH_RADIUS_M
from sitl.physics.sensors import GpsReading


class FaultError(ValueError):
    """A --fault spec that cannot be read; the message names the token."""


@dataclass(frozen=True, slots=True)
class GpsOff:
    start_s: float
    duration_s: float


@dataclass(frozen=True, slots=True)
class GpsOffset:
    start_s: float
    duration_s: float
    offset_ne_m: tuple[float, float]


@dataclass(frozen=True, slots=True)
class MotorFailure:
    start_s: float
    index: int
    efficiency: float = 0.0


Fault = GpsOff | GpsOffset | MotorFailure

SYNTAX = "gps_off:T:D | gps_offset:T:D:N,E | motor:T:INDEX[:EFFICIENCY]"


def _number(token: str, what: str, spec: str, lo: float = 0.0, hi: float = math.inf) -> float:
    try:
        v = float(token)
    except ValueError:
        raise FaultError(f"fault {spec!r}: {what} {token!r} is not a number") from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise FaultError(f"fault {spec!r}: {what} {token!r} must be within [{lo:g}, {hi:g}]")
    return v


def parse_fault(spec: str) -> Fault:
    """One fault from its command-line form (see the module docstring)."""
    parts = spec.strip().split(":")
    kind, args = parts[0], parts[1:]
    if kind == "gps_off":
        if len(args) != 2:
            raise FaultError(f"fault {spec!r}: gps_off takes T:D (start and duration in s)")
        return GpsOff(_number(args[0], "start T", spec), _number(args[1], "duration D", spec))
    if kind == "gps_offset":
        if len(args) != 3:
            raise FaultError(f"fault {spec!r}: gps_offset takes T:D:N,E (s, s, m, m)")
        ne = args[2].split(",")
        if len(ne) != 2:
            raise FaultError(f"fault {spec!r}: offset {args[2]!r} must be N,E in m")
        return GpsOffset(_number(args[0], "start T", spec), _number(args[1], "duration D", spec),
                         (_number(ne[0], "north offset", spec, -1e5, 1e5), _number(ne[1], "east offset", spec,
                                                                                    -1e5, 1e5)))
    if kind == "motor":
        if len(args) not in (2, 3):
            raise FaultError(f"fault {spec!r}: motor takes T:INDEX[:EFFICIENCY]")
        if args[1] not in ("0", "1", "2", "3"):
            raise FaultError(f"fault {spec!r}: motor index {args[1]!r} must be 0, 1, 2 or 3")
        eff = _number(args[2], "efficiency", spec, 0.0, 1.0) if len(args) == 3 else 0.0
        return MotorFailure(_number(args[0], "start T", spec), int(args[1]), eff)
    raise FaultError(f"fault {spec!r}: unknown kind {kind!r} (expected {SYNTAX})")


class FaultSchedule:
    """The faults of one flight, applied by the plant (see the module docstring)."""

    def __init__(self, faults: tuple[Fault, ...]) -> None:
        self.faults = faults
        self.gps_faults = tuple(f for f in faults if isinstance(f, (GpsOff, GpsOffset)))
        self.motor_faults = tuple(f for f in faults if isinstance(f, MotorFailure))

    def motor_scales(self, time_usec: int) -> tuple[float, float, float, float] | None:
        """Per-motor rotor-speed target factors at ``time_usec``, or None when no motor has failed yet."""
        t = time_usec * 1e-6
        active = [f for f in self.motor_faults if t >= f.start_s]
        if not active:
            return None
        scales = [1.0, 1.0, 1.0, 1.0]
        for f in active:
            scales[f.index] = min(scales[f.index], math.sqrt(f.efficiency))
        return (scales[0], scales[1], scales[2], scales[3])

    def gps(self, fix: GpsReading, time_usec: int, home_lat_deg: float) -> GpsReading | None:
        """The fix as delivered at ``time_usec`` (dropped, moved or unchanged)."""
        t = time_usec * 1e-6
        for f in self.gps_faults:
            if not f.start_s <= t < f.start_s + f.duration_s:
                continue
            if isinstance(f, GpsOff):
                return None
            n, e = f.offset_ne_m
            lat = fix.lat_deg + math.degrees(n / EARTH_RADIUS_M)
            lon = fix.lon_deg + math.degrees(e / (EARTH_RADIUS_M * math.cos(math.radians(home_lat_deg))))
            fix = replace(fix, lat_deg=lat, lon_deg=lon)
        return fix
