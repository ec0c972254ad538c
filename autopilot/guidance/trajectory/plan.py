"""One entry point for guidance: plan from where the vehicle is, through points, within limits."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

from autopilot.guidance.trajectory.base import (
    DUPLICATE_TOLERANCE_M,
    Trajectory,
    TrajectoryError,
    YawSpec,
    check_positive,
    check_vec3,
    distance,
    resolve_yaws,
)
from autopilot.guidance.trajectory.corners import DEFAULT_STOP_TURN_RAD
from autopilot.guidance.trajectory.hold import Hold
from autopilot.guidance.trajectory.minsnap import MinSnapTrajectory
from autopilot.guidance.trajectory.waypoints import PaperWaypointTrajectory
from autopilot.model.types import ZERO3

PlanKind = Literal["minsnap", "paper", "paper_smooth"]
PLAN_KINDS: tuple[str, ...] = ("minsnap", "paper", "paper_smooth")


def plan_through(
    points: Sequence[Sequence[float]],
    max_speed_m_s: float,
    max_acc_m_s2: float,
    kind: PlanKind = "minsnap",
    yaws: YawSpec = None,
    start_vel_ned_m_s: Sequence[float] = ZERO3,
    max_deviation_m: float | None = None,
    stop_turn_rad: float = DEFAULT_STOP_TURN_RAD,
) -> Trajectory:
    """A trajectory through ``points`` (NED, m; typically the vehicle's position first), at rest at the end.

    ``kind``: ``"minsnap"`` (:class:`.minsnap.MinSnapTrajectory`, C4, the default), ``"paper"`` (the paper's
    stop-at-each-point cubics) or ``"paper_smooth"`` (the C2 cubic spline variant). Unlike the classes, consecutive
    duplicate points are dropped here (with their per-point yaw: the first of each run is kept); if a single
    distinct point remains, the result is a :class:`.hold.Hold` there, with the last given yaw, and duration 0.
    ``start_vel_ned_m_s`` (the vehicle's velocity) is honoured by ``"minsnap"`` only; the paper's kinds start at
    rest and reject a non-zero start velocity. ``max_deviation_m`` and ``stop_turn_rad``: the corner-aware
    minimum snap (:meth:`.minsnap.MinSnapTrajectory.through`, :mod:`.corners`), for ``"minsnap"``; the paper's
    ``"paper"`` flies straight lines anyway (it stops at every point), and ``"paper_smooth"`` ignores them.
    """
    if kind not in PLAN_KINDS:
        raise TrajectoryError("kind", kind, f"must be one of {PLAN_KINDS}")
    v = check_positive("max_speed_m_s", max_speed_m_s)
    a = check_positive("max_acc_m_s2", max_acc_m_s2)
    v0 = check_vec3("start_vel_ned_m_s", start_vel_ned_m_s)
    if len(points) < 1:
        raise TrajectoryError("len(points)", len(points), "need at least 1 point")
    pts = [check_vec3(f"points[{i}]", p) for i, p in enumerate(points)]
    per_point, fixed_yaw = resolve_yaws("yaws", yaws, pts) if len(pts) > 1 or yaws is None else (None, 0.0)
    if len(pts) == 1 and yaws is not None:
        per_point, fixed_yaw = _single_yaw(yaws)
    keep = [0] + [i for i in range(1, len(pts)) if distance(pts[i - 1], pts[i]) >= DUPLICATE_TOLERANCE_M]
    kept = [pts[i] for i in keep]
    kept_yaws: YawSpec = fixed_yaw if per_point is None else [per_point[i] for i in keep]
    if len(kept) == 1:
        last_yaw = fixed_yaw if per_point is None else per_point[-1]
        return Hold(kept[0], last_yaw, duration_s=0.0)
    if kind == "minsnap":
        return MinSnapTrajectory.through(kept, v, a, yaws=kept_yaws, start_vel_ned_m_s=v0,
                                         max_deviation_m=max_deviation_m, stop_turn_rad=stop_turn_rad)
    if v0 != ZERO3:
        raise TrajectoryError("start_vel_ned_m_s", start_vel_ned_m_s, f"kind {kind!r} starts at rest; use 'minsnap'")
    return PaperWaypointTrajectory(kept, v, a, yaws=kept_yaws, continuity="stop" if kind == "paper" else "smooth")


def _single_yaw(yaws: YawSpec) -> tuple[list[float] | None, float]:
    if isinstance(yaws, str):
        return None, 0.0
    if isinstance(yaws, (int, float)):
        if not math.isfinite(yaws):
            raise TrajectoryError("yaws", yaws, "must be finite")
        return None, float(yaws)
    assert yaws is not None
    if len(yaws) != 1 or not math.isfinite(yaws[0]):
        raise TrajectoryError("yaws", yaws, "need one finite yaw per point (1)")
    return [float(yaws[0])], 0.0
