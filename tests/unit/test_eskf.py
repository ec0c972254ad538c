"""The error-state EKF on synthetic sensor streams (autopilot.estimation.eskf): alignment, GPS checks, gating,
the delayed-GPS buffer, reset, parameters, covariance health."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from autopilot.estimation.eskf import Eskf
from autopilot.estimation.eskf_params import PARAMS, EskfConfig
from autopilot.estimation.eskf_state import euler_of
from autopilot.estimation.eskf_status import ESTIMATOR_GPS_GLITCH
from autopilot.hil.sensor_adapter import BaroSample, GpsSample, ImuSample, MagSample, SensorFrame, TruthState
from autopilot.model.frames import (
    DEFAULT_HOME,
    GRAVITY_M_S2,
    Quat,
    Vec3,
    geodetic_from_ned,
    quat_from_euler,
    rotate_ned_to_frd,
)
from autopilot.model.params import ParamStore

MAG_NED = (0.21, 0.015, 0.43)
DECL = math.atan2(MAG_NED[1], MAG_NED[0])
FRAME_US = 2000
GPS_EVERY = 100  # frames: 5 Hz


def frame(t_us: int, q: Quat, pos: Vec3 = (0.0, 0.0, 0.0), vel: Vec3 = (0.0, 0.0, 0.0), *, gps: bool = False,
          gps_pos: Vec3 | None = None, eph: float = 0.9, sats: int = 10, reset: bool = False,
          accel_ned: Vec3 = (0.0, 0.0, 0.0)) -> SensorFrame:
    """Exact sensors of a vehicle at ``pos``/``vel`` with attitude ``q`` (no rotation)."""
    f = rotate_ned_to_frd(q, (accel_ned[0], accel_ned[1], accel_ned[2] - GRAVITY_M_S2))
    g = None
    if gps:
        lat, lon, alt = geodetic_from_ned(DEFAULT_HOME, gps_pos if gps_pos is not None else pos)
        g = GpsSample(t_us, 3, lat, lon, alt, vel, eph, 1.3, sats)
    truth = TruthState(t_us, 0.0, 0.0, 0.0, vel, q, (0.0, 0.0, 0.0))
    return SensorFrame(t_us, reset, ImuSample(t_us, f, (0.0, 0.0, 0.0)),
                       BaroSample(t_us, 101325.0, DEFAULT_HOME.alt_m - pos[2], 15.0),
                       MagSample(t_us, rotate_ned_to_frd(q, MAG_NED)), g, truth)


def config(**kw: float) -> EskfConfig:
    return replace(EskfConfig(mag_declination_rad=DECL), **kw)


def run_static(eskf: Eskf, q: Quat, seconds: float, start_us: int = 0, **kw: object) -> int:
    t = start_us
    for _ in range(round(seconds * 1e6 / FRAME_US)):
        eskf.update(frame(t, q, gps=t % (GPS_EVERY * FRAME_US) == 0, **kw), DEFAULT_HOME)  # type: ignore[arg-type]
        t += FRAME_US
    return t


def test_alignment_takes_tilt_from_the_accelerometer_and_heading_from_the_magnetometer() -> None:
    q = quat_from_euler(0.1, -0.05, 1.2)
    eskf = Eskf(config())
    assert not eskf.aligned and not eskf.status.attitude_valid
    run_static(eskf, q, 1.0)
    assert eskf.aligned
    roll, pitch, yaw = euler_of(eskf.state.q_ned_frd)
    assert (roll, pitch, yaw) == pytest.approx((0.1, -0.05, 1.2), abs=1e-6)


def test_tilt_becomes_valid_within_5_s_and_gps_is_used_only_after_the_checks_held_10_s() -> None:
    eskf = Eskf(config())
    q = quat_from_euler(0.0, 0.0, 0.3)
    t = run_static(eskf, q, 5.0)
    assert eskf.status.attitude_valid
    assert not eskf.status.gps_fused and eskf.aiding.gps_checks.failure is not None
    t = run_static(eskf, q, 5.0, start_us=t)
    assert not eskf.status.pos_horiz_valid  # fixes from 0.4 s (after alignment) to 9.8 s: checks held 9.4 s
    run_static(eskf, q, 1.0, start_us=t)
    assert eskf.status.pos_horiz_valid and eskf.status.gps_fused


def test_a_poor_fix_keeps_gps_out_and_says_why() -> None:
    eskf = Eskf(config())
    run_static(eskf, (1.0, 0.0, 0.0, 0.0), 12.0, eph=5.0)
    assert not eskf.status.gps_fused
    assert eskf.aiding.gps_checks.failure == "GPS horiz error 5.0 m (needs 3.0)"
    few = Eskf(config())
    run_static(few, (1.0, 0.0, 0.0, 0.0), 12.0, sats=4)
    assert few.aiding.gps_checks.failure == "GPS numsats 4 (needs 6)"


def test_an_outlier_fix_is_rejected_and_flagged() -> None:
    eskf = Eskf(config())
    q = (1.0, 0.0, 0.0, 0.0)
    t = run_static(eskf, q, 20.0)
    before = eskf.state.pos_ned_m
    eskf.update(frame(t, q, gps=True, gps_pos=(100.0, 0.0, 0.0)), DEFAULT_HOME)
    st = eskf.status
    assert st.test_ratio_pos > 1.0 and st.flags & ESTIMATOR_GPS_GLITCH
    assert math.dist(eskf.state.pos_ned_m, before) < 0.01
    run_static(eskf, q, 1.0, start_us=t + FRAME_US)
    assert not eskf.status.flags & ESTIMATOR_GPS_GLITCH


@pytest.mark.parametrize("delay_ms,lag_expected", [(120.0, False), (0.0, True)])
def test_gps_delay_compensation(delay_ms: float, lag_expected: bool) -> None:
    # GIVEN a vehicle level, flying north at 3 m/s, GPS measured 120 ms before it arrives
    eskf = Eskf(config(gps_delay_usec=round(delay_ms * 1000), req_gps_health_s=0.5))
    q = (1.0, 0.0, 0.0, 0.0)
    v = 3.0
    latency_us = 120_000
    errs = []
    for k in range(round(30e6 / FRAME_US)):
        t = k * FRAME_US
        north = v * t * 1e-6
        fix_pos = (v * max(0, t - latency_us) * 1e-6, 0.0, 0.0)
        eskf.update(frame(t, q, (north, 0.0, 0.0), (v, 0.0, 0.0), gps=k % GPS_EVERY == 0, gps_pos=fix_pos),
                    DEFAULT_HOME)
        if t > 20e6:
            errs.append(eskf.state.pos_ned_m[0] - north)
    bias = float(np.mean(errs))
    # THEN with the delay compensated there is no lag; without it, the estimate lags by part of v * latency
    if lag_expected:
        assert bias < -0.1 * v * latency_us * 1e-6
    else:
        assert abs(bias) < 0.02


def test_a_reset_restarts_from_alignment() -> None:
    eskf = Eskf(config())
    q = quat_from_euler(0.0, 0.0, 0.5)
    run_static(eskf, q, 12.0)
    assert eskf.status.gps_fused
    eskf.update(frame(0, q, reset=True), DEFAULT_HOME)
    assert not eskf.aligned and not eskf.status.gps_fused
    # time going backwards restarts it as well
    run_static(eskf, q, 1.0, start_us=2000)
    assert eskf.aligned
    eskf.update(frame(0, q), DEFAULT_HOME)
    assert not eskf.aligned


def test_covariance_stays_symmetric_positive_definite() -> None:
    eskf = Eskf(config())
    run_static(eskf, quat_from_euler(0.2, 0.1, -2.0), 30.0)
    p = eskf.aiding.p
    assert np.allclose(p, p.T, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(p) > 0.0)


def test_params_are_declared_ekf2_style_and_match_the_config_defaults() -> None:
    names = [p.name for p in PARAMS]
    assert all(n.startswith("EKF2_") and len(n) <= 16 for n in names)
    assert all(p.unit is not None and p.min <= p.default <= p.max for p in PARAMS)
    assert EskfConfig.from_params(ParamStore(PARAMS)) == EskfConfig()
