"""Trajectories flown back to back (e.g. a climb to the start of a helix, then the helix, then a hold)."""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Sequence

from autopilot.guidance.trajectory.base import Trajectory, TrajectoryError, distance
from autopilot.model.types import TrajectoryPoint

JOIN_TOLERANCE_M = 1e-3
"""Default largest allowed gap (m) between the end of one part and the start of the next."""


class TrajectorySequence:
    """Parts flown one after another; part ``k`` starts when part ``k-1`` has reached its final point.

    Every part but the last needs a finite duration. Consecutive parts must join: the final position of a
    part and the start position of the next may differ by at most ``join_tolerance_m`` (None: not checked).
    Velocities are not checked (a part ending at rest followed by a part starting at rest joins smoothly).
    """

    def __init__(self, parts: Sequence[Trajectory], join_tolerance_m: float | None = JOIN_TOLERANCE_M) -> None:
        if len(parts) < 1:
            raise TrajectoryError("len(parts)", len(parts), "need at least 1 part")
        starts: list[float] = []
        t = 0.0
        for k, part in enumerate(parts):
            d = part.duration_s
            if k < len(parts) - 1 and not math.isfinite(d):
                raise TrajectoryError(f"parts[{k}].duration_s", d, "only the last part may be open-ended")
            if k > 0 and join_tolerance_m is not None:
                gap = distance(parts[k - 1].sample(parts[k - 1].duration_s).pos_ned_m, part.sample(0.0).pos_ned_m)
                if gap > join_tolerance_m:
                    raise TrajectoryError(
                        f"parts[{k}]", type(part).__name__, f"starts {gap:.6g} m from the end of part {k - 1}"
                    )
            starts.append(t)
            t += d
        self._parts = tuple(parts)
        self._starts = starts
        self._duration_s = t

    @property
    def duration_s(self) -> float:
        return self._duration_s

    @property
    def parts(self) -> tuple[Trajectory, ...]:
        return self._parts

    @property
    def part_starts_s(self) -> tuple[float, ...]:
        """Start time of each part (s, relative to the sequence's start)."""
        return tuple(self._starts)

    def sample(self, t_s: float) -> TrajectoryPoint:
        if t_s <= 0.0:
            return self._parts[0].sample(t_s)
        k = bisect_right(self._starts, t_s) - 1
        return self._parts[k].sample(t_s - self._starts[k])
