"""The paper's cubic between two points (section VII): p(t) = a0 + a1 t + a2 t^2 + a3 t^3, at rest at both ends.

With p(0) = p0, p(T) = p1 and zero velocity at both ends (per axis, delta = p1 - p0):
    a0 = p0, a1 = 0, a2 = 3 delta / T^2, a3 = -2 delta / T^3.
The speed peaks at mid-time, 1.5 |delta| / T, and the acceleration norm at both ends, 6 |delta| / T^2, so the
shortest duration within a speed limit v and an acceleration limit a is T = max(1.5 L / v, sqrt(6 L / a)).

The paper does not say more; note what a cubic implies: the acceleration is not zero at the ends (it jumps
from 0 to 6 delta / T^2 when the segment starts, and back at its end) and the jerk is constant, so a vehicle
feels a step in the commanded acceleration at every start and stop. The min-snap generator avoids that.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from autopilot.guidance.trajectory.base import (
    PolynomialTrajectory,
    TrajectoryError,
    check_finite,
    check_positive,
    check_vec3,
    distance,
)
from autopilot.model.frames import Vec3, wrap_pi

CUBIC_PEAK_SPEED = 1.5
"""max |p'| = CUBIC_PEAK_SPEED * L / T for the rest-to-rest cubic."""
CUBIC_PEAK_ACC = 6.0
"""max |p''| = CUBIC_PEAK_ACC * L / T^2 for the rest-to-rest cubic (at both ends)."""


def cubic_duration_s(distance_m: float, max_speed_m_s: float, max_acc_m_s2: float) -> float:
    """Shortest rest-to-rest cubic duration over ``distance_m`` within both limits (paper VII)."""
    return max(CUBIC_PEAK_SPEED * distance_m / max_speed_m_s, math.sqrt(CUBIC_PEAK_ACC * distance_m / max_acc_m_s2))


def cubic_coeffs(p0: float, p1: float, duration_s: float) -> tuple[float, float, float, float]:
    """(a0, a1, a2, a3) of the rest-to-rest cubic from p0 to p1 in ``duration_s``."""
    d = p1 - p0
    return (p0, 0.0, 3.0 * d / duration_s**2, -2.0 * d / duration_s**3)


class CubicTrajectory(PolynomialTrajectory):
    """Rest-to-rest cubic from ``start_ned_m`` to ``end_ned_m`` (m, NED) in ``duration_s`` (paper VII).

    Yaw stays at ``yaw_rad``, or, when ``end_yaw_rad`` is given, turns along the shortest way by the same
    rest-to-rest cubic profile.
    """

    def __init__(
        self,
        start_ned_m: Sequence[float],
        end_ned_m: Sequence[float],
        duration_s: float,
        yaw_rad: float = 0.0,
        end_yaw_rad: float | None = None,
    ) -> None:
        p0 = check_vec3("start_ned_m", start_ned_m)
        p1 = check_vec3("end_ned_m", end_ned_m)
        t = check_positive("duration_s", duration_s)
        y0 = check_finite("yaw_rad", yaw_rad)
        coeffs = [[cubic_coeffs(p0[k], p1[k], t) for k in range(3)]]
        if end_yaw_rad is None:
            super().__init__((0.0, t), coeffs, None, yaw_rad=y0, final_pos_ned_m=p1, final_yaw_rad=y0)
        else:
            y1 = y0 + wrap_pi(check_finite("end_yaw_rad", end_yaw_rad) - y0)
            super().__init__((0.0, t), coeffs, [cubic_coeffs(y0, y1, t)], final_pos_ned_m=p1, final_yaw_rad=y1)
        self.start_ned_m: Vec3 = p0
        self.end_ned_m: Vec3 = p1

    @classmethod
    def from_limits(
        cls,
        start_ned_m: Sequence[float],
        end_ned_m: Sequence[float],
        max_speed_m_s: float,
        max_acc_m_s2: float,
        yaw_rad: float = 0.0,
        end_yaw_rad: float | None = None,
    ) -> CubicTrajectory:
        """The fastest cubic within ``max_speed_m_s`` and ``max_acc_m_s2`` (exact: the limits are reached)."""
        p0 = check_vec3("start_ned_m", start_ned_m)
        p1 = check_vec3("end_ned_m", end_ned_m)
        v = check_positive("max_speed_m_s", max_speed_m_s)
        a = check_positive("max_acc_m_s2", max_acc_m_s2)
        length = distance(p0, p1)
        if length <= 0.0:
            raise TrajectoryError("end_ned_m", end_ned_m, "equals start_ned_m: nothing to fly (use Hold)")
        return cls(p0, p1, cubic_duration_s(length, v, a), yaw_rad, end_yaw_rad)
