"""The battery estimate's testing parameters (SIM_BAT_START, SIM_BAT_DRAIN, SIM_BAT_MIN_PCT)."""

from __future__ import annotations

import pytest

from autopilot.flight.battery import BatteryConfig, BatteryModel
from autopilot.flight.param_table import make_param_store

HOVER_N = (0.6, 0.6, 0.6, 0.6)


def drained_pct(values: dict[str, float], seconds: float = 60.0) -> float:
    store = make_param_store()
    store.update(values)
    model = BatteryModel(BatteryConfig.from_params(store))
    for _ in range(int(seconds * 10)):
        model.integrate(HOVER_N, 0.1)
    return model.estimate.remaining_pct


def test_defaults_drain_from_full() -> None:
    pct = drained_pct({})
    assert 0.0 < pct < 100.0


def test_drain_factor_multiplies_what_is_used() -> None:
    used_1 = 100.0 - drained_pct({}, seconds=10.0)
    used_5 = 100.0 - drained_pct({"SIM_BAT_DRAIN": 5.0}, seconds=10.0)
    assert used_5 == pytest.approx(5.0 * used_1, rel=1e-9)
    assert drained_pct({"SIM_BAT_DRAIN": 0.0}) == 100.0


def test_start_charge_and_floor() -> None:
    assert drained_pct({"SIM_BAT_START": 20.0, "SIM_BAT_DRAIN": 0.0}) == pytest.approx(20.0)
    assert drained_pct({"SIM_BAT_DRAIN": 1000.0, "SIM_BAT_MIN_PCT": 50.0}) == pytest.approx(50.0)
    assert drained_pct({"SIM_BAT_DRAIN": 1000.0}) == 0.0


def test_drain_factor_changed_in_flight_applies_from_then_on() -> None:
    store = make_param_store()
    model = BatteryModel(BatteryConfig.from_params(store))
    model.integrate(HOVER_N, 10.0)
    before = model.estimate.remaining_pct
    store.set("SIM_BAT_DRAIN", 10.0)
    model.configure(BatteryConfig.from_params(store))  # the core pushes the config when the parameters change
    model.integrate(HOVER_N, 0.0)
    assert model.estimate.remaining_pct == pytest.approx(before)
    model.integrate(HOVER_N, 1.0)
    assert 100.0 - model.estimate.remaining_pct == pytest.approx((100.0 - before) * 2.0, rel=1e-6)


def test_start_charge_changed_in_flight_applies_at_once() -> None:
    store = make_param_store()
    model = BatteryModel(BatteryConfig.from_params(store))
    model.integrate(HOVER_N, 1.0)
    store.set("SIM_BAT_START", 10.0)
    model.configure(BatteryConfig.from_params(store))
    model.integrate(HOVER_N, 0.01)
    assert model.estimate.remaining_pct < 10.0
