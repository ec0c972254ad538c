"""A battery estimate from what the autopilot commands (no battery sensor in the simulator link).

The HIL frames carry no battery voltage or current, so the autopilot estimates them from its own motor
commands, honestly and simply:

- each rotor's thrust ``T_i`` is what the mixer commanded (the steady state of its command, ``T = k_f w^2``,
  :mod:`autopilot.model.vehicle`; the motor lag is ignored); its aerodynamic power from momentum theory is the
  ideal induced power ``T^1.5 / sqrt(2 rho A)`` (A = the rotor disc area from ``BAT_PROP_DIAM``), divided by ``BAT_EFF``
  (figure of merit times motor and ESC efficiency) for the electrical power; ``BAT_AVIONICS_W`` adds the
  electronics. This is a hover-power model: it ignores climb and forward-flight power changes (tens of
  percent at most at this vehicle's speeds).
- the energy used is integrated over simulated time; remaining = 1 - used / (capacity * nominal voltage),
  capacity ``BAT_CAPACITY`` (mAh) at ``BAT_N_CELLS`` cells of 3.7 V nominal;
- the voltage is a linear open-circuit curve per cell from ``BAT_V_CHARGED`` (full) to ``BAT_V_EMPTY``
  (empty), without sag under load; the current is power / voltage.

So the figures say how long the flight has drawn at what load, not what a real pack would measure.

To exercise the battery failsafes in SITL (PX4#4428: they cannot be with defaults), three testing parameters
in the spirit of PX4's simulator battery (``SIM_BAT_DRAIN``, ``SIM_BAT_MIN_PCT``,
``docs/en/simulation/failsafes.md``): ``SIM_BAT_START`` is the charge at power-on (%; changed in flight, the
charge jumps by the difference), ``SIM_BAT_DRAIN`` multiplies the energy drawn from then on (a drain factor;
PX4's is a time to empty), ``SIM_BAT_MIN_PCT`` is a floor the charge does not go below. ``energy_used_j``
stays the model's estimate, unscaled.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from autopilot.model.params import ParamSpec, ParamStore

AIR_DENSITY_KG_M3 = 1.225
"""ISA sea level; the estimate does not track density altitude."""
NOMINAL_CELL_V = 3.7

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("BAT_CAPACITY", 450.0, 10.0, 100000.0, "mAh", "Battery capacity for the remaining-charge estimate"),
    ParamSpec("BAT_N_CELLS", 2.0, 1.0, 14.0, "cells", "Number of lithium cells in series"),
    ParamSpec("BAT_V_CHARGED", 4.2, 3.0, 4.5, "V", "Cell voltage when full"),
    ParamSpec("BAT_V_EMPTY", 3.5, 2.5, 4.0, "V", "Cell voltage when empty"),
    ParamSpec("BAT_PROP_DIAM", 0.0635, 0.01, 2.0, "m", "Propeller diameter for the momentum-theory power (2.5 in)"),
    ParamSpec("BAT_EFF", 0.5, 0.05, 1.0, "", "Figure of merit times motor and ESC efficiency (power estimate)"),
    ParamSpec("BAT_AVIONICS_W", 1.0, 0.0, 100.0, "W", "Electrical power of the electronics while powered"),
)
SIM_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("SIM_BAT_START", 100.0, 0.0, 100.0, "%", "Testing: state of charge at power-on"),
    ParamSpec("SIM_BAT_DRAIN", 1.0, 0.0, 1000.0, "", "Testing: factor on the energy drawn (0: never drains)"),
    ParamSpec("SIM_BAT_MIN_PCT", 0.0, 0.0, 100.0, "%", "Testing: the charge never drops below this"),
)
"""The testing parameters (added at the end of the parameter table: the indices of the others stay)."""


@dataclass(frozen=True, slots=True)
class BatteryEstimate:
    voltage_v: float
    current_a: float
    remaining_pct: float
    """0..100."""
    energy_used_j: float


@dataclass(frozen=True, slots=True)
class BatteryConfig:
    """The battery parameters (``BAT_*``), pushed by the core when the parameters change."""

    capacity_mah: float
    n_cells: float
    v_charged: float
    """Cell voltage when full (V)."""
    v_empty: float
    """Cell voltage when empty (V)."""
    prop_diam_m: float
    efficiency: float
    avionics_w: float
    sim_start_pct: float = 100.0
    """SIM_BAT_START: state of charge at power-on (%)."""
    sim_drain: float = 1.0
    """SIM_BAT_DRAIN: factor on the energy drawn from then on."""
    sim_min_pct: float = 0.0
    """SIM_BAT_MIN_PCT: the charge never drops below this (%)."""

    @classmethod
    def from_params(cls, p: ParamStore) -> BatteryConfig:
        return cls(p.get("BAT_CAPACITY"), p.get("BAT_N_CELLS"), p.get("BAT_V_CHARGED"), p.get("BAT_V_EMPTY"),
                   p.get("BAT_PROP_DIAM"), p.get("BAT_EFF"), p.get("BAT_AVIONICS_W"), p.get("SIM_BAT_START"),
                   p.get("SIM_BAT_DRAIN"), p.get("SIM_BAT_MIN_PCT"))


class BatteryModel:
    """Integrates the estimated electrical power over simulated time (see the module docstring)."""

    def __init__(self, config: BatteryConfig) -> None:
        self._energy_used_j = 0.0
        self._drained_j = 0.0
        """Energy taken from the charge: the estimate times SIM_BAT_DRAIN at the time it was drawn."""
        self._power_w = 0.0
        self._last: BatteryEstimate | None = None
        self.configure(config)
        self._last = self._estimate(0.0)

    def configure(self, config: BatteryConfig) -> None:
        """New parameters (the energy used so far is kept)."""
        radius = 0.5 * config.prop_diam_m
        self._induced_k = 1.0 / (math.sqrt(2.0 * AIR_DENSITY_KG_M3 * math.pi * radius * radius) * config.efficiency)
        self._cells = config.n_cells
        self._capacity_j = config.capacity_mah * 1e-3 * 3600.0 * NOMINAL_CELL_V * self._cells
        self._v_full = config.v_charged
        self._v_empty = min(config.v_empty, self._v_full)
        self._avionics_w = config.avionics_w
        self._start_frac = 0.01 * config.sim_start_pct
        self._drain = config.sim_drain
        self._min_frac = 0.01 * config.sim_min_pct

    def reset(self) -> None:
        """A fresh battery (after a simulator reset)."""
        self._energy_used_j = 0.0
        self._drained_j = 0.0
        self._power_w = 0.0
        self._last = self._estimate(0.0)

    def power_w(self, thrusts_n: Sequence[float]) -> float:
        """Estimated electrical power (W) with the rotors making ``thrusts_n`` (N each; empty when disarmed)."""
        p = self._avionics_w
        k = self._induced_k
        for thrust in thrusts_n:
            if thrust > 0.0:
                p += thrust * math.sqrt(thrust) * k
        return p

    def integrate(self, thrusts_n: Sequence[float], dt_s: float) -> None:
        """Integrate ``dt_s`` seconds at the power of ``thrusts_n`` (see :meth:`power_w`), once per frame.

        The estimate itself is built only when :attr:`estimate` is read (telemetry reads it a few times a
        second, not per frame); it is the same record :meth:`update` would have returned.
        """
        power = self.power_w(thrusts_n)
        if dt_s > 0.0:
            self._energy_used_j += power * dt_s
            self._drained_j += self._drain * power * dt_s
        self._power_w = power
        self._last = None

    def update(self, thrusts_n: Sequence[float], dt_s: float) -> BatteryEstimate:
        """Integrate ``dt_s`` seconds at the power of ``thrusts_n`` (see :meth:`power_w`); the new estimate."""
        self.integrate(thrusts_n, dt_s)
        return self.estimate

    def _estimate(self, power_w: float) -> BatteryEstimate:
        frac = max(self._min_frac, 0.0, self._start_frac - self._drained_j / self._capacity_j)
        voltage = self._cells * (self._v_empty + (self._v_full - self._v_empty) * frac)
        return BatteryEstimate(voltage, power_w / voltage if voltage > 0.0 else 0.0, 100.0 * frac, self._energy_used_j)

    @property
    def estimate(self) -> BatteryEstimate:
        if self._last is None:
            self._last = self._estimate(self._power_w)
        return self._last
