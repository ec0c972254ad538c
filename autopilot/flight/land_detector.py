"""The land detector: MAV_LANDED_STATE from the state estimate and what the flight stack commands (issue 8 stage).

ON_GROUND while disarmed or armed and idle (motors at MOT_IDLE, no control); TAKEOFF from the moment the
controller takes over until :data:`TAKEOFF_DONE_FRACTION` of the climb is done (at least
:data:`TAKEOFF_MIN_HEIGHT_M`); IN_AIR; LANDING while guidance descends to land; ON_GROUND again at touchdown,
detected in any mode (PX4's land detector, LNDMC_*) when the setpoint stays more than LNDMC_SP_GAP below the
vehicle, the thrust is below the nominal weight and the vertical speed below LNDMC_Z_VEL_MAX, for
LNDMC_TRIG_TIME. Disarmed: ON_GROUND until it moves faster than :data:`ON_GROUND_SPEED_M_S` (carried, thrown);
after a forced disarm in the air it is IN_AIR until it has been still (slower than LNDMC_Z_VEL_MAX) for
LNDMC_TRIG_TIME.

Inputs per frame (:meth:`LandDetector.update`): time, the state, armed/flying, whether guidance descends to
land, the setpoint's down coordinate and the thrust achieved. Output: the landed state, and True on the frame
touchdown is detected (the core then hands the motors back). Config: :class:`LandDetectorConfig`, pushed when
parameters change. Pure: no I/O, time passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.flight.modes import MavLandedState
from autopilot.model.frames import GRAVITY_M_S2
from autopilot.model.params import ParamStore
from autopilot.model.types import VehicleState

TAKEOFF_DONE_FRACTION = 0.8
"""Landed state TAKEOFF -> IN_AIR at this fraction of the climb's height above the ground it started from."""
TAKEOFF_MIN_HEIGHT_M = 0.3
"""... and at least this height (also the threshold when the climb target is unknown, e.g. OFFBOARD)."""
ON_GROUND_SPEED_M_S = 0.5
"""Disarmed and on the ground: IN_AIR once faster than this (it is being carried or thrown)."""

# Enum members used on every frame, as module globals (a class attribute lookup on an Enum costs ~0.1 us).
_ON_GROUND = MavLandedState.ON_GROUND
_TAKEOFF = MavLandedState.TAKEOFF
_IN_AIR = MavLandedState.IN_AIR
_LANDING = MavLandedState.LANDING


@dataclass(frozen=True, slots=True)
class LandDetectorConfig:
    z_vel_max_m_s: float
    """LNDMC_Z_VEL_MAX."""
    sp_gap_m: float
    """LNDMC_SP_GAP."""
    trigger_s: float
    """LNDMC_TRIG_TIME."""
    nominal_weight_n: float
    """NOM_MASS * g."""

    @classmethod
    def from_params(cls, p: ParamStore) -> LandDetectorConfig:
        return cls(p.get("LNDMC_Z_VEL_MAX"), p.get("LNDMC_SP_GAP"), p.get("LNDMC_TRIG_TIME"),
                   p.get("NOM_MASS") * GRAVITY_M_S2)


class LandDetector:
    """MAV_LANDED_STATE and touchdown (see the module docstring)."""

    def __init__(self, config: LandDetectorConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self.landed = MavLandedState.ON_GROUND
        self._since_s: float | None = None
        self._takeoff_height_m = TAKEOFF_MIN_HEIGHT_M
        self.ground_down_m = 0.0
        """The down coordinate of the ground the last takeoff started from."""

    def configure(self, config: LandDetectorConfig) -> None:
        self.config = config

    def start_flying(self, down_m: float | None) -> None:
        """The controller takes the motors over at ``down_m`` (None: no state yet)."""
        self._since_s = None
        if down_m is not None:
            self.ground_down_m = down_m

    def note_climb_target(self, down_m: float | None) -> None:
        """The height the current takeoff climbs to (landed state TAKEOFF until most of it is done)."""
        if self.landed in (_ON_GROUND, _TAKEOFF) and down_m is not None:
            self._takeoff_height_m = max(TAKEOFF_MIN_HEIGHT_M, TAKEOFF_DONE_FRACTION * (self.ground_down_m - down_m))

    def touched_down(self) -> None:
        self.landed = _ON_GROUND
        self._since_s = None

    def disarmed(self) -> None:
        """Disarmed (a forced disarm in the air: it falls)."""
        self._since_s = None
        if self.landed is not _ON_GROUND:
            self.landed = _IN_AIR

    def update(self, t: float, state: VehicleState, armed: bool, flying: bool, descending: bool,
               setpoint_down_m: float | None, thrust_n: float) -> bool:
        """One frame; True when touchdown is detected now (the caller then calls :meth:`touched_down`)."""
        if not armed:
            self._update_disarmed(t, state)
            return False
        if not flying:
            self.landed = _ON_GROUND
            return False
        c = self.config
        pos_down = state.pos_ned_m[2]
        landed = self.landed
        if landed is _ON_GROUND:
            landed = _TAKEOFF
        if landed is _TAKEOFF and self.ground_down_m - pos_down >= self._takeoff_height_m:
            landed = _IN_AIR
        if descending:
            if landed is _IN_AIR:
                landed = _LANDING
        elif landed is _LANDING:
            landed = _IN_AIR  # the landing was interrupted (another mode)
        self.landed = landed
        # touchdown, in any mode (PX4's land detector): commanded below where the vehicle stays, thrust under
        # the (nominal) weight, no vertical motion, for LNDMC_TRIG_TIME
        contact = (setpoint_down_m is not None and abs(state.vel_ned_m_s[2]) < c.z_vel_max_m_s
                   and setpoint_down_m - pos_down > c.sp_gap_m and thrust_n < c.nominal_weight_n)
        if not contact:
            self._since_s = None
            return False
        if self._since_s is None:
            self._since_s = t
        return t - self._since_s >= c.trigger_s

    def _update_disarmed(self, t: float, state: VehicleState) -> None:
        # on the ground until it moves; back on the ground once it has been still for a while
        vx, vy, vz = state.vel_ned_m_s
        speed = math.sqrt(vx * vx + vy * vy + vz * vz)
        if self.landed is _ON_GROUND:
            if speed > ON_GROUND_SPEED_M_S:
                self.landed = _IN_AIR
        elif speed < self.config.z_vel_max_m_s:
            if self._since_s is None:
                self._since_s = t
            if t - self._since_s >= self.config.trigger_s:
                self.landed = _ON_GROUND
                self._since_s = None
        else:
            self._since_s = None


__all__ = [
    "ON_GROUND_SPEED_M_S",
    "TAKEOFF_DONE_FRACTION",
    "TAKEOFF_MIN_HEIGHT_M",
    "LandDetector",
    "LandDetectorConfig",
]
