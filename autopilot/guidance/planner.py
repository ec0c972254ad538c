"""Guidance: what the vehicle should fly, turned into trajectories within the speed and acceleration limits.

The mission sequencer (:mod:`autopilot.mission.sequencer`) and the flight modes say *what* to fly (a leg of
waypoints, a climb, a landing, a return, a hold, offboard setpoints); :class:`Guidance` plans it from the
vehicle's current position and velocity and gives the setpoint (:class:`~autopilot.model.types.TrajectoryPoint`)
for any time. Pure: times are passed in (seconds of simulated time).

Plans (each a sequence of parts flown back to back, :class:`~autopilot.guidance.trajectory.TrajectorySequence`
semantics, each part tagged with a :class:`Phase` that the core's landed-state detection reads):

- **leg** (mission waypoints, reposition): one trajectory from the vehicle through all the points of the leg,
  at rest at the last (:func:`autopilot.guidance.trajectory.plan_through`; ``MIS_TRAJ_TYPE`` 0 = minimum snap, 1 = the
  paper's generator stopping at each point, 2 = its smooth C2 variant). Minimum-snap plans keep within
  ``MIS_PATH_DEV`` of the straight lines between their points (corner speeds from the turn angle and the
  acceleration limit, turns of ``MIS_STOP_TURN`` or more flown stop-and-go:
  :mod:`autopilot.guidance.trajectory.corners`);
  ``MIS_PATH_DEV`` 0 gives the plain minimum snap, which swings metres wide at sharp corners. The paper's kinds
  start at rest, so from a moving vehicle they are preceded by a smooth brake; so is a minimum-snap leg when the
  vehicle is faster than the leg's speed limit (after a speed reduction) or no time scaling fits its start velocity.
- **climb** (takeoff, the climb before a mission started on the ground): a vertical minimum-snap move here.
- **land**: fly to the landing point at the current altitude (if given), then descend: at
  ``MPC_Z_VEL_MAX_DN`` down to ``MPC_LAND_ALT2`` above home, then at ``MPC_LAND_SPEED``, open-ended (the
  core detects the touchdown); speed changes are smooth (:class:`DescentTrajectory`).
- **rtl**: climb (here) to ``RTL_RETURN_ALT`` above home if lower, fly home at that altitude, land; when
  already within the acceptance radius of home, land straight away.
- **hold**: brake smoothly from the current velocity (:class:`BrakeTrajectory`), then hold that point.
- **offboard**: follow position and/or velocity targets through a rate-limited reference
  (:class:`OffboardFollower`), within the same limits.

Limits: ``MPC_XY_CRUISE`` is the horizontal speed of mission legs and repositions (DO_CHANGE_SPEED and
MAV_CMD_DO_CHANGE_SPEED change it at run time, up to ``MPC_XY_VEL_MAX``); ``MPC_Z_VEL_MAX_UP``/``_DN`` the
vertical speeds; ``MPC_ACC_HOR``, ``MPC_ACC_UP_MAX``, ``MPC_ACC_DOWN_MAX`` the accelerations. The trajectory
generators take one speed and one acceleration limit (norms), so a segment's limit is the largest that keeps
both its horizontal and vertical components within theirs (:func:`line_limit`), and a leg takes the smallest
over its segments. Yaw: each waypoint's yaw if it has one, else the heading is kept; the yaw turns with the
same time profile as the path (its rate is not limited separately).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

from autopilot.guidance.trajectory import Hold, Trajectory, TrajectoryError, plan_through
from autopilot.guidance.trajectory.plan import PlanKind
from autopilot.model.frames import Vec3, euler_from_quat, wrap_pi
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import ZERO3, SpeedKind, TrajectoryPoint, VehicleState

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("MPC_XY_CRUISE", 2.0, 0.1, 20.0, "m/s", "Horizontal speed of mission legs and repositions"),
    ParamSpec("MPC_XY_VEL_MAX", 5.0, 0.1, 20.0, "m/s", "Largest horizontal speed (DO_CHANGE_SPEED, offboard)"),
    ParamSpec("MPC_Z_VEL_MAX_UP", 1.5, 0.1, 10.0, "m/s", "Largest climb speed"),
    ParamSpec("MPC_Z_VEL_MAX_DN", 1.0, 0.1, 10.0, "m/s", "Largest descent speed"),
    ParamSpec("MPC_ACC_HOR", 2.0, 0.1, 15.0, "m/s^2", "Largest horizontal acceleration of planned trajectories"),
    ParamSpec("MPC_ACC_UP_MAX", 2.0, 0.1, 15.0, "m/s^2", "Largest upward acceleration of planned trajectories"),
    ParamSpec("MPC_ACC_DOWN_MAX", 1.5, 0.1, 15.0, "m/s^2", "Largest downward acceleration of planned trajectories"),
    ParamSpec("MPC_LAND_SPEED", 0.5, 0.1, 3.0, "m/s", "Descent speed for the last MPC_LAND_ALT2 of a landing"),
    ParamSpec("MPC_LAND_ALT2", 2.0, 0.0, 100.0, "m", "Height above home below which a landing descends slowly"),
    ParamSpec("MIS_TRAJ_TYPE", 0.0, 0.0, 2.0, "",
              "Mission trajectory generator: 0 minimum snap, 1 paper (stop at points), 2 paper smooth (C2)"),
    ParamSpec("MIS_PATH_DEV", 0.5, 0.0, 100.0, "m",
              "Largest planned distance from the straight lines between waypoints (min snap); 0: no bound"),
    ParamSpec("MIS_STOP_TURN", 150.0, 10.0, 180.0, "deg",
              "Turns at least this sharp stop at the waypoint (min snap with MIS_PATH_DEV > 0)"),
    ParamSpec("RTL_RETURN_ALT", 5.0, 0.0, 500.0, "m", "Return altitude above home for RTL"),
    ParamSpec("MPC_YAWRAUTO_MAX", 60.0, 5.0, 360.0, "deg/s", "Largest yaw rate of offboard yaw targets"),
)

TRAJ_KINDS: tuple[PlanKind, ...] = ("minsnap", "paper", "paper_smooth")
"""MIS_TRAJ_TYPE 0, 1, 2."""

MOVING_SPEED_M_S = 0.02
"""Below this speed a plan starts from rest (no brake part, the paper's generators allowed)."""
SAME_POINT_M = 0.01
"""Leg points closer than this to the start are dropped (a leg from where the vehicle already is)."""

OFFBOARD_POSITION_GAIN_1_S = 1.0
"""Offboard position target -> reference velocity gain (1/s), before the speed and braking limits."""
OFFBOARD_VELOCITY_TAU_S = 0.3
"""Time constant of the offboard reference velocity toward its target (before the acceleration limits)."""


class Phase(Enum):
    """What a plan part does (read by the core's landed-state detection)."""

    CLIMB = "climb"
    CRUISE = "cruise"
    HOLD = "hold"
    DESCEND = "descend"
    OFFBOARD = "offboard"


@dataclass(frozen=True, slots=True)
class GuidanceLimits:
    """Speeds (m/s) and accelerations (m/s^2) of planned trajectories; see :data:`PARAMS`."""

    cruise_xy_m_s: float = 2.0
    max_xy_m_s: float = 5.0
    up_m_s: float = 1.5
    down_m_s: float = 1.0
    acc_hor_m_s2: float = 2.0
    acc_up_m_s2: float = 2.0
    acc_down_m_s2: float = 1.5
    land_speed_m_s: float = 0.5
    land_alt2_m: float = 2.0
    traj_kind: PlanKind = "minsnap"
    rtl_return_alt_m: float = 5.0
    yaw_rate_max_rad_s: float = math.radians(60.0)
    path_dev_m: float = 0.5
    """Deviation bound of minimum-snap plans from their polyline (m); 0: none (plain min-snap)."""
    stop_turn_rad: float = math.radians(150.0)

    @classmethod
    def from_params(cls, params: ParamStore) -> GuidanceLimits:
        return cls(
            cruise_xy_m_s=min(params.get("MPC_XY_CRUISE"), params.get("MPC_XY_VEL_MAX")),
            max_xy_m_s=params.get("MPC_XY_VEL_MAX"),
            up_m_s=params.get("MPC_Z_VEL_MAX_UP"),
            down_m_s=params.get("MPC_Z_VEL_MAX_DN"),
            acc_hor_m_s2=params.get("MPC_ACC_HOR"),
            acc_up_m_s2=params.get("MPC_ACC_UP_MAX"),
            acc_down_m_s2=params.get("MPC_ACC_DOWN_MAX"),
            land_speed_m_s=min(params.get("MPC_LAND_SPEED"), params.get("MPC_Z_VEL_MAX_DN")),
            land_alt2_m=params.get("MPC_LAND_ALT2"),
            traj_kind=TRAJ_KINDS[int(round(params.get("MIS_TRAJ_TYPE")))],
            rtl_return_alt_m=params.get("RTL_RETURN_ALT"),
            yaw_rate_max_rad_s=math.radians(params.get("MPC_YAWRAUTO_MAX")),
            path_dev_m=params.get("MIS_PATH_DEV"),
            stop_turn_rad=math.radians(params.get("MIS_STOP_TURN")),
        )


def line_limit(direction: Vec3, horizontal: float, up: float, down: float) -> float:
    """The largest norm along ``direction`` (NED) whose horizontal part is <= ``horizontal`` and whose
    vertical part is <= ``up`` (moving up, -z) or ``down`` (+z). A zero direction gives ``horizontal``."""
    h = math.hypot(direction[0], direction[1])
    v = direction[2]
    n = math.hypot(h, v)
    if n == 0.0:
        return horizontal
    h /= n
    v /= n
    limit = math.inf
    if h > 1e-9:
        limit = horizontal / h
    if v < -1e-9:
        limit = min(limit, up / -v)
    elif v > 1e-9:
        limit = min(limit, down / v)
    return limit


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _norm(a: Vec3) -> float:
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


# ---- simple trajectories of our own (the Trajectory protocol) --------------------------------------

def _ramp(v_a: float, delta: float, duration_s: float, tau: float) -> tuple[float, float, float, float]:
    """A smooth speed change from ``v_a`` by ``delta`` over ``duration_s`` (smoothstep velocity):
    (distance, speed, acceleration, jerk) at ``tau`` in [0, duration]. Peak |acc| = 1.5 |delta| / duration."""
    u = tau / duration_s
    dist = v_a * tau + delta * duration_s * (u ** 3 - 0.5 * u ** 4)
    speed = v_a + delta * (3.0 * u * u - 2.0 * u ** 3)
    acc = delta / duration_s * 6.0 * u * (1.0 - u)
    jerk = delta / (duration_s * duration_s) * (6.0 - 12.0 * u)
    return dist, speed, acc, jerk


@dataclass(frozen=True, slots=True)
class _Ramp:
    t0_s: float
    duration_s: float
    s0_m: float
    v_a: float
    delta: float


class _Profile1D:
    """Distance along a line vs time: smooth speed ramps and constant-speed stretches; the last stretch
    goes on for ever (``math.inf`` duration) or ends at rest."""

    def __init__(self, ramps: Sequence[_Ramp], open_ended: bool) -> None:
        self._ramps = tuple(ramps)
        self.open_ended = open_ended
        last = self._ramps[-1]
        self.end_s = last.t0_s + last.duration_s
        d, v, _, _ = _ramp(last.v_a, last.delta, last.duration_s, last.duration_s)
        self.end_dist_m = last.s0_m + d
        self.end_speed = v

    def at(self, t_s: float) -> tuple[float, float, float, float]:
        if t_s <= 0.0:
            r = self._ramps[0]
            return (r.s0_m, r.v_a, 0.0, 0.0)
        for r in self._ramps:
            if t_s < r.t0_s:
                # a constant-speed stretch before this ramp
                return (r.s0_m - r.v_a * (r.t0_s - t_s), r.v_a, 0.0, 0.0)
            if t_s <= r.t0_s + r.duration_s:
                d, v, a, j = _ramp(r.v_a, r.delta, r.duration_s, t_s - r.t0_s)
                return (r.s0_m + d, v, a, j)
        if self.open_ended:
            return (self.end_dist_m + self.end_speed * (t_s - self.end_s), self.end_speed, 0.0, 0.0)
        return (self.end_dist_m, 0.0, 0.0, 0.0)


class BrakeTrajectory:
    """Stop smoothly from ``vel_ned_m_s`` along a straight line: the speed falls as a smoothstep over
    T = 1.5 |v| / a_max (peak deceleration ``max_acc_m_s2``, acceleration zero at both ends), covering 0.75
    v^2 / a_max; then the stop point is held. Yaw fixed."""

    def __init__(self, pos_ned_m: Vec3, vel_ned_m_s: Vec3, max_acc_m_s2: float, yaw_rad: float) -> None:
        if not (math.isfinite(max_acc_m_s2) and max_acc_m_s2 > 0.0):
            raise TrajectoryError("max_acc_m_s2", max_acc_m_s2, "must be a finite number > 0")
        speed = _norm(vel_ned_m_s)
        self._p0 = pos_ned_m
        self._yaw = wrap_pi(yaw_rad)
        if speed == 0.0:
            self._dir: Vec3 = ZERO3
            self._t_end = 0.0
        else:
            self._dir = (vel_ned_m_s[0] / speed, vel_ned_m_s[1] / speed, vel_ned_m_s[2] / speed)
            self._t_end = 1.5 * speed / max_acc_m_s2
        self._speed = speed
        self.stop_point_ned_m: Vec3 = self._point(0.5 * speed * self._t_end)
        self._final = TrajectoryPoint(self.stop_point_ned_m, yaw_rad=self._yaw)

    def _point(self, s: float) -> Vec3:
        d = self._dir
        return (self._p0[0] + d[0] * s, self._p0[1] + d[1] * s, self._p0[2] + d[2] * s)

    @property
    def duration_s(self) -> float:
        return self._t_end

    def sample(self, t_s: float) -> TrajectoryPoint:
        if t_s >= self._t_end:
            return self._final
        tau = max(0.0, t_s)
        s, v, a, j = _ramp(self._speed, -self._speed, self._t_end, tau)
        d = self._dir
        return TrajectoryPoint(self._point(s), (d[0] * v, d[1] * v, d[2] * v), (d[0] * a, d[1] * a, d[2] * a),
                               (d[0] * j, d[1] * j, d[2] * j), ZERO3, self._yaw)


class DescentTrajectory:
    """A vertical descent that goes on until the core detects the touchdown (``duration_s`` = inf).

    From rest at ``start_ned_m``: speed up smoothly to ``fast_m_s`` while higher than ``slow_below_down_m``
    (NED z where the slow part starts), slow down smoothly to ``slow_m_s`` so as to reach that height at the
    slow speed, then go on at ``slow_m_s``. Speed changes are smoothstep ramps of peak acceleration ``acc_m_s2``.
    """

    def __init__(self, start_ned_m: Vec3, fast_m_s: float, slow_m_s: float, slow_below_down_m: float,
                 acc_m_s2: float, yaw_rad: float) -> None:
        for name, value in (("fast_m_s", fast_m_s), ("slow_m_s", slow_m_s), ("acc_m_s2", acc_m_s2)):
            if not (math.isfinite(value) and value > 0.0):
                raise TrajectoryError(name, value, "must be a finite number > 0")
        self._start = start_ned_m
        self._yaw = wrap_pi(yaw_rad)
        fast = max(fast_m_s, slow_m_s)
        t_up_fast = 1.5 * fast / acc_m_s2
        t_down = 1.5 * (fast - slow_m_s) / acc_m_s2
        d_up = 0.5 * fast * t_up_fast
        d_down = 0.5 * (fast + slow_m_s) * t_down
        room = slow_below_down_m - start_ned_m[2]
        if fast > slow_m_s and room >= d_up + d_down:
            cruise_s = (room - d_up - d_down) / fast
            ramps = [_Ramp(0.0, t_up_fast, 0.0, 0.0, fast),
                     _Ramp(t_up_fast + cruise_s, t_down, room - d_down, fast, slow_m_s - fast)]
        else:
            ramps = [_Ramp(0.0, 1.5 * slow_m_s / acc_m_s2, 0.0, 0.0, slow_m_s)]
        self._profile = _Profile1D(ramps, open_ended=True)

    @property
    def duration_s(self) -> float:
        return math.inf

    def sample(self, t_s: float) -> TrajectoryPoint:
        s, v, a, j = self._profile.at(t_s)
        p = self._start
        return TrajectoryPoint((p[0], p[1], p[2] + s), (0.0, 0.0, v), (0.0, 0.0, a), (0.0, 0.0, j), ZERO3, self._yaw)


# ---- offboard -----------------------------------------------------------------------------------

class OffboardFollower:
    """A reference that follows offboard targets within the limits (stateful; stepped with ``dt_s``).

    Velocity target (m/s NED), position target (m NED; the reference velocity toward it is
    ``OFFBOARD_POSITION_GAIN_1_S`` times the error, capped by the speed limits and by the braking speed
    sqrt(2 a d)), or both (velocity as feed-forward). The reference velocity approaches that with time
    constant ``OFFBOARD_VELOCITY_TAU_S``, its acceleration clipped to the horizontal and vertical limits.
    Yaw goes to the yaw target (or turns at the yaw-rate target) at most at ``yaw_rate_max_rad_s``.
    """

    def __init__(self, state: VehicleState, limits: GuidanceLimits, yaw_rad: float) -> None:
        self.limits = limits
        self._p = state.pos_ned_m
        self._v = state.vel_ned_m_s
        self._yaw = yaw_rad
        self._pos_target: Vec3 | None = state.pos_ned_m
        self._vel_target: Vec3 | None = None
        self._yaw_target: float | None = None
        self._yaw_rate_target: float | None = None
        self._last = TrajectoryPoint(self._p, self._v, yaw_rad=wrap_pi(yaw_rad))

    def set_target(self, pos_ned_m: Vec3 | None, vel_ned_m_s: Vec3 | None, yaw_rad: float | None,
                   yaw_rate_rad_s: float | None) -> None:
        if pos_ned_m is None and vel_ned_m_s is None:
            pos_ned_m = self._p  # nothing commanded: stop and hold here
        self._pos_target = pos_ned_m
        self._vel_target = vel_ned_m_s
        self._yaw_target = yaw_rad
        self._yaw_rate_target = yaw_rate_rad_s

    def _desired_velocity(self) -> Vec3:
        lim = self.limits
        vx, vy, vz = self._vel_target if self._vel_target is not None else ZERO3
        if self._pos_target is not None:
            e = _sub(self._pos_target, self._p)
            k = OFFBOARD_POSITION_GAIN_1_S
            eh = math.hypot(e[0], e[1])
            # position part, capped by the braking speed so the reference stops at the target
            ch = min(k * eh, math.sqrt(2.0 * lim.acc_hor_m_s2 * eh))
            if eh > 0.0:
                vx += ch * e[0] / eh
                vy += ch * e[1] / eh
            a_z = lim.acc_down_m_s2 if e[2] > 0.0 else lim.acc_up_m_s2
            vz += math.copysign(min(k * abs(e[2]), math.sqrt(2.0 * a_z * abs(e[2]))), e[2])
        h = math.hypot(vx, vy)
        if h > lim.max_xy_m_s:
            vx *= lim.max_xy_m_s / h
            vy *= lim.max_xy_m_s / h
        vz = min(lim.down_m_s, max(-lim.up_m_s, vz))
        return (vx, vy, vz)

    def step(self, dt_s: float) -> TrajectoryPoint:
        lim = self.limits
        vd = self._desired_velocity()
        ax = (vd[0] - self._v[0]) / OFFBOARD_VELOCITY_TAU_S
        ay = (vd[1] - self._v[1]) / OFFBOARD_VELOCITY_TAU_S
        az = (vd[2] - self._v[2]) / OFFBOARD_VELOCITY_TAU_S
        ah = math.hypot(ax, ay)
        if ah > lim.acc_hor_m_s2:
            ax *= lim.acc_hor_m_s2 / ah
            ay *= lim.acc_hor_m_s2 / ah
        az = min(lim.acc_down_m_s2, max(-lim.acc_up_m_s2, az))
        if dt_s > 0.0:
            # never step past the desired velocity within one step
            def toward(v: float, a: float, target: float) -> float:
                nv = v + a * dt_s
                return target if (nv - target) * (v - target) < 0.0 else nv

            v = (toward(self._v[0], ax, vd[0]), toward(self._v[1], ay, vd[1]), toward(self._v[2], az, vd[2]))
            self._p = (self._p[0] + 0.5 * (self._v[0] + v[0]) * dt_s, self._p[1] + 0.5 * (self._v[1] + v[1]) * dt_s,
                       self._p[2] + 0.5 * (self._v[2] + v[2]) * dt_s)
            self._v = v
            rate = 0.0
            if self._yaw_target is not None:
                err = wrap_pi(self._yaw_target - self._yaw)
                step = min(abs(err), lim.yaw_rate_max_rad_s * dt_s)
                rate = math.copysign(step / dt_s, err) if err != 0.0 else 0.0
                self._yaw = self._yaw + math.copysign(step, err)
            elif self._yaw_rate_target is not None:
                rate = min(lim.yaw_rate_max_rad_s, max(-lim.yaw_rate_max_rad_s, self._yaw_rate_target))
                self._yaw += rate * dt_s
            self._last = TrajectoryPoint(self._p, self._v, (ax, ay, az), yaw_rad=wrap_pi(self._yaw),
                                         yaw_rate_rad_s=rate)
        return self._last


# ---- guidance ------------------------------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class _Part:
    trajectory: Trajectory
    phase: Phase


class Guidance:
    """Plans and samples the setpoint; one plan at a time, started at a simulated time (see the module doc)."""

    def __init__(self, limits: GuidanceLimits | None = None) -> None:
        self.limits = limits or GuidanceLimits()
        self._cruise_override: float | None = None
        self._up_override: float | None = None
        self._down_override: float | None = None
        self._parts: tuple[_Part, ...] = ()
        self._starts: tuple[float, ...] = ()
        self._t0_s = 0.0
        self._offboard: OffboardFollower | None = None
        self._last_sp: TrajectoryPoint | None = None
        self.plan_name = "none"

    # ---- speeds --------------------------------------------------------------------------------
    def set_limits(self, limits: GuidanceLimits) -> None:
        self.limits = limits
        if self._offboard is not None:
            self._offboard.limits = self._effective()

    def set_speed(self, kind: SpeedKind, speed_m_s: float | None) -> float | None:
        """Override the horizontal, climb or descent speed (None: back to the parameter).
        Clipped to the parameter maxima; returns the speed now in force (None for no override)."""
        if speed_m_s is not None and not (math.isfinite(speed_m_s) and speed_m_s > 0.0):
            raise ValueError(f"speed_m_s must be a finite number > 0 or None, got {speed_m_s!r}")
        if kind is SpeedKind.HORIZONTAL:
            self._cruise_override = None if speed_m_s is None else min(speed_m_s, self.limits.max_xy_m_s)
            return self._cruise_override
        if kind is SpeedKind.CLIMB:
            self._up_override = None if speed_m_s is None else min(speed_m_s, self.limits.up_m_s)
            return self._up_override
        if kind is SpeedKind.DESCENT:
            self._down_override = None if speed_m_s is None else min(speed_m_s, self.limits.down_m_s)
            return self._down_override
        raise ValueError(f"speed kind must be a SpeedKind, got {kind!r}")

    def reset_speeds(self) -> None:
        self._cruise_override = self._up_override = self._down_override = None

    def _effective(self) -> GuidanceLimits:
        lim = self.limits
        return GuidanceLimits(
            cruise_xy_m_s=self._cruise_override if self._cruise_override is not None else lim.cruise_xy_m_s,
            max_xy_m_s=lim.max_xy_m_s,
            up_m_s=self._up_override if self._up_override is not None else lim.up_m_s,
            down_m_s=self._down_override if self._down_override is not None else lim.down_m_s,
            acc_hor_m_s2=lim.acc_hor_m_s2, acc_up_m_s2=lim.acc_up_m_s2, acc_down_m_s2=lim.acc_down_m_s2,
            land_speed_m_s=lim.land_speed_m_s, land_alt2_m=lim.land_alt2_m, traj_kind=lim.traj_kind,
            rtl_return_alt_m=lim.rtl_return_alt_m, yaw_rate_max_rad_s=lim.yaw_rate_max_rad_s,
            path_dev_m=lim.path_dev_m, stop_turn_rad=lim.stop_turn_rad)

    @property
    def cruise_speed_m_s(self) -> float:
        return self._effective().cruise_xy_m_s

    # ---- plan queries ----------------------------------------------------------------------------
    @property
    def has_plan(self) -> bool:
        return bool(self._parts) or self._offboard is not None

    def clear(self) -> None:
        self._parts = ()
        self._starts = ()
        self._offboard = None
        self._last_sp = None
        self.plan_name = "none"

    def _part_index(self, t_s: float) -> int:
        rel = t_s - self._t0_s
        k = 0
        for i, s in enumerate(self._starts):
            if rel >= s:
                k = i
        return k

    def phase(self, t_s: float) -> Phase | None:
        """The phase of the part flown at ``t_s``; None without a plan."""
        if self._offboard is not None:
            return Phase.OFFBOARD
        if not self._parts:
            return None
        return self._parts[self._part_index(t_s)].phase

    def finished(self, t_s: float) -> bool:
        """True once the plan's last part has reached its final point (never for open-ended parts)."""
        if self._offboard is not None or not self._parts:
            return False
        last = self._parts[-1].trajectory
        return t_s - self._t0_s >= self._starts[-1] + last.duration_s

    def final_point(self) -> TrajectoryPoint | None:
        """Where the plan ends (at rest), None for an open-ended plan or none."""
        if not self._parts or self._offboard is not None:
            return None
        last = self._parts[-1].trajectory
        if not math.isfinite(last.duration_s):
            return None
        return last.sample(last.duration_s)

    def sample(self, t_s: float, dt_s: float = 0.0) -> TrajectoryPoint | None:
        """The setpoint at ``t_s`` (s); offboard references advance by ``dt_s``. None without a plan."""
        if self._offboard is not None:
            sp = self._offboard.step(dt_s)
        elif self._parts:
            k = self._part_index(t_s)
            sp = self._parts[k].trajectory.sample(t_s - self._t0_s - self._starts[k])
        else:
            return None
        self._last_sp = sp
        return sp

    @property
    def last_setpoint(self) -> TrajectoryPoint | None:
        return self._last_sp

    # ---- planning --------------------------------------------------------------------------------
    def _start(self, t_s: float, parts: Sequence[_Part], name: str) -> None:
        starts = []
        acc = 0.0
        for p in parts:
            starts.append(acc)
            acc += p.trajectory.duration_s
        self._parts = tuple(parts)
        self._starts = tuple(starts)
        self._t0_s = t_s
        self._offboard = None
        self.plan_name = name

    def current_yaw(self, state: VehicleState) -> float:
        """The heading to keep: the last setpoint's yaw, else the vehicle's."""
        if self._last_sp is not None:
            return self._last_sp.yaw_rad
        return euler_from_quat(state.q_ned_frd)[2]

    def _brake_parts(self, state: VehicleState, yaw: float) -> tuple[list[_Part], Vec3]:
        """A brake from the current velocity (none when at rest); returns the parts and the stop point."""
        v = state.vel_ned_m_s
        if _norm(v) < MOVING_SPEED_M_S:
            return [], state.pos_ned_m
        lim = self._effective()
        acc = line_limit(v, lim.acc_hor_m_s2, lim.acc_up_m_s2, lim.acc_down_m_s2)
        brake = BrakeTrajectory(state.pos_ned_m, v, acc, yaw)
        return [_Part(brake, Phase.HOLD)], brake.stop_point_ned_m

    def _through(self, start: Vec3, start_vel: Vec3, points: Sequence[Vec3], yaws: Sequence[float],
                 kind: PlanKind, phase: Phase, horizontal_m_s: float, yaw0: float) -> list[_Part]:
        """Parts flying from ``start`` (moving at ``start_vel``) through ``points``, at rest at the last."""
        lim = self._effective()
        pts = [start]
        yws = [yaw0]
        for p, y in zip(points, yaws, strict=True):
            if _norm(_sub(p, pts[-1])) >= SAME_POINT_M:
                pts.append(p)
                yws.append(y)
            else:
                yws[-1] = y
        if len(pts) == 1:
            return [_Part(Hold(start, yws[-1]), Phase.HOLD)] if _norm(start_vel) < MOVING_SPEED_M_S else []
        segments = [_sub(b, a) for a, b in zip(pts[:-1], pts[1:], strict=True)]
        speed = min(line_limit(d, horizontal_m_s, lim.up_m_s, lim.down_m_s) for d in segments)
        acc = min(line_limit(d, lim.acc_hor_m_s2, lim.acc_up_m_s2, lim.acc_down_m_s2) for d in segments)
        moving = _norm(start_vel) >= MOVING_SPEED_M_S
        bound = lim.path_dev_m if lim.path_dev_m > 0.0 else None
        stop_turn = min(max(lim.stop_turn_rad, 1e-3), math.pi)
        if moving and kind == "minsnap" and _norm(start_vel) <= speed:
            try:
                return [_Part(plan_through(pts, speed, acc, kind, yws, start_vel, bound, stop_turn), phase)]
            except TrajectoryError:
                pass  # no time scaling fits from this velocity: brake first
        if moving:
            v = start_vel
            a_brake = line_limit(v, lim.acc_hor_m_s2, lim.acc_up_m_s2, lim.acc_down_m_s2)
            brake = BrakeTrajectory(start, v, a_brake, yaw0)
            rest = self._through(brake.stop_point_ned_m, ZERO3, points, yaws, kind, phase, horizontal_m_s, yaw0)
            return [_Part(brake, phase), *rest]
        return [_Part(plan_through(pts, speed, acc, kind, yws, ZERO3, bound, stop_turn), phase)]

    def plan_hold(self, t_s: float, state: VehicleState, yaw_rad: float | None = None) -> None:
        """Brake smoothly from the current velocity, then hold that point."""
        yaw = self.current_yaw(state) if yaw_rad is None else yaw_rad
        parts, stop = self._brake_parts(state, yaw)
        parts.append(_Part(Hold(stop, yaw), Phase.HOLD))
        self._start(t_s, parts, "hold")

    def plan_climb(self, t_s: float, state: VehicleState, down_m: float, yaw_rad: float | None = None) -> None:
        """Climb (or descend) vertically here to NED z ``down_m``, then hold."""
        yaw0 = self.current_yaw(state)
        yaw = yaw0 if yaw_rad is None else yaw_rad
        p = state.pos_ned_m
        parts = self._through(p, state.vel_ned_m_s, [(p[0], p[1], down_m)], [yaw], "minsnap", Phase.CLIMB,
                              self._effective().max_xy_m_s, yaw0)
        if not parts:
            parts = [_Part(Hold(p, yaw), Phase.HOLD)]
        self._start(t_s, parts, "climb")

    def plan_leg(self, t_s: float, state: VehicleState, points: Sequence[Vec3],
                 yaws: Sequence[float | None] | None = None, name: str = "leg") -> None:
        """Fly through ``points`` (NED, m) as one trajectory at the cruise speed; stop and hold at the last.
        ``yaws`` per point (rad; None = keep the previous heading)."""
        if not points:
            raise ValueError("plan_leg needs at least one point")
        yaw0 = self.current_yaw(state)
        resolved = _resolve_yaws(yaw0, yaws, len(points))
        lim = self._effective()
        parts = self._through(state.pos_ned_m, state.vel_ned_m_s, points, resolved, lim.traj_kind, Phase.CRUISE,
                              lim.cruise_xy_m_s, yaw0)
        end = points[-1]
        parts = parts or [_Part(Hold(end, resolved[-1]), Phase.HOLD)]
        self._start(t_s, parts, name)

    def _descent(self, start: Vec3, ground_down_m: float, yaw: float) -> _Part:
        lim = self._effective()
        slow_below = ground_down_m - lim.land_alt2_m
        return _Part(DescentTrajectory(start, lim.down_m_s, min(lim.land_speed_m_s, lim.down_m_s), slow_below,
                                       lim.acc_down_m_s2, yaw), Phase.DESCEND)

    def plan_land(self, t_s: float, state: VehicleState, ground_down_m: float, at_ned_m: Vec3 | None = None,
                  yaw_rad: float | None = None) -> None:
        """Land: fly to ``at_ned_m``'s horizontal position at the current altitude (None: brake here), then
        descend until touchdown. ``ground_down_m``: NED z of home (the slow-descent height refers to it)."""
        yaw0 = self.current_yaw(state)
        yaw = yaw0 if yaw_rad is None else yaw_rad
        p = state.pos_ned_m
        if at_ned_m is None:
            parts, stop = self._brake_parts(state, yaw0)
        else:
            above = (at_ned_m[0], at_ned_m[1], p[2])
            lim = self._effective()
            parts = self._through(p, state.vel_ned_m_s, [above], [yaw], lim.traj_kind, Phase.CRUISE,
                                  lim.cruise_xy_m_s, yaw0)
            parts = [q for q in parts if not isinstance(q.trajectory, Hold)]
            stop = above if parts else p
        parts.append(self._descent(stop, ground_down_m, yaw))
        self._start(t_s, parts, "land")

    def plan_rtl(self, t_s: float, state: VehicleState, home_ned_m: Vec3, acceptance_radius_m: float) -> None:
        """Return to launch: climb here to RTL_RETURN_ALT above home (if lower), fly home, land there.
        Within ``acceptance_radius_m`` of home (horizontally) there is no climb: fly over home, land."""
        lim = self._effective()
        yaw0 = self.current_yaw(state)
        p = state.pos_ned_m
        if math.hypot(p[0] - home_ned_m[0], p[1] - home_ned_m[1]) <= acceptance_radius_m:
            self.plan_land(t_s, state, home_ned_m[2], home_ned_m, yaw0)
            self.plan_name = "rtl"
            return
        cruise_down = min(p[2], home_ned_m[2] - lim.rtl_return_alt_m)
        climb_to = (p[0], p[1], cruise_down)
        above_home = (home_ned_m[0], home_ned_m[1], cruise_down)
        parts = self._through(p, state.vel_ned_m_s, [climb_to], [yaw0], "minsnap", Phase.CLIMB,
                              lim.max_xy_m_s, yaw0)
        parts = [q for q in parts if not isinstance(q.trajectory, Hold)]
        start = climb_to if parts else p
        parts += self._through(start, ZERO3, [above_home], [yaw0], "minsnap", Phase.CRUISE, lim.cruise_xy_m_s, yaw0)
        parts = [q for q in parts if not isinstance(q.trajectory, Hold)]
        parts.append(self._descent(above_home, home_ned_m[2], yaw0))
        self._start(t_s, parts, "rtl")

    def start_offboard(self, state: VehicleState) -> None:
        """Follow offboard targets from the current state (hold here until the first target)."""
        self._parts = ()
        self._starts = ()
        self._offboard = OffboardFollower(state, self._effective(), self.current_yaw(state))
        self.plan_name = "offboard"

    def set_offboard_target(self, pos_ned_m: Vec3 | None, vel_ned_m_s: Vec3 | None, yaw_rad: float | None,
                            yaw_rate_rad_s: float | None = None) -> None:
        if self._offboard is not None:
            self._offboard.set_target(pos_ned_m, vel_ned_m_s, yaw_rad, yaw_rate_rad_s)


def _resolve_yaws(yaw0: float, yaws: Sequence[float | None] | None, n: int) -> list[float]:
    out: list[float] = []
    prev = yaw0
    for i in range(n):
        y = None if yaws is None else yaws[i]
        prev = prev if y is None else y
        out.append(prev)
    return out
