"""The paper's trajectory generator through a set of points (section VII), and a smooth (C2) variant.

The paper only says its generator "develops trajectory passing through set of points" from the cubic
between two points; it leaves open whether the vehicle stops at each point. We implement:

- ``continuity="stop"`` (the paper's, as we read it): one rest-to-rest cubic (:mod:`.cubic`) per segment,
  chained, so the vehicle stops at every point; each segment gets the shortest duration within the speed and
  acceleration limits, T_i = max(1.5 L_i / v, sqrt(6 L_i / a)) (exact: both limits respected).
- ``continuity="smooth"``: a clamped cubic spline through the points (zero velocity at the first and last
  point; position, velocity and acceleration continuous at interior points; jerk steps there), with the
  segment times of the stop version in proportion, then the whole trajectory scaled in time so that the
  maximum speed and acceleration meet the limits (the binding one exactly).

Yaw: fixed, per point, or along the direction of travel (:data:`.base.YawSpec`); per point, it is
interpolated by the same kind of curve (cubic per segment, or a clamped spline) along the shortest turns.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

import numpy as np
from scipy.interpolate import CubicSpline

from autopilot.guidance.trajectory.base import (
    PolynomialTrajectory,
    TrajectoryError,
    YawSpec,
    check_points,
    check_positive,
    distance,
    poly_max_norms,
    resolve_yaws,
)
from autopilot.guidance.trajectory.cubic import cubic_coeffs, cubic_duration_s
from autopilot.model.frames import Vec3

Continuity = Literal["stop", "smooth"]


class PaperWaypointTrajectory(PolynomialTrajectory):
    """Through ``points`` (NED, m) within ``max_speed_m_s`` and ``max_acc_m_s2`` (see the module docstring).

    ``breaks_s`` gives the time at which each point is reached. Consecutive duplicate points raise
    :class:`.base.TrajectoryError` (``plan_through`` drops them instead).
    """

    def __init__(
        self,
        points: Sequence[Sequence[float]],
        max_speed_m_s: float,
        max_acc_m_s2: float,
        yaws: YawSpec = None,
        continuity: Continuity = "stop",
    ) -> None:
        pts = check_points("points", points)
        v = check_positive("max_speed_m_s", max_speed_m_s)
        a = check_positive("max_acc_m_s2", max_acc_m_s2)
        if continuity not in ("stop", "smooth"):
            raise TrajectoryError("continuity", continuity, "must be 'stop' or 'smooth'")
        per_point, fixed_yaw = resolve_yaws("yaws", yaws, pts)
        durations = [cubic_duration_s(distance(pts[i], pts[i + 1]), v, a) for i in range(len(pts) - 1)]
        if continuity == "stop":
            breaks = np.concatenate(([0.0], np.cumsum(durations)))
            coeffs = [[cubic_coeffs(pts[i][k], pts[i + 1][k], t) for k in range(3)] for i, t in enumerate(durations)]
            ycoeffs: np.ndarray | None = None
            if per_point is not None:
                ycoeffs = np.array([cubic_coeffs(per_point[i], per_point[i + 1], t) for i, t in enumerate(durations)])
            pc = np.asarray(coeffs)
        else:
            breaks = np.concatenate(([0.0], np.cumsum(durations)))
            pc, _ = _spline(breaks, pts, None)
            vmax, amax = poly_max_norms(breaks, _pad(pc))
            scale = max(vmax / v, math.sqrt(amax / a)) * (1.0 + 1e-9)
            breaks = breaks * scale
            pc, ycoeffs = _spline(breaks, pts, per_point)
        self.continuity: Continuity = continuity
        self.points: tuple[Vec3, ...] = tuple(pts)
        final_yaw = fixed_yaw if per_point is None else per_point[-1]
        super().__init__(breaks, pc, ycoeffs, yaw_rad=fixed_yaw, final_pos_ned_m=pts[-1], final_yaw_rad=final_yaw)


def _spline(
    breaks: np.ndarray, pts: Sequence[Vec3], yaws: Sequence[float] | None
) -> tuple[np.ndarray, np.ndarray | None]:
    """Clamped cubic splines (zero end velocity): position (N, 3, 4) and yaw (N, 4) coefficients, ascending."""
    sp = CubicSpline(breaks, np.asarray(pts), bc_type="clamped")
    pc = np.transpose(sp.c[::-1], (1, 2, 0))  # (4, N, 3) descending -> (N, 3, 4) ascending
    yc = None
    if yaws is not None:
        sy = CubicSpline(breaks, np.asarray(yaws), bc_type="clamped")
        yc = np.ascontiguousarray(sy.c[::-1].T)
    return np.ascontiguousarray(pc), yc


def _pad(pc: np.ndarray) -> np.ndarray:
    out = np.zeros((pc.shape[0], 3, 8))
    out[:, :, : pc.shape[2]] = pc
    return out
