"""Scheduled plant faults (sitl.physics.faults): parsing with errors that name the token, GPS off/offset in the
delivered fixes, a motor failure in the motor path, and repeatability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.model.frames import EARTH_RADIUS_M
from autopilot.model.vehicle import Airframe
from sitl.physics.faults import FaultError, GpsOff, GpsOffset, MotorFailure, parse_fault
from sitl.physics.plant import Plant, PlantConfig


def test_parse_each_kind() -> None:
    assert parse_fault("gps_off:10:20") == GpsOff(10.0, 20.0)
    assert parse_fault("gps_offset:5:4:50,-10") == GpsOffset(5.0, 4.0, (50.0, -10.0))
    assert parse_fault("motor:3:2") == MotorFailure(3.0, 2, 0.0)
    assert parse_fault("motor:3:1:0.5") == MotorFailure(3.0, 1, 0.5)


@pytest.mark.parametrize("spec,token", [
    ("gps_of:1:2", "'gps_of'"), ("gps_off:x:2", "'x'"), ("gps_off:1", "T:D"), ("gps_offset:1:2:50", "'50'"),
    ("motor:1:4", "'4'"), ("motor:1:0:1.5", "'1.5'"), ("gps_off:-1:2", "'-1'"), ("gps_off:1:nan", "'nan'"),
])
def test_bad_specs_name_the_token(spec: str, token: str) -> None:
    with pytest.raises(FaultError, match=token.replace(".", r"\.")):
        parse_fault(spec)


def _fixes(airframe: Airframe, faults: tuple, seconds: float = 3.0) -> list[tuple[int, float, float]]:
    plant = Plant(airframe, PlantConfig(noise=False, faults=faults), np.random.default_rng(0))
    out = []
    for _ in range(round(seconds / 0.002)):
        r = plant.sensors()
        if r.gps is not None:
            out.append((r.time_usec, r.gps.lat_deg, r.gps.lon_deg))
        plant.step((0.0,) * 4, False, 2000)
    return out


def test_gps_off_drops_the_fixes_in_its_window(airframe: Airframe) -> None:
    clean = _fixes(airframe, ())
    off = _fixes(airframe, (GpsOff(1.0, 1.0),))
    assert [f for f in clean if not 1_000_000 <= f[0] < 2_000_000] == off
    assert len(off) < len(clean)


def test_gps_offset_moves_the_fixes_in_its_window(airframe: Airframe) -> None:
    clean = dict((t, (lat, lon)) for t, lat, lon in _fixes(airframe, ()))
    moved = _fixes(airframe, (GpsOffset(1.0, 1.0, (50.0, -20.0)),))
    cos_lat = math.cos(math.radians(PlantConfig().home.lat_deg))
    for t, lat, lon in moved:
        n = math.radians(lat - clean[t][0]) * EARTH_RADIUS_M
        e = math.radians(lon - clean[t][1]) * EARTH_RADIUS_M * cos_lat
        expected = (50.0, -20.0) if 1_000_000 <= t < 2_000_000 else (0.0, 0.0)
        assert (n, e) == pytest.approx(expected, abs=1e-6)


def test_a_failed_motor_stops_spinning_from_its_start_time(airframe: Airframe) -> None:
    plant = Plant(airframe, PlantConfig(noise=False, faults=(MotorFailure(0.5, 2, 0.0),)), np.random.default_rng(0))
    speeds = []
    for _ in range(500):
        plant.step((0.3,) * 4, True, 2000)
        speeds.append(plant.state.motor_speeds_rad_s)
    before, after = speeds[240], speeds[-1]
    assert before[2] == pytest.approx(before[0])
    assert after[2] < 0.01 * after[0]
    half = Plant(airframe, PlantConfig(noise=False, faults=(MotorFailure(0.0, 1, 0.25),)), np.random.default_rng(0))
    for _ in range(500):
        half.step((0.3,) * 4, True, 2000)
    w = half.state.motor_speeds_rad_s
    assert w[1] == pytest.approx(0.5 * w[0], rel=1e-6)  # thrust 25 %: speed halves


def test_faults_repeat_bit_for_bit(airframe: Airframe) -> None:
    faults = (GpsOffset(0.5, 1.0, (50.0, 0.0)), GpsOff(2.0, 0.5))
    assert _fixes(airframe, faults) == _fixes(airframe, faults)


def test_plant_config_rejects_a_non_fault() -> None:
    with pytest.raises(ValueError, match="faults"):
        PlantConfig(faults=("gps_off",))  # type: ignore[arg-type]
