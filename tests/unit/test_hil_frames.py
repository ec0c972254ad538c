"""Plant state and readings (SI) to lockstep frames (MAVLink units): conversions, rounding, flags."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.hil import codec as hil_codec
from autopilot.hil.codec import decode, encode
from autopilot.hil.records import (
    FIELDS_ACCEL,
    FIELDS_BARO,
    FIELDS_GYRO,
    FIELDS_MAG,
    FIELDS_RESET,
    HilSensor,
    HilStateQuaternion,
)
from autopilot.model.frames import DEFAULT_HOME, GRAVITY_M_S2, GeoPoint, geodetic_from_ned, quat_from_euler
from autopilot.model.vehicle import Airframe
from sitl.hil_frames import FIELDS_UPDATED, UINT16_UNKNOWN, build_frame, sensor_values, state_values
from sitl.physics.plant import Plant, PlantConfig, PlantState, WindConfig
from sitl.physics.sensors import GpsReading, SensorReadings

HOME = GeoPoint(47.397742, 8.545594, 488.0)


def state(**kw: object) -> PlantState:
    base: dict[str, object] = dict(
        pos_ned_m=(0.0, 0.0, 0.0), vel_ned_m_s=(0.0, 0.0, 0.0), q_ned_frd=(1.0, 0.0, 0.0, 0.0),
        rate_frd_rad_s=(0.0, 0.0, 0.0), motor_speeds_rad_s=(0.0, 0.0, 0.0, 0.0), accel_ned_m_s2=(0.0, 0.0, 0.0),
        specific_force_frd_m_s2=(0.0, 0.0, -GRAVITY_M_S2), landed=True, wind_ned_m_s=(0.0, 0.0, 0.0))
    base.update(kw)
    return PlantState(**base)  # type: ignore[arg-type]


def readings(gps: GpsReading | None = None, t: int = 2000) -> SensorReadings:
    return SensorReadings(time_usec=t, accel_frd_m_s2=(0.1, -0.2, -9.8), gyro_frd_rad_s=(0.01, 0.02, -0.03),
                          mag_frd_gauss=(0.21, 0.015, 0.43), pressure_hpa=955.123, pressure_alt_m=488.2,
                          temperature_c=11.8, gps=gps)


def test_sensor_message_carries_the_readings_as_float32_and_px4_field_flags() -> None:
    f = build_frame(state(), readings(), HOME, reset=False)
    s = f.sensor
    assert s.time_usec == 2000 and f.time_usec == 2000 and f.state.time_usec == 2000
    assert s.fields_updated == FIELDS_ACCEL | FIELDS_GYRO | FIELDS_MAG | FIELDS_BARO == FIELDS_UPDATED
    assert s.fields_updated == 0b1101111111111
    assert not f.is_reset
    assert (s.xacc, s.yacc, s.zacc) == pytest.approx((0.1, -0.2, -9.8), rel=1e-7)
    assert s.xacc != 0.1  # float32, as on the wire
    assert (s.abs_pressure, s.pressure_alt, s.temperature, s.diff_pressure) == pytest.approx((955.123, 488.2, 11.8,
                                                                                              0.0), rel=1e-7)
    assert (s.xmag, s.ymag, s.zmag) == pytest.approx((0.21, 0.015, 0.43), rel=1e-7)
    assert s.id == 0


def test_reset_sets_bit_31_only_when_asked() -> None:
    f = build_frame(state(), readings(), HOME, reset=True)
    assert f.sensor.fields_updated == FIELDS_UPDATED | FIELDS_RESET
    assert f.is_reset


def test_ground_truth_units() -> None:
    s = state(pos_ned_m=(100.0, -50.0, -12.3456), vel_ned_m_s=(1.234, -0.005, -2.0), q_ned_frd=quat_from_euler(
        0.1, -0.2, 1.0), rate_frd_rad_s=(0.5, -0.25, 0.125), specific_force_frd_m_s2=(0.0, 0.0, -2 * GRAVITY_M_S2),
        wind_ned_m_s=(3.0, 4.0, 0.0), landed=False)
    f = build_frame(s, readings(), HOME, reset=False)
    m = f.state
    lat, lon, alt = geodetic_from_ned(HOME, s.pos_ned_m)
    assert m.lat == round(lat * 1e7) and m.lon == round(lon * 1e7)
    assert m.alt == round((488.0 + 12.3456) * 1000) == 500346
    assert (m.vx, m.vy, m.vz) == (123, 0, -200)  # -0.5 cm/s rounds half to even: 0
    assert m.attitude_quaternion == pytest.approx(s.q_ned_frd, rel=1e-7)
    assert (m.rollspeed, m.pitchspeed, m.yawspeed) == (0.5, -0.25, 0.125)
    assert (m.xacc, m.yacc, m.zacc) == (0, 0, -2000)  # mG
    air = math.sqrt((1.234 - 3.0) ** 2 + (-0.005 - 4.0) ** 2 + 4.0)
    assert m.true_airspeed == m.ind_airspeed == round(air * 100)


def test_at_rest_at_home() -> None:
    m = build_frame(state(), readings(), DEFAULT_HOME, reset=False).state
    assert (m.lat, m.lon, m.alt) == (473977420, 85455940, 488000)
    assert (m.xacc, m.yacc, m.zacc) == (0, 0, -1000)
    assert m.true_airspeed == 0


def test_integer_fields_clamp_to_their_range_and_nan_names_the_field() -> None:
    m = build_frame(state(vel_ned_m_s=(500.0, -500.0, 0.0), specific_force_frd_m_s2=(0.0, 0.0, -400.0)), readings(),
                    HOME, reset=False).state
    assert (m.vx, m.vy) == (32767, -32768) and m.zacc == -32768 and m.true_airspeed == 65534
    with pytest.raises(ValueError, match="^alt is NaN"):
        build_frame(state(pos_ned_m=(0.0, 0.0, math.nan)), readings(), HOME, reset=False)
    fix = GpsReading(time_usec=0, lat_deg=47.0, lon_deg=8.0, alt_m=0.0, vel_ned_m_s=(0.0, 0.0, math.nan))
    with pytest.raises(ValueError, match="^gps.vd is NaN"):
        build_frame(state(), readings(gps=fix), HOME, reset=False)


def test_gps_only_when_the_readings_carry_a_fix() -> None:
    assert build_frame(state(), readings(gps=None), HOME, reset=False).gps is None
    fix = GpsReading(time_usec=1900, lat_deg=47.3977421234, lon_deg=8.5455941234, alt_m=490.1234,
                     vel_ned_m_s=(3.0, 4.0, -0.5), fix_type=3, satellites=10, eph_m=0.3, epv_m=0.5)
    g = build_frame(state(), readings(gps=fix), HOME, reset=False).gps
    assert g is not None
    assert g.time_usec == 1900  # when the fix was measured
    assert (g.lat, g.lon, g.alt) == (473977421, 85455941, 490123)
    assert (g.eph, g.epv) == (30, 50)  # cm
    assert (g.vel, g.vn, g.ve, g.vd) == (500, 300, 400, -50)
    assert g.cog == round(math.degrees(math.atan2(4.0, 3.0)) * 100)
    assert (g.fix_type, g.satellites_visible, g.yaw) == (3, 10, 0)


def test_course_over_ground_wraps_to_0_35999_and_is_unknown_at_rest() -> None:
    def cog(vn: float, ve: float) -> int:
        fix = GpsReading(time_usec=0, lat_deg=47.0, lon_deg=8.0, alt_m=0.0, vel_ned_m_s=(vn, ve, 0.0))
        g = build_frame(state(), readings(gps=fix), HOME, reset=False).gps
        assert g is not None
        return g.cog

    assert cog(1.0, 0.0) == 0
    assert cog(0.0, 1.0) == 9000
    assert cog(-1.0, -1e-9) == 18000
    assert cog(0.0, -1.0) == 27000
    assert cog(1.0, -1e-6) == 0  # 359.99999.. deg rounds to 36000 cdeg -> 0
    assert cog(0.0, 0.0) == UINT16_UNKNOWN
    assert cog(0.001, 0.001) == UINT16_UNKNOWN  # ground speed rounds to 0 cm/s


def test_a_frame_survives_the_wire_exactly(airframe: Airframe) -> None:
    """Floats are float32 and integers rounded in the frame already: in-process == over UDP."""
    plant = Plant(airframe, PlantConfig(), np.random.default_rng(3))
    seen_gps = 0
    for k in range(600):
        r = plant.sensors()
        f = build_frame(plant.state, r, HOME, reset=k == 0)
        datagram = encode(f.sensor, 0, 1, 200) + encode(f.state, 1, 1, 200) + (
            encode(f.gps, 2, 1, 200) if f.gps is not None else b"")
        assert decode(datagram) == [f.sensor, f.state] + ([f.gps] if f.gps is not None else [])
        seen_gps += f.gps is not None
        plant.step((0.8, 0.8, 0.8, 0.8), True, 2000)
    assert not plant.state.landed
    assert seen_gps >= 5


def test_the_servers_value_path_gives_the_same_bytes_as_the_records(airframe: Airframe) -> None:
    """sitl.lockstep encodes sensor_values/state_values directly; build_frame's records must match byte for byte."""
    assert tuple(f.name for f in dataclasses.fields(HilSensor)) == hil_codec.HIL_SENSOR_WIRE_FIELDS
    assert tuple(f.name for f in dataclasses.fields(HilStateQuaternion)) == hil_codec.HIL_STATE_QUATERNION_WIRE_FIELDS
    plant = Plant(airframe, PlantConfig(wind=WindConfig(turbulence="dryden", turbulence_intensity_m_s=1.0)),
                  np.random.default_rng(4))
    for k in range(200):
        r = plant.sensors()
        f = build_frame(plant.state, r, HOME, reset=k == 3)
        assert hil_codec.encode_hil_sensor_values(sensor_values(r, k == 3), k % 256, 1, 200) == encode(
            f.sensor, k % 256, 1, 200)
        assert hil_codec.encode_hil_state_quaternion_values(state_values(plant.state, r.time_usec, HOME), 7, 1,
                                                            200) == encode(f.state, 7, 1, 200)
        plant.step((0.9, 0.7, 0.8, 0.75), True, 2000)


def test_state_integer_rounding_fast_path_agrees_with_the_clamping_path_at_every_limit() -> None:
    from sitl.hil_frames import _STATE_INT_FIELDS, _round_all, _to_int

    typical = [473977420.0, 85455940.0, 488000.0, 10.0, -10.0, 5.0, 30.0, 0.0, 0.0, -1000.0]
    for k, (name, (lo, hi)) in enumerate(_STATE_INT_FIELDS):
        for x in (lo - 0.6, lo - 0.4, lo + 0.5, hi - 0.5, hi + 0.4, hi + 0.6, hi + 1e9):
            raw = list(typical)
            raw[k] = x
            assert _round_all(tuple(raw)) == tuple(_to_int(v, lim, n) for v, (n, lim) in
                                                   zip(raw, _STATE_INT_FIELDS, strict=True)), (name, x)
            assert lo <= _round_all(tuple(raw))[k] <= hi
