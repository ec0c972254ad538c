"""The sensor adapter (wire units -> SI, the only place) and the truth estimator behind the estimator interface."""

from __future__ import annotations

import math

import pytest

from autopilot.estimation.base import (
    EstimatorSource,
    TruthEstimator,
    estimator_source,
    make_estimator,
    origin_of,
)
from autopilot.estimation.eskf import Eskf
from autopilot.flight.param_table import make_param_store
from autopilot.hil.records import FIELDS_ACCEL, FIELDS_BARO, FIELDS_MAG, HilGps, HilSensor, HilStateQuaternion, SimFrame
from autopilot.hil.sensor_adapter import sensor_frame_from_sim
from autopilot.model.frames import GeoPoint, ned_from_geodetic


def _frame(fields: int, gps: HilGps | None = None) -> SimFrame:
    sensor = HilSensor(2_000_000, 0.1, -0.2, -9.8, 0.01, 0.02, 0.03, 0.2, 0.0, 0.4, 1013.25, 0.0, 110.5, 21.0, fields)
    state = HilStateQuaternion(2_000_000, (2.0, 0.0, 0.0, 0.0), 0.01, 0.02, 0.03, 473977420, 85455940, 488000,
                               150, -250, 30, 0, 0, 0, 0, 1000)
    return SimFrame(sensor, state, gps)


def test_units_are_converted_once_to_si() -> None:
    gps = HilGps(1_990_000, 3, 473977421, 85455941, 488123, 80, 65535, 0, 12, -34, 5, 65535, 11)
    sf = sensor_frame_from_sim(_frame(FIELDS_ACCEL | FIELDS_MAG | FIELDS_BARO, gps), reset=True)
    assert sf.reset and sf.time_usec == 2_000_000
    assert sf.imu.accel_frd_m_s2 == (0.1, -0.2, -9.8) and sf.imu.gyro_frd_rad_s == (0.01, 0.02, 0.03)
    assert sf.baro is not None and sf.baro.pressure_pa == pytest.approx(101325.0) and sf.baro.alt_amsl_m == 110.5
    assert sf.mag is not None and sf.mag.field_frd_gauss == (0.2, 0.0, 0.4)
    assert sf.gps is not None
    assert sf.gps.lat_deg == pytest.approx(47.3977421) and sf.gps.alt_amsl_m == pytest.approx(488.123)
    assert sf.gps.vel_ned_m_s == pytest.approx((0.12, -0.34, 0.05))
    assert sf.gps.eph_m == pytest.approx(0.8) and math.isinf(sf.gps.epv_m) and sf.gps.satellites_visible == 11
    t = sf.truth
    assert t.lat_deg == pytest.approx(47.397742) and t.lon_deg == pytest.approx(8.545594)
    assert t.alt_amsl_m == pytest.approx(488.0) and t.vel_ned_m_s == pytest.approx((1.5, -2.5, 0.3))


def test_sensors_not_updated_are_absent() -> None:
    sf = sensor_frame_from_sim(_frame(FIELDS_ACCEL), reset=False)
    assert sf.baro is None and sf.mag is None and sf.gps is None and not sf.reset


def test_truth_estimator_is_the_truth_around_the_origin() -> None:
    sf = sensor_frame_from_sim(_frame(FIELDS_ACCEL), reset=False)
    origin = GeoPoint(47.3977, 8.5455, 480.0)
    est = TruthEstimator()
    state = est.update(sf, origin)
    expected = ned_from_geodetic(origin, 47.397742, 8.545594, 488.0)
    assert state.pos_ned_m == pytest.approx(expected, abs=1e-9)
    assert state.q_ned_frd == (1.0, 0.0, 0.0, 0.0)  # renormalised
    assert state.time_s == 2.0 and state.specific_force_frd_m_s2 == (0.1, -0.2, -9.8)
    assert est.status.attitude_valid and est.status.pos_horiz_valid
    assert origin_of(sf) == GeoPoint(sf.truth.lat_deg, sf.truth.lon_deg, sf.truth.alt_amsl_m)


def test_est_source_is_decoded_once_and_defaults_to_the_ekf() -> None:
    params = make_param_store()
    assert estimator_source(params) is EstimatorSource.EKF
    assert isinstance(make_estimator(estimator_source(params), params), Eskf)
    params.set("EST_SOURCE", 0.0)
    assert isinstance(make_estimator(estimator_source(params)), TruthEstimator)
