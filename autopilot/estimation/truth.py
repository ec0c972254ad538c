"""The state estimate from a simulator frame (issue 4: ground truth stands in for the estimator for now).

:func:`state_from_frame` reads ``HIL_STATE_QUATERNION`` (the simulator's ground truth) and the
accelerometer of ``HIL_SENSOR``, converting MAVLink wire units to SI once, here:

- position: latitude/longitude (degE7) and altitude (mm AMSL) -> NED metres around ``origin`` (the EKF
  origin: the first frame's position, see :class:`autopilot.flight.core.AutopilotCore`) with
  :func:`autopilot.model.frames.ned_from_geodetic`; the wire quantisation is 1e-7 deg (about 1.1 cm north,
  0.75 cm east at 47 deg) and 1 mm;
- velocity: cm/s NED -> m/s (quantised to 1 cm/s);
- attitude: the FRD-to-NED quaternion (w, x, y, z), renormalised (float32 on the wire);
- body rates: rad/s FRD (float32);
- specific force: HIL_SENSOR xacc, yacc, zacc in m/s^2 FRD (noisy when the sim's noise is on).

Rates and specific force are taken as the frame carries them (floats from the wire; a hand-built frame
with integer fields keeps them as integers, which compute the same).

Pure: no I/O, no clocks.
"""

from __future__ import annotations

import math

from autopilot.hil.records import HilStateQuaternion, SimFrame
from autopilot.model.frames import EARTH_RADIUS_M, GeoPoint
from autopilot.model.types import VehicleState

DEG_E7 = 1e-7
"""Degrees per degE7 unit."""
MM = 1e-3
CM_S = 1e-2


def geodetic_of(state: HilStateQuaternion) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_m AMSL) of a HIL_STATE_QUATERNION."""
    return (state.lat * DEG_E7, state.lon * DEG_E7, state.alt * MM)


def origin_of(frame: SimFrame) -> GeoPoint:
    """The geodetic position of a frame's ground truth, as an origin for :func:`state_from_frame`."""
    lat, lon, alt = geodetic_of(frame.state)
    return GeoPoint(lat, lon, alt)


def state_from_frame(frame: SimFrame, origin: GeoPoint) -> VehicleState:
    """The vehicle state (SI, NED around ``origin``) carried by one frame; time is the frame's time_usec."""
    s = frame.state
    imu = frame.sensor
    # ned_from_geodetic(origin, *geodetic_of(s)) and quat_normalize, inlined (the same arithmetic): this runs
    # on every frame.
    lat0 = origin.lat_deg
    north = math.radians(s.lat * DEG_E7 - lat0) * EARTH_RADIUS_M
    east = math.radians(s.lon * DEG_E7 - origin.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
    qw, qx, qy, qz = s.attitude_quaternion
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    if n == 0.0:
        raise ValueError("cannot normalize a zero quaternion")
    return VehicleState(
        imu.time_usec * 1e-6,
        (north, east, origin.alt_m - s.alt * MM),
        (s.vx * CM_S, s.vy * CM_S, s.vz * CM_S),
        (qw / n, qx / n, qy / n, qz / n),
        (s.rollspeed, s.pitchspeed, s.yawspeed),
        (imu.xacc, imu.yacc, imu.zacc),
    )
