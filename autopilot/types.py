"""Typed records passed between the stages of the flight stack (PX4's ``msg/``, as frozen dataclasses).

Frames and units are in the field names (see :mod:`autopilot.frames`): NED world, FRD body,
scalar-first quaternions rotating FRD into NED, SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.frames import QUAT_IDENTITY, Quat, Vec3

ZERO3: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True, slots=True)
class VehicleState:
    """The state estimate the controllers act on (in SITL: the simulator's ground truth)."""

    time_s: float
    pos_ned_m: Vec3
    vel_ned_m_s: Vec3
    q_ned_frd: Quat = QUAT_IDENTITY
    rate_frd_rad_s: Vec3 = ZERO3
    specific_force_frd_m_s2: Vec3 = ZERO3
    """What an accelerometer measures (acceleration minus gravity, in FRD); used by the wind estimator."""


@dataclass(frozen=True, slots=True)
class TrajectoryPoint:
    """A flat-output setpoint at one time: position and its derivatives in NED, and yaw."""

    pos_ned_m: Vec3
    vel_ned_m_s: Vec3 = ZERO3
    acc_ned_m_s2: Vec3 = ZERO3
    jerk_ned_m_s3: Vec3 = ZERO3
    snap_ned_m_s4: Vec3 = ZERO3
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    yaw_acc_rad_s2: float = 0.0


@dataclass(frozen=True, slots=True)
class Wrench:
    """Collective thrust (along -z FRD, i.e. up for a level vehicle, >= 0) and body torques."""

    thrust_n: float
    torque_frd_nm: Vec3


@dataclass(frozen=True, slots=True)
class Saturation:
    """What the mixer could not deliver, fed back to the controllers (PX4 ``setSaturationStatus``).

    Each flag says the achieved value of that channel differs from the demand; ``*_high``/``*_low``
    tell the direction for the collective thrust.
    """

    thrust_high: bool = False
    thrust_low: bool = False
    roll: bool = False
    pitch: bool = False
    yaw: bool = False

    @property
    def any(self) -> bool:
        return self.thrust_high or self.thrust_low or self.roll or self.pitch or self.yaw


NO_SATURATION = Saturation()


@dataclass(frozen=True, slots=True)
class MixerOutput:
    """Motor commands (0..1, in motor index order) and what they achieve."""

    commands: tuple[float, float, float, float]
    thrusts_n: tuple[float, float, float, float]
    achieved: Wrench
    saturation: Saturation
