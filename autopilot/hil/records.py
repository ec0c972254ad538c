"""The lockstep frames of the simulator link (PX4's Simulator MAVLink API), as typed records.

These are the MAVLink 2 messages HIL_SENSOR (107), HIL_STATE_QUATERNION (115), HIL_GPS (113) and
HIL_ACTUATOR_CONTROLS (93), with pymavlink's field names and MAVLink's wire units (degE7, mm, cm/s,
gauss, hPa). Conversion to SI happens in the code that builds or reads them, nowhere else.

The fast codec for these hot messages lives in :mod:`autopilot.hil.codec` and is tested
byte-identical to pymavlink. The records are frozen dataclasses with the faster ``__init__`` of
:func:`autopilot.model.types.fast_init` (they are built several times per frame).
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.model.types import fast_init

# HIL_SENSOR.fields_updated bits (PX4 SimulatorMavlink SensorSource)
FIELDS_ACCEL = 0b111
FIELDS_GYRO = 0b111000
FIELDS_MAG = 0b111000000
FIELDS_BARO = 0b1101000000000
FIELDS_DIFF_PRESS = 0b10000000000
FIELDS_RESET = 1 << 31
"""Set in the first frame after the simulator was reset (time starts again)."""

# HIL_ACTUATOR_CONTROLS (MAV_MODE_FLAG bits, common.xml)
MODE_FLAG_CUSTOM_MODE_ENABLED = 1
"""MAV_MODE_FLAG_CUSTOM_MODE_ENABLED: always set in ``HilActuatorControls.mode`` by the flight stack."""
MODE_FLAG_SAFETY_ARMED = 128
"""MAV_MODE_FLAG_SAFETY_ARMED in ``HilActuatorControls.mode``."""
FLAG_LOCKSTEP = 1
"""Bit 0 of ``HilActuatorControls.flags``: the autopilot runs in lockstep."""


@fast_init
@dataclass(frozen=True, slots=True)
class HilSensor:
    time_usec: int
    xacc: float
    yacc: float
    zacc: float
    """Specific force in FRD, m/s^2."""
    xgyro: float
    ygyro: float
    zgyro: float
    """Body rates in FRD, rad/s."""
    xmag: float
    ymag: float
    zmag: float
    """Magnetic field in FRD, gauss."""
    abs_pressure: float
    """hPa."""
    diff_pressure: float
    pressure_alt: float
    temperature: float
    fields_updated: int
    id: int = 0


@fast_init
@dataclass(frozen=True, slots=True)
class HilStateQuaternion:
    """Ground truth."""

    time_usec: int
    attitude_quaternion: tuple[float, float, float, float]
    """(w, x, y, z), FRD to NED."""
    rollspeed: float
    pitchspeed: float
    yawspeed: float
    lat: int
    lon: int
    """degE7."""
    alt: int
    """mm AMSL."""
    vx: int
    vy: int
    vz: int
    """cm/s NED."""
    ind_airspeed: int
    true_airspeed: int
    """cm/s."""
    xacc: int
    yacc: int
    zacc: int
    """mG, FRD (specific force)."""


@fast_init
@dataclass(frozen=True, slots=True)
class HilGps:
    time_usec: int
    fix_type: int
    lat: int
    lon: int
    """degE7."""
    alt: int
    """mm AMSL."""
    eph: int
    epv: int
    """cm (PX4 reads them as cm), 65535 = unknown."""
    vel: int
    """Ground speed, cm/s."""
    vn: int
    ve: int
    vd: int
    """cm/s NED."""
    cog: int
    """Course over ground, cdeg 0..35999, 65535 = unknown."""
    satellites_visible: int
    id: int = 0
    yaw: int = 0


@fast_init
@dataclass(frozen=True, slots=True)
class HilActuatorControls:
    time_usec: int
    """Echoes the time of the frame being answered."""
    controls: tuple[float, ...]
    """16 floats; [0..3] are the motor commands 0..1 in motor index order (see :mod:`autopilot.model.vehicle`)."""
    mode: int
    """MAV_MODE flags; bit 128 = armed."""
    flags: int
    """Bit 0 = lockstep."""

    @property
    def armed(self) -> bool:
        return bool(self.mode & MODE_FLAG_SAFETY_ARMED)


@fast_init
@dataclass(frozen=True, slots=True)
class SimFrame:
    """One lockstep frame from the simulator: what the autopilot receives per physics frame."""

    sensor: HilSensor
    state: HilStateQuaternion
    gps: HilGps | None = None
    """Present at the GPS rate only."""

    @property
    def time_usec(self) -> int:
        return self.sensor.time_usec

    @property
    def is_reset(self) -> bool:
        return bool(self.sensor.fields_updated & FIELDS_RESET)
