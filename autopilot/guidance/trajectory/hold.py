"""Hold a position and yaw: the setpoint of HOLD/LOITER, and the end state of every other trajectory."""

from __future__ import annotations

import math
from collections.abc import Sequence

from autopilot.guidance.trajectory.base import TrajectoryError, check_finite, check_vec3, hold_point
from autopilot.model.types import TrajectoryPoint


class Hold:
    """Stay at ``pos_ned_m`` (m, NED) with ``yaw_rad``, every derivative zero, for ``duration_s`` (default: forever).

    ``sample`` returns the same point for every ``t_s``; ``duration_s`` only tells a sequencer when the hold is
    over (``math.inf``: never).
    """

    def __init__(self, pos_ned_m: Sequence[float], yaw_rad: float = 0.0, duration_s: float = math.inf) -> None:
        pos = check_vec3("pos_ned_m", pos_ned_m)
        yaw = check_finite("yaw_rad", yaw_rad)
        d = float(duration_s)
        if math.isnan(d) or d < 0.0:
            raise TrajectoryError("duration_s", duration_s, "must be >= 0 (math.inf for an open-ended hold)")
        self._point = hold_point(pos, yaw)
        self._duration_s = d

    @property
    def duration_s(self) -> float:
        return self._duration_s

    @property
    def point(self) -> TrajectoryPoint:
        return self._point

    def sample(self, t_s: float) -> TrajectoryPoint:
        return self._point
