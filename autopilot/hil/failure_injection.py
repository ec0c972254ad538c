"""Failure injection (MAV_CMD_INJECT_FAILURE, as MAVSDK's Failure plugin sends it; PX4's SYS_FAILURE_EN).

Applied on the autopilot side, deterministically (no random numbers): to the SI :class:`SensorFrame` before the
estimator sees it, and to the motor outputs. Units (MAVLink FAILURE_UNIT) and types (FAILURE_TYPE):

- gps (4): off = no fixes; stuck = the last fix again; garbage = 10 km off at 100 m/s without a fix;
  wrong = 50 m north (a glitch);
- baro (3): off = no samples; stuck = the last sample; garbage = 1000 m off; wrong = 10 m off;
- mag (2): off = no samples; stuck = the last sample; garbage = a zero field; wrong = x and y reversed (180 deg);
- accel (1): off = zero specific force; stuck = the last sample; garbage = 100 m/s^2 on every axis;
  wrong = +0.5 m/s^2 on x;
- gyro (0): off = zero rates; stuck = the last sample; garbage = 10 rad/s on every axis; wrong = +0.05 rad/s on z;
- motor (101): off = output 0 (instance 1-4; 0 = all); ok = back.

``ok`` (0) clears the unit. Other units and types are refused (UNSUPPORTED). Pure.
"""

from __future__ import annotations

import math
from dataclasses import replace
from enum import IntEnum
from typing import Any

from autopilot.hil.sensor_adapter import SensorFrame
from autopilot.model.frames import EARTH_RADIUS_M
from autopilot.model.params import ParamSpec

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("SYS_FAILURE_EN", 0.0, 0.0, 1.0, "", "Enable failure injection (MAV_CMD_INJECT_FAILURE), as PX4"),
)


class FailureUnit(IntEnum):
    SENSOR_GYRO = 0
    SENSOR_ACCEL = 1
    SENSOR_MAG = 2
    SENSOR_BARO = 3
    SENSOR_GPS = 4
    SYSTEM_MOTOR = 101


class FailureType(IntEnum):
    OK = 0
    OFF = 1
    STUCK = 2
    GARBAGE = 3
    WRONG = 4


_SENSORS = (FailureUnit.SENSOR_GYRO, FailureUnit.SENSOR_ACCEL, FailureUnit.SENSOR_MAG, FailureUnit.SENSOR_BARO,
            FailureUnit.SENSOR_GPS)
GPS_WRONG_NORTH_M = 50.0


