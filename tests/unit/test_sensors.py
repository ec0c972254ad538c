"""Sensors: exact values without noise, noise statistics, bias random walk, GPS rate and latency
(sitl.physics.sensors)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.model.frames import DEFAULT_HOME, GRAVITY_M_S2, geodetic_from_ned, quat_from_euler, rotate_ned_to_frd
from autopilot.model.vehicle import Airframe, SensorSpec
from sitl.physics.plant import Plant, PlantConfig
from sitl.physics.sensors import SensorModel, isa_altitude_m, isa_pressure_hpa, isa_temperature_k

MAG_NED = (0.21, 0.015, 0.43)
LEVEL = (1.0, 0.0, 0.0, 0.0)
ZERO = (0.0, 0.0, 0.0)
REST_FORCE = (0.0, 0.0, -GRAVITY_M_S2)


def model(spec: SensorSpec, noise: bool = True, seed: int = 0) -> SensorModel:
    return SensorModel(spec, DEFAULT_HOME, MAG_NED, noise, np.random.default_rng(seed))


def test_isa_values() -> None:
    assert isa_pressure_hpa(0.0) == pytest.approx(1013.25)
    assert isa_pressure_hpa(1000.0) == pytest.approx(898.75, abs=0.05)  # ISA table
    assert isa_temperature_k(1000.0) - 273.15 == pytest.approx(8.5)
    assert isa_altitude_m(isa_pressure_hpa(488.0)) == pytest.approx(488.0, abs=1e-9)


def test_without_noise_every_reading_is_exact_and_nothing_is_drawn(airframe: Airframe) -> None:
    rng = np.random.default_rng(3)
    before = rng.bit_generator.state
    spec = dataclasses.replace(airframe.sensors, gps_latency_s=0.0)
    m = SensorModel(spec, DEFAULT_HOME, MAG_NED, False, rng)
    q = quat_from_euler(0.2, -0.3, 1.1)
    r = m.sample(0, 0.002, (1.0, 2.0, -30.0), (0.5, 0.0, -1.0), q, (0.1, -0.2, 0.3), (0.4, -0.5, -9.0))
    assert r.accel_frd_m_s2 == (0.4, -0.5, -9.0)
    assert r.gyro_frd_rad_s == (0.1, -0.2, 0.3)
    assert r.mag_frd_gauss == rotate_ned_to_frd(q, MAG_NED)
    assert r.pressure_hpa == isa_pressure_hpa(DEFAULT_HOME.alt_m + 30.0)
    assert r.pressure_alt_m == pytest.approx(DEFAULT_HOME.alt_m + 30.0, abs=1e-9)
    assert r.temperature_c == pytest.approx(15.0 - 0.0065 * (DEFAULT_HOME.alt_m + 30.0))
    assert r.gps is not None  # no latency: the fix measured at t = 0 is delivered at once
    assert r.gps.eph_m == 0.0 and r.gps.epv_m == 0.0
    assert rng.bit_generator.state == before


def test_plant_accelerometer_reads_minus_g_level_on_the_ground(airframe: Airframe) -> None:
    plant = Plant(airframe, PlantConfig(noise=False), np.random.default_rng(0))
    r0 = plant.sensors()
    plant.step([0.0] * 4, False, 2000)
    r1 = plant.sensors()
    for r in (r0, r1):
        assert r.accel_frd_m_s2 == pytest.approx(REST_FORCE, abs=1e-12)
        assert r.gyro_frd_rad_s == ZERO
        assert r.pressure_alt_m == pytest.approx(DEFAULT_HOME.alt_m, abs=1e-9)
    assert r1.time_usec == 2000


def test_white_noise_matches_the_configured_densities(airframe: Airframe) -> None:
    # GIVEN no biases (random walk, turn-on) and no baro drift, 20k samples at 500 Hz
    spec = dataclasses.replace(airframe.sensors, gyro_bias_random_walk_rad_s2_sqrt_hz=0.0,
                               accel_bias_random_walk_m_s3_sqrt_hz=0.0, gyro_turn_on_bias_rad_s=0.0,
                               accel_turn_on_bias_m_s2=0.0, baro_drift_hpa_sqrt_s=0.0)
    m = model(spec, seed=11)
    dt = 0.002
    n = 20_000
    acc, gyr, mag, baro = (np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(n))
    for k in range(n):
        r = m.sample(k * 2000, dt, (0.0, 0.0, -5.0), ZERO, LEVEL, ZERO, REST_FORCE)
        acc[k], gyr[k], mag[k], baro[k] = r.accel_frd_m_s2, r.gyro_frd_rad_s, r.mag_frd_gauss, r.pressure_hpa
    # THEN sigma = density * sqrt(rate) per axis, within 5 %, around the true values
    sigma_a = spec.accel_noise_density_m_s2_sqrt_hz * math.sqrt(1 / dt)
    sigma_g = spec.gyro_noise_density_rad_s_sqrt_hz * math.sqrt(1 / dt)
    for axis in range(3):
        assert np.std(acc[:, axis]) == pytest.approx(sigma_a, rel=0.05)
        assert np.std(gyr[:, axis]) == pytest.approx(sigma_g, rel=0.05)
        assert np.std(mag[:, axis]) == pytest.approx(spec.mag_noise_gauss, rel=0.05)
        assert abs(np.mean(gyr[:, axis])) < 5 * sigma_g / math.sqrt(n)
        assert abs(np.mean(acc[:, axis]) - REST_FORCE[axis]) < 5 * sigma_a / math.sqrt(n)
    assert np.std(baro) == pytest.approx(spec.baro_noise_hpa, rel=0.05)
    assert np.mean(baro) == pytest.approx(isa_pressure_hpa(DEFAULT_HOME.alt_m + 5.0), abs=5 * spec.baro_noise_hpa
                                          / math.sqrt(n))
    # and the axes are independent
    assert abs(np.corrcoef(gyr[:, 0], gyr[:, 1])[0, 1]) < 0.03


def test_bias_random_walk_grows_like_sqrt_t(airframe: Airframe) -> None:
    # GIVEN no white noise: the reading minus the truth is the bias; 20k samples at 20 Hz (1000 s)
    spec = dataclasses.replace(airframe.sensors, gyro_noise_density_rad_s_sqrt_hz=0.0,
                               accel_noise_density_m_s2_sqrt_hz=0.0)
    m = model(spec, seed=12)
    dt = 0.05
    n = 20_000
    gyr = np.empty((n, 3))
    acc = np.empty((n, 3))
    for k in range(n):
        r = m.sample(k * 50_000, dt, ZERO, ZERO, LEVEL, ZERO, ZERO)
        gyr[k], acc[k] = r.gyro_frd_rad_s, r.accel_frd_m_s2
    assert m.gyro_bias_frd_rad_s == tuple(gyr[-1])
    # THEN increments over a lag of t have std = random_walk * sqrt(t) (pooled over the 3 axes), for t = 1 s
    # and t = 10 s: the bias spreads like sqrt(t)
    walks = ((gyr, spec.gyro_bias_random_walk_rad_s2_sqrt_hz), (acc, spec.accel_bias_random_walk_m_s3_sqrt_hz))
    for series, rw in walks:
        for lag_s, tol in ((1.0, 0.05), (10.0, 0.12)):
            lag = round(lag_s / dt)
            inc = series[lag::lag] - series[:-lag:lag]
            assert np.sqrt(np.mean(inc**2)) == pytest.approx(rw * math.sqrt(lag_s), rel=tol)


def test_gps_rate_latency_and_truth_at_measurement_time(airframe: Airframe) -> None:
    # GIVEN a vehicle flying north at 2 m/s, sampled every 2 ms, GPS at 10 Hz with 100 ms latency, no noise
    m = model(dataclasses.replace(airframe.sensors, gps_rate_hz=10.0, gps_latency_s=0.1), noise=False)
    fixes = []
    for k in range(1001):  # 0 .. 2 s
        t_usec = k * 2000
        north = 2.0 * t_usec * 1e-6
        r = m.sample(t_usec, 0.002, (north, 0.0, -10.0), (2.0, 0.0, 0.0), LEVEL, ZERO, REST_FORCE)
        if r.gps is not None:
            fixes.append((t_usec, r.gps))
    # THEN one fix every 100 ms, each delivered 100 ms after it was measured
    assert [t for t, _ in fixes] == [100_000 * i for i in range(1, 21)]
    for t_usec, fix in fixes:
        assert fix.time_usec == t_usec - 100_000
        lat, lon, alt = geodetic_from_ned(DEFAULT_HOME, (2.0 * fix.time_usec * 1e-6, 0.0, -10.0))
        assert (fix.lat_deg, fix.lon_deg, fix.alt_m) == (lat, lon, alt)
        assert fix.vel_ned_m_s == (2.0, 0.0, 0.0)
        assert fix.fix_type == 3 and fix.satellites >= 6


def test_gps_noise_statistics(airframe: Airframe) -> None:
    spec = dataclasses.replace(airframe.sensors, gps_rate_hz=100.0, gps_latency_s=0.0,
                               gps_horizontal_correlated_m=0.0, gps_vertical_correlated_m=0.0)
    m = model(spec, seed=13)
    n = 5000
    pos = np.empty((n, 3))
    vel = np.empty((n, 3))
    for k in range(n):
        r = m.sample(k * 10_000, 0.01, ZERO, ZERO, LEVEL, ZERO, REST_FORCE)
        assert r.gps is not None
        lat_m = math.radians(r.gps.lat_deg - DEFAULT_HOME.lat_deg) * 6378137.0
        lon_m = math.radians(r.gps.lon_deg - DEFAULT_HOME.lon_deg) * 6378137.0 * math.cos(
            math.radians(DEFAULT_HOME.lat_deg))
        pos[k] = (lat_m, lon_m, r.gps.alt_m - DEFAULT_HOME.alt_m)
        vel[k] = r.gps.vel_ned_m_s
    assert np.std(pos[:, 0]) == pytest.approx(spec.gps_horizontal_noise_m, rel=0.05)
    assert np.std(pos[:, 1]) == pytest.approx(spec.gps_horizontal_noise_m, rel=0.05)
    assert np.std(pos[:, 2]) == pytest.approx(spec.gps_vertical_noise_m, rel=0.05)
    for axis in range(3):
        assert np.std(vel[:, axis]) == pytest.approx(spec.gps_velocity_noise_m_s, rel=0.05)
    assert r.gps is not None
    assert r.gps.eph_m == spec.gps_horizontal_noise_m and r.gps.epv_m == spec.gps_vertical_noise_m


def test_reset_draws_new_turn_on_biases(airframe: Airframe) -> None:
    m = model(airframe.sensors, seed=2)
    first = m.gyro_bias_frd_rad_s
    for k in range(30):
        m.sample(k * 2000, 0.002, ZERO, ZERO, LEVEL, ZERO, REST_FORCE)
    assert m.gyro_bias_frd_rad_s != first
    m.reset()
    assert m.gyro_bias_frd_rad_s not in (ZERO, first) and m.accel_bias_frd_m_s2 != ZERO
    assert model(airframe.sensors, noise=False).gyro_bias_frd_rad_s == ZERO
    with pytest.raises(ValueError, match="interval_s"):
        m.sample(0, 0.0, ZERO, ZERO, LEVEL, ZERO, REST_FORCE)


def test_plant_sensor_noise_uses_the_frame_interval(airframe: Airframe) -> None:
    # GIVEN a noisy plant resting on the ground, frames of 4 ms (250 Hz)
    spec = dataclasses.replace(airframe.sensors, gyro_bias_random_walk_rad_s2_sqrt_hz=0.0)
    af = dataclasses.replace(airframe, sensors=spec)
    plant = Plant(af, PlantConfig(noise=True), np.random.default_rng(8))
    gyro = []
    for _ in range(5000):
        plant.step([0.0] * 4, False, 4000)
        gyro.append(plant.sensors().gyro_frd_rad_s[0])
    # THEN the gyro noise is density * sqrt(250 Hz)
    assert np.std(gyro) == pytest.approx(spec.gyro_noise_density_rad_s_sqrt_hz * math.sqrt(250.0), rel=0.05)


def test_turn_on_biases_have_the_configured_spread(airframe: Airframe) -> None:
    spec = airframe.sensors
    gyro = np.array([model(spec, seed=s).gyro_bias_frd_rad_s for s in range(400)])
    accel = np.array([model(spec, seed=s).accel_bias_frd_m_s2 for s in range(400)])
    assert np.std(gyro) == pytest.approx(spec.gyro_turn_on_bias_rad_s, rel=0.1)
    assert np.std(accel) == pytest.approx(spec.accel_turn_on_bias_m_s2, rel=0.1)


def test_gps_error_is_gauss_markov_with_the_configured_sigma_and_time_constant(airframe: Airframe) -> None:
    # GIVEN only the correlated part (no white noise), 10 Hz for 2000 s, tau 20 s
    spec = dataclasses.replace(airframe.sensors, gps_rate_hz=10.0, gps_latency_s=0.0, gps_horizontal_noise_m=0.0,
                               gps_vertical_noise_m=0.0, gps_correlation_time_s=20.0)
    m = model(spec, seed=21)
    north = []
    for k in range(20_000):
        r = m.sample(k * 100_000, 0.1, ZERO, ZERO, LEVEL, ZERO, REST_FORCE)
        assert r.gps is not None
        north.append(math.radians(r.gps.lat_deg - DEFAULT_HOME.lat_deg) * 6378137.0)
    e = np.asarray(north)
    # THEN its std is the configured sigma and the lag-tau autocorrelation is exp(-1)
    assert np.std(e) == pytest.approx(spec.gps_horizontal_correlated_m, rel=0.15)
    lag = 200
    rho = np.corrcoef(e[:-lag], e[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.12)
    assert r.gps.eph_m == pytest.approx(spec.gps_horizontal_correlated_m)


def test_baro_drift_is_a_random_walk(airframe: Airframe) -> None:
    spec = dataclasses.replace(airframe.sensors, baro_noise_hpa=0.0, baro_drift_hpa_sqrt_s=0.01)
    m = model(spec, seed=22)
    p0 = isa_pressure_hpa(DEFAULT_HOME.alt_m)
    drift = np.array([m.sample(k * 50_000, 0.05, ZERO, ZERO, LEVEL, ZERO, REST_FORCE).pressure_hpa - p0
                      for k in range(20_000)])
    inc = drift[200::200] - drift[:-200:200]  # 10 s increments
    assert np.sqrt(np.mean(inc**2)) == pytest.approx(0.01 * math.sqrt(10.0), rel=0.12)
