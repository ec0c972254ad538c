"""The commander's and the battery's typed configs: decoded once from the parameters, pushed on change."""

from __future__ import annotations

import pytest

from autopilot.flight.battery import BatteryConfig, BatteryModel
from autopilot.flight.commander import CommanderConfig
from autopilot.flight.param_table import make_param_store


def test_auto_disarm_times_from_the_parameters() -> None:
    p = make_param_store()
    p.set("COM_DISARM_LAND", 3.5)
    p.set("COM_DISARM_PRFLT", -1.0)
    config = CommanderConfig.from_params(p)
    assert (config.disarm_land_s, config.disarm_preflight_s) == (3.5, -1.0)


def test_battery_config_pushed_changes_the_estimate_and_keeps_the_energy_used() -> None:
    p = make_param_store()
    battery = BatteryModel(BatteryConfig.from_params(p))
    battery.integrate((0.3, 0.3, 0.3, 0.3), 60.0)
    before = battery.estimate
    p.set("BAT_CAPACITY", 2.0 * p.get("BAT_CAPACITY"))
    battery.configure(BatteryConfig.from_params(p))
    battery.integrate((0.3, 0.3, 0.3, 0.3), 0.0)
    after = battery.estimate
    assert after.energy_used_j == before.energy_used_j > 0.0
    assert 100.0 - after.remaining_pct == pytest.approx(0.5 * (100.0 - before.remaining_pct))