class FailureInjector:
    """The active failures and what they do (see the module docstring)."""

    def __init__(self) -> None:
        self.failures: dict[FailureUnit, FailureType] = {}
        self.motors_off: set[int] = set()
        self._last: dict[FailureUnit, Any] = {}

    @property
    def active(self) -> bool:
        return bool(self.failures) or bool(self.motors_off)

    def set(self, unit: int, failure_type: int, instance: int) -> str | None:
        """Apply one injection; the reason it is refused, or None."""
        try:
            u, t = FailureUnit(unit), FailureType(failure_type)
        except ValueError:
            return f"failure unit {unit} / type {failure_type} not supported"
        if u is FailureUnit.SYSTEM_MOTOR:
            if t not in (FailureType.OK, FailureType.OFF) or not 0 <= instance <= 4:
                return f"motor failure: type {t.name} / instance {instance} not supported (OK or OFF, 0-4)"
            motors = set(range(4)) if instance == 0 else {instance - 1}
            self.motors_off = self.motors_off - motors if t is FailureType.OK else self.motors_off | motors
            return None
        if t is FailureType.OK:
            self.failures.pop(u, None)
        else:
            self.failures[u] = t
        return None

    def motors(self, commands: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
        off = self.motors_off
        if not off:
            return commands
        c = tuple(0.0 if i in off else v for i, v in enumerate(commands))
        return (c[0], c[1], c[2], c[3])

    def apply(self, s: SensorFrame) -> SensorFrame:
        """The frame as the failed sensors deliver it."""
        for unit in _SENSORS:
            t = self.failures.get(unit)
            if t is not None:
                s = _FAIL[unit](self, s, t)
            self._remember(unit, s)
        return s

    def _remember(self, unit: FailureUnit, s: SensorFrame) -> None:
        value = {FailureUnit.SENSOR_GYRO: s.imu, FailureUnit.SENSOR_ACCEL: s.imu, FailureUnit.SENSOR_MAG: s.mag,
                 FailureUnit.SENSOR_BARO: s.baro, FailureUnit.SENSOR_GPS: s.gps}[unit]
        if value is not None:
            self._last[unit] = value

    def _gps(self, s: SensorFrame, t: FailureType) -> SensorFrame:
        g = s.gps
        if t is FailureType.OFF:
            return replace(s, gps=None)
        if t is FailureType.STUCK:
            last = self._last.get(FailureUnit.SENSOR_GPS)
            return s if g is None or last is None else replace(s, gps=replace(last, time_usec=g.time_usec))
        if g is None:
            return s
        if t is FailureType.GARBAGE:
            return replace(s, gps=replace(g, fix_type=1, lat_deg=g.lat_deg + 0.09, vel_ned_m_s=(100.0, 0.0, 0.0)))
        return replace(s, gps=replace(g, lat_deg=g.lat_deg + math.degrees(GPS_WRONG_NORTH_M / EARTH_RADIUS_M)))

    def _baro(self, s: SensorFrame, t: FailureType) -> SensorFrame:
        b = s.baro
        if t is FailureType.OFF:
            return replace(s, baro=None)
        if b is None:
            return s
        if t is FailureType.STUCK:
            last = self._last.get(FailureUnit.SENSOR_BARO)
            return s if last is None else replace(s, baro=replace(last, time_usec=b.time_usec))
        return replace(s, baro=replace(b, alt_amsl_m=b.alt_amsl_m + (1000.0 if t is FailureType.GARBAGE else 10.0)))

    def _mag(self, s: SensorFrame, t: FailureType) -> SensorFrame:
        m = s.mag
        if t is FailureType.OFF:
            return replace(s, mag=None)
        if m is None:
            return s
        if t is FailureType.STUCK:
            last = self._last.get(FailureUnit.SENSOR_MAG)
            return s if last is None else replace(s, mag=replace(last, time_usec=m.time_usec))
        x, y, z = m.field_frd_gauss
        field = (0.0, 0.0, 0.0) if t is FailureType.GARBAGE else (-x, -y, z)
        return replace(s, mag=replace(m, field_frd_gauss=field))

    def _imu(self, s: SensorFrame, t: FailureType, accel: bool) -> SensorFrame:
        imu = s.imu
        key = FailureUnit.SENSOR_ACCEL if accel else FailureUnit.SENSOR_GYRO
        last = self._last.get(key)
        value = imu.accel_frd_m_s2 if accel else imu.gyro_frd_rad_s
        if t is FailureType.OFF:
            value = (0.0, 0.0, 0.0)
        elif t is FailureType.STUCK and last is not None:
            value = last.accel_frd_m_s2 if accel else last.gyro_frd_rad_s
        elif t is FailureType.GARBAGE:
            value = (100.0, 100.0, 100.0) if accel else (10.0, 10.0, 10.0)
        elif t is FailureType.WRONG:
            value = (value[0] + 0.5, value[1], value[2]) if accel else (value[0], value[1], value[2] + 0.05)
        return replace(s, imu=replace(imu, accel_frd_m_s2=value) if accel else replace(imu, gyro_frd_rad_s=value))


_FAIL = {
    FailureUnit.SENSOR_GPS: FailureInjector._gps,
    FailureUnit.SENSOR_BARO: FailureInjector._baro,
    FailureUnit.SENSOR_MAG: FailureInjector._mag,
    FailureUnit.SENSOR_ACCEL: lambda self, s, t: self._imu(s, t, True),
    FailureUnit.SENSOR_GYRO: lambda self, s, t: self._imu(s, t, False),
}
