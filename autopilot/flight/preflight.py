"""Pre-flight state: GPS freshness, the NED origin and home, and the arming checks (issue 8 stage).

Origin: the NED frame's origin is the first frame's position (the sim starts at home, on the ground). Home is
set at the first valid GPS while disarmed and again at arming (PX4). GPS counts as valid while a HIL_GPS with
fix_type >= 3 arrived within :data:`GPS_TIMEOUT_USEC` of simulated time. Arming checks: a state estimate,
landed, GPS valid, home set (the shell adds "sim link alive"); the answer is a
:class:`~autopilot.flight.modes.CommandReason` (NONE: would pass).

Inputs per frame (:meth:`Preflight.update`): the frame time and its GPS sample (SI). Pure: no I/O, time passed in.
"""

from __future__ import annotations

from autopilot.flight.modes import CommandReason
from autopilot.hil.sensor_adapter import GpsSample
from autopilot.model.frames import GeoPoint, Vec3, ned_from_geodetic

GPS_TIMEOUT_USEC = 1_000_000
"""GPS counts as valid while a HIL_GPS with fix_type >= 3 arrived within this much simulated time."""
GPS_FIX_3D = 3


class Preflight:
    """GPS freshness, origin, home and the arming checks (see the module docstring)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.origin: GeoPoint | None = None
        """The EKF origin: the first frame's position (NED frame of every ``pos_ned_m``)."""
        self.home: GeoPoint | None = None
        self.home_ned: Vec3 | None = None
        """Home in the NED frame around :attr:`origin`."""
        self.gps_fix_type = 0
        self.gps_satellites = 0
        self._t_us: int | None = None
        self._last_gps_us: int | None = None

    def update(self, t_us: int, gps: GpsSample | None) -> None:
        """A new frame at ``t_us`` with the GPS sample it carries (None: no new fix in it)."""
        self._t_us = t_us
        if gps is not None:
            if gps.fix_type >= GPS_FIX_3D:
                self._last_gps_us = t_us
            self.gps_fix_type = gps.fix_type
            self.gps_satellites = gps.satellites_visible

    @property
    def gps_ok(self) -> bool:
        return self._last_gps_us is not None and self._t_us is not None \
            and self._t_us - self._last_gps_us <= GPS_TIMEOUT_USEC

    def set_home(self, lat_deg: float, lon_deg: float, alt_amsl_m: float) -> None:
        assert self.origin is not None
        self.home = GeoPoint(lat_deg, lon_deg, alt_amsl_m)
        self.home_ned = ned_from_geodetic(self.origin, lat_deg, lon_deg, alt_amsl_m)

    def arming_check(self, have_state: bool, on_ground: bool) -> CommandReason:
        """Why arming would be refused now (NONE: it would pass)."""
        if not have_state:
            return CommandReason.NO_FRAME
        if not on_ground:
            return CommandReason.NOT_LANDED
        if not self.gps_ok:
            return CommandReason.NO_GPS
        if self.home is None:
            return CommandReason.NO_HOME
        return CommandReason.NONE


__all__ = ["GPS_FIX_3D", "GPS_TIMEOUT_USEC", "Preflight"]
