"""The geofence stage: the uploaded fence and rally lists, DO_FENCE_ENABLE, and the breach check per control period.

A plain object (time passed in, no I/O) that the commander steps once per frame:

- :meth:`GeofenceStage.update` tests the vehicle's position against the fence (uploaded polygons and circles,
  ``GF_MAX_HOR_DIST`` and ``GF_MAX_VER_DIST`` from home; :mod:`autopilot.mission.fence`), every control
  period, so a breach is seen within one period. With ``GF_PREDICT`` = 1 it also tests where the vehicle would
  stop if it braked now (the braking distance at ``MPC_ACC_HOR`` / ``MPC_ACC_DOWN_MAX``), and the failsafe
  acts on that predicted breach, before the crossing (PX4 ``navigator/geofence.cpp`` does the same with
  GF_PREDICT); FENCE_STATUS reports the actual breach only.
- FENCE_STATUS (MAVLink common.xml, message 162): ``breach_status`` (1 while outside), ``breach_count``
  (each new actual breach), ``breach_type`` (FENCE_BREACH of the last breach), ``breach_time`` (time_boot_ms
  of the last breach).
- DO_FENCE_ENABLE (MAV_CMD 207): p1 = 0 disables, 1 enables, 2 "disable floor only" (no floor here: as 1).
  The fence starts enabled (PX4: a fence is active once uploaded); disabled, nothing is reported or acted on.
- SYS_STATUS MAV_SYS_STATUS_GEOFENCE: present when there is a fence or a limit, enabled per DO_FENCE_ENABLE,
  healthy while not breached (MAVProxy's ``fence`` module reads these bits).
- Arming is refused outside an enabled fence; a mission that leaves it is refused, naming the item.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from autopilot.mission.fence import (
    Breach,
    FenceLimits,
    GeoFence,
    LocalFence,
    RallyPoint,
    check_breach,
    mission_fence_violation,
    predicted_position,
    rtl_destination,
)
from autopilot.mission.items import MissionItem
from autopilot.model.frames import GeoPoint
from autopilot.model.params import ParamStore

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class GeofenceConfig:
    """The parameters the stage uses (decoded once per change)."""

    limits: FenceLimits = FenceLimits()
    predict: bool = True
    decel_hor_m_s2: float = 2.0
    decel_down_m_s2: float = 1.5
    rtl_type: int = 0

    @classmethod
    def from_params(cls, params: ParamStore) -> GeofenceConfig:
        return cls(
            limits=FenceLimits(params.get("GF_MAX_HOR_DIST"), params.get("GF_MAX_VER_DIST")),
            predict=params.get("GF_PREDICT") >= 0.5,
            decel_hor_m_s2=params.get("MPC_ACC_HOR"),
            decel_down_m_s2=params.get("MPC_ACC_DOWN_MAX"),
            rtl_type=int(round(params.get("RTL_TYPE"))),
        )


@dataclass(frozen=True, slots=True)
class FenceCheck:
    """One period's result."""

    act_on: Breach
    """What the failsafe acts on: the actual breach, else the predicted one when GF_PREDICT = 1."""
    actual: Breach
    text: str
    """What is breached (for the STATUSTEXT); empty when nothing is."""


@dataclass(frozen=True, slots=True)
class FenceStatus:
    """FENCE_STATUS fields and the SYS_STATUS geofence bits."""

    breach_status: int
    breach_count: int
    breach_type: Breach
    breach_time_ms: int
    present: bool
    enabled: bool


NO_CHECK = FenceCheck(Breach.NONE, Breach.NONE, "")


