"""The setup parameters QGroundControl's PX4 plugin reads at start: present, non-zero where QGC checks for zero,
and fixed (a PARAM_SET to another value is refused)."""

from __future__ import annotations

import pytest

from autopilot.model.params import ParamError, ParamStore
from autopilot.model.vehicle_setup import PARAMS

QGC_PX4_SETUP_CHECKS = ("SYS_AUTOSTART", "CAL_GYRO0_ID", "CAL_ACC0_ID", "CAL_MAG0_ID")
"""Each must be non-zero, or QGC's PX4 plugin says the component needs setup (AirframeComponent, SensorsComponent)."""


def test_setup_parameters_say_set_up() -> None:
    store = ParamStore(PARAMS)
    for name in QGC_PX4_SETUP_CHECKS:
        assert store.get(name) != 0.0, name
    assert store.get("COM_RC_IN_MODE") == 1.0  # PX4RadioComponent: 1 = no RC calibration needed
    for name in store:
        assert float(int(store.get(name))) == store.get(name)  # integers, exact in REAL32
        assert abs(store.get(name)) < 2**24


def test_setup_parameters_are_fixed() -> None:
    store = ParamStore(PARAMS)
    with pytest.raises(ParamError, match="SYS_AUTOSTART"):
        store.spec("SYS_AUTOSTART").check(4010.0)
    assert store.spec("SYS_AUTOSTART").check(4001.0) == 4001.0
