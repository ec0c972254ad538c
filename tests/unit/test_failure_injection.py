"""Failure injection on the autopilot side (autopilot.hil.failure_injection): each unit and type, clearing,
refusals, motors."""

from __future__ import annotations

import math

import pytest

from autopilot.hil.failure_injection import GPS_WRONG_NORTH_M, FailureInjector, FailureType, FailureUnit
from autopilot.hil.sensor_adapter import BaroSample, GpsSample, ImuSample, MagSample, SensorFrame, TruthState
from autopilot.model.frames import EARTH_RADIUS_M


def frame(t: int, k: float = 0.0) -> SensorFrame:
    return SensorFrame(t, False, ImuSample(t, (0.1 + k, 0.0, -9.8), (0.01, 0.02 + k, 0.03)),
                       BaroSample(t, 95000.0, 488.0 + k, 15.0), MagSample(t, (0.2 + k, 0.01, 0.4)),
                       GpsSample(t, 3, 47.0 + k * 1e-5, 8.0, 488.0, (1.0, 0.0, 0.0), 0.9, 1.3, 10),
                       TruthState(t, 47.0, 8.0, 488.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)))


def test_nothing_injected_passes_the_frame_through() -> None:
    inj = FailureInjector()
    f = frame(0)
    assert not inj.active and inj.apply(f) == f and inj.motors((0.5, 0.5, 0.5, 0.5)) == (0.5, 0.5, 0.5, 0.5)


@pytest.mark.parametrize("unit", [FailureUnit.SENSOR_GPS, FailureUnit.SENSOR_BARO, FailureUnit.SENSOR_MAG])
def test_off_removes_the_sample_and_ok_restores_it(unit: FailureUnit) -> None:
    inj = FailureInjector()
    assert inj.set(unit, FailureType.OFF, 0) is None
    out = inj.apply(frame(0))
    field = {FailureUnit.SENSOR_GPS: "gps", FailureUnit.SENSOR_BARO: "baro", FailureUnit.SENSOR_MAG: "mag"}[unit]
    assert getattr(out, field) is None
    assert inj.set(unit, FailureType.OK, 0) is None
    assert getattr(inj.apply(frame(2000)), field) is not None


def test_stuck_repeats_the_last_value_and_wrong_gps_is_a_50_m_glitch() -> None:
    inj = FailureInjector()
    inj.apply(frame(0, 0.0))
    inj.set(FailureUnit.SENSOR_ACCEL, FailureType.STUCK, 0)
    inj.set(FailureUnit.SENSOR_BARO, FailureType.STUCK, 0)
    out = inj.apply(frame(2000, 1.0))
    assert out.imu.accel_frd_m_s2 == (0.1, 0.0, -9.8) and out.imu.gyro_frd_rad_s == (0.01, 1.02, 0.03)
    assert out.baro is not None and out.baro.alt_amsl_m == 488.0 and out.baro.time_usec == 2000
    inj.set(FailureUnit.SENSOR_GPS, FailureType.WRONG, 0)
    g = inj.apply(frame(4000)).gps
    assert g is not None and math.radians(g.lat_deg - 47.0) * EARTH_RADIUS_M == pytest.approx(GPS_WRONG_NORTH_M)
    inj.set(FailureUnit.SENSOR_GYRO, FailureType.GARBAGE, 0)
    assert inj.apply(frame(6000)).imu.gyro_frd_rad_s == (10.0, 10.0, 10.0)


def test_motors_and_refusals() -> None:
    inj = FailureInjector()
    assert inj.set(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 3) is None
    assert inj.motors((0.5, 0.6, 0.7, 0.8)) == (0.5, 0.6, 0.0, 0.8)
    assert inj.set(FailureUnit.SYSTEM_MOTOR, FailureType.OFF, 0) is None
    assert inj.motors((0.5, 0.6, 0.7, 0.8)) == (0.0, 0.0, 0.0, 0.0)
    assert inj.set(FailureUnit.SYSTEM_MOTOR, FailureType.OK, 0) is None and not inj.active
    assert inj.set(FailureUnit.SYSTEM_MOTOR, FailureType.STUCK, 1) is not None
    assert inj.set(5, 1, 0) is not None  # optical flow: not simulated
    assert inj.set(FailureUnit.SENSOR_GPS, 7, 0) is not None  # intermittent: not supported