class GeofenceStage:
    """Holds the fence, the rally points and the enable flag; checks positions (see the module docstring)."""

    def __init__(self, config: GeofenceConfig | None = None) -> None:
        self._config = config or GeofenceConfig()
        self._fence = GeoFence()
        self._rally: tuple[RallyPoint, ...] = ()
        self._rally_items: tuple[MissionItem, ...] = ()
        self._enabled = True
        self._local: LocalFence | None = None
        self._local_origin: GeoPoint | None = None
        self._breached = False
        self._count = 0
        self._type = Breach.NONE
        self._time_ms = 0

    def configure(self, config: GeofenceConfig) -> None:
        self._config = config

    # ---- lists and enable ---------------------------------------------------------------------------
    @property
    def fence(self) -> GeoFence:
        return self._fence

    @property
    def rally(self) -> tuple[RallyPoint, ...]:
        return self._rally

    def set_fence(self, fence: GeoFence) -> None:
        """A validated fence (:func:`autopilot.mission.fence.fence_from_items`); an empty one clears it."""
        self._fence = fence
        self._local = None
        self._breached = False

    @property
    def rally_items(self) -> tuple[MissionItem, ...]:
        """The rally list as uploaded (for downloads)."""
        return self._rally_items

    def set_rally(self, points: Sequence[RallyPoint], items: Sequence[MissionItem] = ()) -> None:
        """Validated rally points (:func:`autopilot.mission.fence.rally_from_items`) and the items they came from."""
        self._rally = tuple(points)
        self._rally_items = tuple(items)

    def enable(self, on: bool) -> None:
        """DO_FENCE_ENABLE."""
        self._enabled = on
        if not on:
            self._breached = False

    @property
    def enabled(self) -> bool:
        return self._enabled

    @property
    def present(self) -> bool:
        lim = self._config.limits
        return not self._fence.empty or lim.max_hor_dist_m > 0.0 or lim.max_ver_dist_m > 0.0

    def _local_fence(self, origin: GeoPoint) -> LocalFence | None:
        if self._fence.empty:
            return None
        if self._local is None or (self._local_origin is not origin and self._local_origin != origin):
            self._local = self._fence.local(origin)
            self._local_origin = origin
        return self._local

    # ---- per period ---------------------------------------------------------------------------------
    def update(self, t_s: float, origin: GeoPoint | None, pos_ned_m: Vec3, vel_ned_m_s: Vec3) -> FenceCheck:
        """Check the position (NED around home ``origin``, m) and velocity (m/s) at time ``t_s``."""
        if not self._enabled or origin is None or not self.present:
            self._breached = False
            return NO_CHECK
        cfg = self._config
        local = self._local_fence(origin)
        actual, text = check_breach(local, cfg.limits, pos_ned_m)
        if actual is not Breach.NONE and not self._breached:
            self._count += 1
            self._type = actual
            self._time_ms = int(round(t_s * 1000.0))
        self._breached = actual is not Breach.NONE
        if actual is not Breach.NONE or not cfg.predict:
            return FenceCheck(actual, actual, text)
        stop = predicted_position(pos_ned_m, vel_ned_m_s, cfg.decel_hor_m_s2, cfg.decel_down_m_s2)
        predicted, why = check_breach(local, cfg.limits, stop)
        if predicted is Breach.NONE:
            return NO_CHECK
        return FenceCheck(predicted, Breach.NONE, f"{why} (predicted)")

    def status(self) -> FenceStatus:
        return FenceStatus(int(self._breached), self._count, self._type, self._time_ms, self.present, self._enabled)

    # ---- checks -------------------------------------------------------------------------------------
    def arming_refusal(self, origin: GeoPoint | None, pos_ned_m: Vec3) -> str | None:
        """Why arming is refused here (outside an enabled fence), or None."""
        if not self._enabled or origin is None or not self.present:
            return None
        breach, why = check_breach(self._local_fence(origin), self._config.limits, pos_ned_m)
        return None if breach is Breach.NONE else f"outside the geofence: {why}"

    def mission_refusal(self, origin: GeoPoint | None, items: Sequence[MissionItem]) -> str | None:
        """Why a mission is refused (an item or leg leaves an enabled fence), or None."""
        if not self._enabled or origin is None or not self.present:
            return None
        return mission_fence_violation(self._local_fence(origin), self._config.limits, origin, items)

    def rtl_target(self, home: GeoPoint, lat_deg: float, lon_deg: float) -> GeoPoint:
        """Where RTL goes from here (RTL_TYPE: the nearest of home and the rally points, or home)."""
        return rtl_destination(home, self._rally, lat_deg, lon_deg, self._config.rtl_type)
