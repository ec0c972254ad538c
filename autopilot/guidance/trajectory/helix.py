"""The helix of the paper's simulations (section VI), in NED, with optional smooth speed ramps.

The paper flies "a helix in 3D" without giving it; we parametrise it as
    theta(t) = phase + omega * sigma(t)
    north(t) = c_n + r cos theta,   east(t) = c_e + r sin theta,   down(t) = c_d - climb * sigma(t)
where ``sigma`` is a time warp: sigma(t) = t without ramps, so the helix starts with its full speed
sqrt((r omega)^2 + climb^2), which a vehicle at rest cannot follow exactly. With ``ramp_in_s`` > 0 the rate
dsigma/dt rises from 0 to 1 over that time along the 7th-order smoothstep s(u) = 35u^4 - 84u^5 + 70u^6 - 20u^7
(u = t / ramp_in_s), whose first three derivatives vanish at both ends, so the helix starts at rest and
position through snap are continuous; ``ramp_out_s`` does the same in reverse at the end, so the final hold
joins smoothly. Both ramps scale the angular rate and the climb rate together (the path stays the same helix).

Conventions: ``omega`` > 0 turns clockwise seen from above (north towards east, like yaw); ``climb`` > 0
climbs (down decreases); ``center_ned_m`` is the helix axis at the start altitude; the start point is
``center + r (cos phase, sin phase, 0)``. Yaw is fixed (``yaw_mode="fixed"``, ``yaw_rad``) or follows the
horizontal tangent (``yaw_mode="tangent"``: theta + sign(omega) pi/2 + ``yaw_rad``, with its rate and
acceleration).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

from autopilot.guidance.trajectory.base import (
    TrajectoryError,
    check_finite,
    check_non_negative,
    check_positive,
    check_vec3,
    hold_point,
    wrap_yaw,
)
from autopilot.model.frames import Vec3
from autopilot.model.types import TrajectoryPoint

YawMode = Literal["fixed", "tangent"]


def _ramp(u: float) -> tuple[float, float, float, float, float]:
    """S(u) = int_0^u s, and s, s', s'', s''' of the 7th-order smoothstep at u in [0, 1]."""
    u2 = u * u
    u3 = u2 * u
    u4 = u2 * u2
    big_s = u4 * u * (7.0 + u * (-14.0 + u * (10.0 - 2.5 * u)))
    s = u4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)))
    s1 = u3 * (140.0 + u * (-420.0 + u * (420.0 - 140.0 * u)))
    s2 = u2 * (420.0 + u * (-1680.0 + u * (2100.0 - 840.0 * u)))
    s3 = u * (840.0 + u * (-5040.0 + u * (8400.0 - 4200.0 * u)))
    return big_s, s, s1, s2, s3


class Helix:
    """A helix about a vertical axis (see the module docstring). Units: m, s, rad; frame NED."""

    def __init__(
        self,
        center_ned_m: Sequence[float],
        radius_m: float,
        climb_rate_m_s: float,
        angular_rate_rad_s: float,
        duration_s: float,
        *,
        phase_rad: float = 0.0,
        ramp_in_s: float = 0.0,
        ramp_out_s: float = 0.0,
        yaw_mode: YawMode = "fixed",
        yaw_rad: float = 0.0,
    ) -> None:
        self.center_ned_m: Vec3 = check_vec3("center_ned_m", center_ned_m)
        self.radius_m = check_positive("radius_m", radius_m)
        self.climb_rate_m_s = check_finite("climb_rate_m_s", climb_rate_m_s)
        self.angular_rate_rad_s = check_finite("angular_rate_rad_s", angular_rate_rad_s)
        if self.angular_rate_rad_s == 0.0:
            raise TrajectoryError("angular_rate_rad_s", angular_rate_rad_s, "must be non-zero")
        self._duration_s = check_positive("duration_s", duration_s)
        self.phase_rad = check_finite("phase_rad", phase_rad)
        self.ramp_in_s = check_non_negative("ramp_in_s", ramp_in_s)
        self.ramp_out_s = check_non_negative("ramp_out_s", ramp_out_s)
        if self.ramp_in_s + self.ramp_out_s > self._duration_s:
            raise TrajectoryError(
                "ramp_in_s + ramp_out_s", self.ramp_in_s + self.ramp_out_s, f"exceeds duration_s {duration_s}"
            )
        if yaw_mode not in ("fixed", "tangent"):
            raise TrajectoryError("yaw_mode", yaw_mode, "must be 'fixed' or 'tangent'")
        self.yaw_mode: YawMode = yaw_mode
        self.yaw_rad = check_finite("yaw_rad", yaw_rad)
        self._tangent = yaw_mode == "tangent"
        quarter_turn = math.copysign(0.5 * math.pi, self.angular_rate_rad_s)
        self._yaw_offset = self.yaw_rad + (quarter_turn if self._tangent else 0.0)
        self._sigma_end = self._duration_s - 0.5 * (self.ramp_in_s + self.ramp_out_s)
        self._start_point = self._evaluate(0.0)
        end = self._evaluate(self._duration_s)
        self._final_point = hold_point(end.pos_ned_m, end.yaw_rad)

    @property
    def duration_s(self) -> float:
        return self._duration_s

    @property
    def cruise_speed_m_s(self) -> float:
        """Speed between the ramps: sqrt((r omega)^2 + climb^2)."""
        return math.hypot(self.radius_m * self.angular_rate_rad_s, self.climb_rate_m_s)

    @property
    def start_pos_ned_m(self) -> Vec3:
        return self._start_point.pos_ned_m

    @property
    def end_pos_ned_m(self) -> Vec3:
        return self._final_point.pos_ned_m

    def _warp(self, t: float) -> tuple[float, float, float, float, float]:
        """sigma and its first four time derivatives."""
        t_in = self.ramp_in_s
        t_out = self.ramp_out_s
        if t < t_in:
            big_s, s, s1, s2, s3 = _ramp(t / t_in)
            return t_in * big_s, s, s1 / t_in, s2 / (t_in * t_in), s3 / (t_in * t_in * t_in)
        t_left = self._duration_s - t
        if t_left < t_out:
            big_s, s, s1, s2, s3 = _ramp(t_left / t_out)
            return self._sigma_end - t_out * big_s, s, -s1 / t_out, s2 / (t_out * t_out), -s3 / (t_out * t_out * t_out)
        return t - 0.5 * t_in, 1.0, 0.0, 0.0, 0.0

    def _evaluate(self, t: float) -> TrajectoryPoint:
        sg, sg1, sg2, sg3, sg4 = self._warp(t)
        w = self.angular_rate_rad_s
        r = self.radius_m
        c = self.climb_rate_m_s
        th = self.phase_rad + w * sg
        th1 = w * sg1
        th2 = w * sg2
        th3 = w * sg3
        th4 = w * sg4
        # derivatives of r e^{i theta}: (i th1), (i th2 - th1^2), (i th3 - 3 th1 th2 - i th1^3),
        # (i th4 - 4 th1 th3 - 3 th2^2 - 6 i th1^2 th2 + th1^4), each times r e^{i theta}
        e = complex(r * math.cos(th), r * math.sin(th))
        th1_2 = th1 * th1
        d1 = e * complex(0.0, th1)
        d2 = e * complex(-th1_2, th2)
        d3 = e * complex(-3.0 * th1 * th2, th3 - th1_2 * th1)
        d4 = e * complex(th1_2 * th1_2 - 4.0 * th1 * th3 - 3.0 * th2 * th2, th4 - 6.0 * th1_2 * th2)
        cn, ce, cd = self.center_ned_m
        if self._tangent:
            yaw, yaw1, yaw2 = wrap_yaw(th + self._yaw_offset), th1, th2
        else:
            yaw, yaw1, yaw2 = wrap_yaw(self._yaw_offset), 0.0, 0.0
        return TrajectoryPoint(
            (cn + e.real, ce + e.imag, cd - c * sg),
            (d1.real, d1.imag, -c * sg1),
            (d2.real, d2.imag, -c * sg2),
            (d3.real, d3.imag, -c * sg3),
            (d4.real, d4.imag, -c * sg4),
            yaw,
            yaw1,
            yaw2,
        )

    def sample(self, t_s: float) -> TrajectoryPoint:
        if t_s >= self._duration_s:
            return self._final_point
        if t_s <= 0.0:
            return self._start_point
        return self._evaluate(t_s)
