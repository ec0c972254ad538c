"""Trajectory generators: time -> setpoint (position..snap in NED, yaw), pure code, sampled at the control rate.

What lives here (see :mod:`.base` for the conventions shared by all):

- :class:`Trajectory` (protocol): ``duration_s`` and ``sample(t_s) -> TrajectoryPoint``; t relative to the start;
  before 0 the start point, from ``duration_s`` on the final point held with zero derivatives.
- :class:`Helix` (paper VI), with optional smooth ramps so it can start and end at rest.
- :class:`CubicTrajectory` (paper VII): the rest-to-rest cubic between two points.
- :class:`PaperWaypointTrajectory` (paper VII): the generator through a set of points (stop at each point,
  or a smooth C2 spline variant).
- :class:`MinSnapTrajectory` (beyond the paper): C4 piecewise 7th-order polynomials through waypoints, time
  allocation from speed and acceleration limits, a banded linear solve; :func:`point_to_point`. With a deviation
  bound, the corner-aware layout of :mod:`.corners` keeps the path near the straight lines between waypoints
  (corner speeds, stops at sharp turns); :mod:`.snap` holds the banded solvers.
- :class:`Hold`, :class:`TrajectorySequence` (parts back to back) and :func:`plan_through` (guidance's entry
  point: from the vehicle's position through targets within limits).

Imports: numpy/scipy (construction only) and :mod:`autopilot.model.frames` / :mod:`autopilot.model.types`; nothing
impure.
"""

from autopilot.guidance.trajectory.base import (
    PolynomialTrajectory,
    Trajectory,
    TrajectoryError,
    YawSpec,
    travel_headings,
)
from autopilot.guidance.trajectory.cubic import CubicTrajectory, cubic_duration_s
from autopilot.guidance.trajectory.helix import Helix, YawMode
from autopilot.guidance.trajectory.hold import Hold
from autopilot.guidance.trajectory.minsnap import MinSnapTrajectory, point_to_point, solve_min_snap
from autopilot.guidance.trajectory.plan import PLAN_KINDS, PlanKind, plan_through
from autopilot.guidance.trajectory.sequence import TrajectorySequence
from autopilot.guidance.trajectory.waypoints import Continuity, PaperWaypointTrajectory

__all__ = [
    "PLAN_KINDS",
    "Continuity",
    "CubicTrajectory",
    "Helix",
    "Hold",
    "MinSnapTrajectory",
    "PaperWaypointTrajectory",
    "PlanKind",
    "PolynomialTrajectory",
    "Trajectory",
    "TrajectoryError",
    "TrajectorySequence",
    "YawMode",
    "YawSpec",
    "cubic_duration_s",
    "plan_through",
    "point_to_point",
    "solve_min_snap",
    "travel_headings",
]
