"""GPS quality checks before first use (PX4 EKF2's ``EKF2_REQ_*``; ArduPilot EKF3's alignment checks).

A fix passes when it is a 3D fix, ``eph <= EKF2_REQ_EPH``, ``epv <= EKF2_REQ_EPV`` and it sees at least
``EKF2_REQ_NSATS`` satellites. GPS may be used once every fix has passed for ``EKF2_REQ_GPS_H`` seconds
without a failure (ECL ``_min_gps_health_time_us``, 10 s); a failure restarts the wait. HIL_GPS carries no
speed accuracy, so EKF2's ``EKF2_REQ_SACC`` check has nothing to read and is not made.

:attr:`GpsChecks.failure` names the first failing check with its value and limit, in ArduPilot's wording
("GPS horiz error 3.5 m (needs 3.0)"), for the arming gate's STATUSTEXT.

Pure.
"""

from __future__ import annotations

from autopilot.estimation.eskf_params import EskfConfig
from autopilot.hil.sensor_adapter import GpsSample

FIX_3D = 3


class GpsChecks:
    """Tracks whether the GPS is good enough to start fusing (see the module docstring)."""

    def __init__(self, config: EskfConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self._passing_since_usec: int | None = None
        self._last_usec: int | None = None
        self.failure: str | None = "GPS no data"
        """Why the last fix failed, or why GPS is not yet usable; None when usable."""
        self.passed = False
        """True once the checks have passed for the required time (stays True until reset)."""

    def check(self, gps: GpsSample) -> str | None:
        """The first failing check of one fix, or None."""
        c = self.config
        if gps.fix_type < FIX_3D:
            return f"GPS fix type {gps.fix_type} (needs 3D)"
        if not gps.eph_m <= c.req_eph_m:
            return f"GPS horiz error {gps.eph_m:.1f} m (needs {c.req_eph_m:.1f})"
        if not gps.epv_m <= c.req_epv_m:
            return f"GPS vert error {gps.epv_m:.1f} m (needs {c.req_epv_m:.1f})"
        if gps.satellites_visible < c.req_nsats:
            return f"GPS numsats {gps.satellites_visible} (needs {c.req_nsats})"
        return None

    def update(self, gps: GpsSample, now_usec: int) -> bool:
        """Feed one fix; True when GPS is (now) usable."""
        self._last_usec = now_usec
        fail = self.check(gps)
        if fail is not None:
            self._passing_since_usec = None
            self.failure = fail
            return self.passed
        if self._passing_since_usec is None:
            self._passing_since_usec = now_usec
        held_s = (now_usec - self._passing_since_usec) * 1e-6
        if held_s >= self.config.req_gps_health_s:
            self.passed = True
            self.failure = None
        elif not self.passed:
            self.failure = f"GPS checks held {held_s:.1f} s (needs {self.config.req_gps_health_s:.1f})"
        return self.passed
