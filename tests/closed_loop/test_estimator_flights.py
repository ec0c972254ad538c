"""The error-state EKF on the plant's noisy sensors, scored against the plant's truth (sitl.experiments.estimation):
boot alignment, hover and mission accuracy, consistency, a 50 m GPS glitch, GPS outages. One seed per flight; the
figures over many seeds are printed by ``python -m sitl.experiments.estimation``."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.model.vehicle import Airframe
from sitl.experiments.estimation import (
    ARM_AT_S,
    HOVER_SCRIPT,
    MISSION_SCRIPT,
    EstimatorTrace,
    box_mission,
    fly_scored,
)
from sitl.physics.faults import GpsOff, GpsOffset
from sitl.physics.plant import PlantConfig

GLITCH_AT_S, GLITCH_S = 20.0, 4.0
SHORT_OUTAGE_AT_S, SHORT_OUTAGE_S = 32.0, 2.0
LOSS_AT_S, LOSS_S = 42.0, 20.0


@pytest.fixture(scope="module")
def hover(airframe: Airframe) -> EstimatorTrace:
    return fly_scored(airframe, PlantConfig(noise=True), seed=1, duration_s=50.0, script_text=HOVER_SCRIPT)


@pytest.fixture(scope="module")
def faulted(airframe: Airframe) -> EstimatorTrace:
    faults = (GpsOffset(GLITCH_AT_S, GLITCH_S, (50.0, 0.0)), GpsOff(SHORT_OUTAGE_AT_S, SHORT_OUTAGE_S),
              GpsOff(LOSS_AT_S, LOSS_S))
    return fly_scored(airframe, PlantConfig(noise=True, faults=faults), seed=2, duration_s=75.0,
                      script_text=HOVER_SCRIPT)


def first_time(trace: EstimatorTrace, mask: np.ndarray) -> float:
    assert mask.any()
    return float(trace.time_s[mask][0])


def test_boot_tilt_aligned_within_5_s_and_position_valid_within_12_s_of_the_first_fix(hover: EstimatorTrace) -> None:
    assert first_time(hover, hover.attitude_valid) <= 5.0
    first_fix_s = float(hover.gps_time_s[0])
    assert first_time(hover, hover.pos_horiz_valid) - first_fix_s <= 12.0
    # and it stays valid through the flight
    assert hover.pos_horiz_valid[hover.window(12.0, 50.0)].all()


def test_hover_accuracy(hover: EstimatorTrace) -> None:
    t0, t1 = ARM_AT_S + 8.0, 50.0
    assert hover.armed[hover.window(t0, t1)].all()
    assert math.degrees(hover.rms("tilt", t0, t1)) <= 1.5
    assert math.degrees(hover.rms("yaw", t0, t1)) <= 2.0
    assert hover.rms("horiz", t0, t1) <= 1.0
    assert hover.rms("horiz", t0, t1) < hover.rms("gps_horiz", t0, t1)
    assert hover.rms("vert", t0, t1) <= 0.5


def test_nominal_test_ratios_stay_low(hover: EstimatorTrace) -> None:
    ratios = hover.test_ratio_pos[hover.window(12.0, 50.0)]
    assert np.mean(ratios > 0.5) <= 0.05
    assert ratios.max() <= 1.0


def test_reported_sigma_is_not_wildly_off(hover: EstimatorTrace) -> None:
    # one seed's coverage is one realisation of a correlated GPS error; the 55-85 % figure is over many seeds
    assert 0.3 <= hover.coverage(ARM_AT_S + 8.0, 50.0) <= 0.97


def test_mission_at_5_m_s(airframe: Airframe) -> None:
    trace = fly_scored(airframe, PlantConfig(noise=True), seed=3, duration_s=60.0, script_text=MISSION_SCRIPT,
                       mission_text=box_mission(side_m=30.0))
    t0, t1 = ARM_AT_S + 2.0, 60.0
    assert np.max(np.linalg.norm(trace.true_vel_ned_m_s[:, :2], axis=1)) > 4.5
    assert trace.rms("horiz", t0, t1) <= 1.0
    assert trace.rms("vert", t0, t1) <= 0.7
    assert trace.rms("vel", t0, t1) <= 0.2
    assert math.degrees(trace.rms("tilt", t0, t1)) <= 1.5
    assert math.degrees(trace.rms("yaw", t0, t1)) <= 3.0


def test_a_50_m_glitch_held_4_s_moves_the_estimate_less_than_2_m_and_is_flagged(faulted: EstimatorTrace) -> None:
    t = faulted.time_s
    k = np.searchsorted(t, GLITCH_AT_S) - 1
    err = faulted.est_pos_ned_m[:, :2] - faulted.true_pos_ned_m[:, :2]
    during = faulted.window(GLITCH_AT_S, GLITCH_AT_S + GLITCH_S + 1.0)
    assert np.max(np.linalg.norm(err[during] - err[k], axis=1)) < 2.0
    assert first_time(faulted, faulted.gps_glitch & faulted.window(GLITCH_AT_S, 30.0)) - GLITCH_AT_S <= 1.0
    # GPS is fused again afterwards: the flag clears, ratios are nominal, the position stays valid
    after = faulted.window(GLITCH_AT_S + GLITCH_S + 1.0, SHORT_OUTAGE_AT_S)
    assert not faulted.gps_glitch[after].any()
    assert faulted.test_ratio_pos[after].max() < 0.5
    assert faulted.pos_horiz_valid[faulted.window(12.0, LOSS_AT_S)].all()


def test_a_2_s_outage_keeps_the_position_valid(faulted: EstimatorTrace) -> None:
    assert faulted.pos_horiz_valid[faulted.window(SHORT_OUTAGE_AT_S, SHORT_OUTAGE_AT_S + 4.0)].all()


def test_gps_lost_for_20_s(faulted: EstimatorTrace) -> None:
    invalid_at = first_time(faulted, ~faulted.pos_horiz_valid & faulted.window(LOSS_AT_S, LOSS_AT_S + LOSS_S))
    assert invalid_at - LOSS_AT_S == pytest.approx(5.0, abs=1.0)
    k = np.searchsorted(faulted.time_s, invalid_at)
    drift = np.linalg.norm(faulted.est_pos_ned_m[k, :2] - faulted.true_pos_ned_m[k, :2])
    assert drift <= 5.0
    # and valid again within 12 s of the GPS coming back
    back = LOSS_AT_S + LOSS_S
    assert first_time(faulted, faulted.pos_horiz_valid & faulted.window(back, 75.0)) - back <= 12.0
