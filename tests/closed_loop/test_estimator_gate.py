"""The flight core on the EKF (EST_SOURCE = 1, the default): the arming gate says why it denies and allows arming
as soon as the estimator is healthy; a lost position (GPS gone for EKF2_NOAID_TOUT) lands the vehicle, said by
STATUSTEXT; the estimator's health reaches VehicleStatus (what the telemetry sends)."""

from __future__ import annotations

from dataclasses import replace

from test_core_flights import Flight

from autopilot.flight.modes import FlightMode, MavLandedState, MavResult
from autopilot.hil.records import SimFrame
from autopilot.model.vehicle import Airframe


def test_arming_is_denied_with_the_reason_until_the_ekf_is_ready_and_allowed_within_1_s_after(
        airframe: Airframe) -> None:
    f = Flight(airframe, noise=True)
    f.run(3.0)
    denied = f.core.arm()
    assert denied.result is MavResult.DENIED and denied.text == "Arming denied: EKF attitude not aligned"
    f.run(3.0)  # tilt aligned (within 5 s); the GPS checks have not held 10 s yet
    denied = f.core.arm()
    assert denied.result is MavResult.DENIED and denied.text.startswith("Arming denied: GPS checks held")
    assert not f.core.status().arming_ok and "GPS" in f.core.status().arming_reason
    # a poor fix (eph 5 m) keeps it denied, with the number in the text
    f.frame_filter = lambda fr: fr if fr.gps is None else replace(fr, gps=replace(fr.gps, eph=500))
    f.run(12.0)
    denied = f.core.arm()
    assert denied.result is MavResult.DENIED and "GPS horiz error 5.0 m (needs 3.0)" in denied.text
    # good fixes again: the checks must hold 10 s; arming is allowed within 1 s of every check clearing
    f.frame_filter = None
    cleared_at = None
    while f.t < 40.0:
        f.step()
        est = f.core._est.estimator  # the filter's own verdict, to time the gate against it
        if cleared_at is None and est.preflight_failure() is None:
            cleared_at = f.t
        if f.core.status().arming_ok:
            break
    assert cleared_at is not None and f.t - cleared_at <= 1.0
    assert f.core.arm().accepted
    st = f.core.status()
    assert st.ekf_in_use and st.estimator.gps_fused and st.estimator.pos_horiz_valid
    assert st.odometry_covariance is not None and len(st.odometry_covariance[0]) == 21


def test_gps_loss_in_flight_makes_the_position_invalid_and_lands(airframe: Airframe) -> None:
    f = Flight(airframe, noise=True)
    f.arm_when_ready()
    assert f.core.takeoff(4.0).accepted
    f.run_until(lambda s: s.mode is FlightMode.HOLD, 20.0)
    f.run(3.0)

    def no_gps(frame: SimFrame) -> SimFrame:
        return replace(frame, gps=None)

    f.frame_filter = no_gps
    lost_at = f.t
    f.run_until(lambda s: s.mode is FlightMode.LAND, 8.0)
    assert 4.0 <= f.t - lost_at <= 6.0
    assert any(t.startswith("Failsafe") and "Position lost" in t for t in f.texts()), f.texts()
    assert not f.core.status().estimator.pos_horiz_valid
    f.run_until(lambda s: s.landed_state is MavLandedState.ON_GROUND, 30.0)
    assert abs(f.plant.state.pos_ned_m[2]) < 0.05


def test_a_short_gps_outage_keeps_flying(airframe: Airframe) -> None:
    f = Flight(airframe, noise=True)
    f.arm_when_ready()
    assert f.core.takeoff(4.0).accepted
    f.run_until(lambda s: s.mode is FlightMode.HOLD, 20.0)
    f.frame_filter = lambda fr: replace(fr, gps=None)
    f.run(2.0)
    f.frame_filter = None
    f.run(3.0)
    assert f.core.status().mode is FlightMode.HOLD and f.core.status().estimator.pos_horiz_valid
    assert "Position estimate lost (no GPS aiding): landing" not in f.texts()
