"""The safety stage the commander steps once per frame: the failsafe state machine fed with its inputs.

It owns :class:`~autopilot.flight.failsafe.FailsafeMachine` and :class:`~autopilot.flight.geofence.GeofenceStage`
and builds the machine's input record from what the commander knows (armed, in the air, the mode and the
mode the user chose, the position, the battery, the estimator's status, whether the offboard setpoint stream
is live) and what only the shell can measure on the wall clock (:meth:`SafetyStage.set_links`: how long the GCS
heartbeats and the simulator frames have been quiet). :meth:`SafetyStage.step` returns what the commander
must do: the action to command (as Hold / ReturnToLaunch / Land / Disarm records with source FAILSAFE),
whether the user's mode may be resumed, and the texts for the pilot.

Pure: time passed in, no I/O. Parameters are pushed with :meth:`configure` when they change.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from autopilot.flight.failsafe import (
    BatteryWarning,
    Condition,
    FailsafeAction,
    FailsafeConfig,
    FailsafeEvent,
    FailsafeInputs,
    FailsafeMachine,
    FailsafeOutput,
)
from autopilot.flight.geofence import FenceCheck, FenceStatus, GeofenceConfig, GeofenceStage
from autopilot.flight.modes import CommandReason, FlightMode
from autopilot.mission.items import MissionItem
from autopilot.model.frames import GeoPoint
from autopilot.model.params import ParamStore
from autopilot.model.types import fast_init

Vec3 = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class LinkTimes:
    """Wall-clock quiet times measured by the shell (seconds; None: never heard)."""

    gcs_quiet_s: float | None = None
    sim_quiet_s: float = 0.0


@fast_init
@dataclass(frozen=True, slots=True)
class SafetyInputs:
    """What the commander knows this frame."""

    armed: bool
    in_air: bool
    mode: FlightMode
    home: GeoPoint | None
    pos_rel_home_ned_m: Vec3
    """Position relative to home (NED, m); zeros before home is set."""
    vel_ned_m_s: Vec3
    battery_remaining: float | None
    """State of charge 0..1 (None: unknown)."""
    pos_horiz_valid: bool = True
    pos_horiz_accuracy_m: float = 0.0
    offboard_lost: bool = False
    """The offboard setpoint stream is not live (it matters in OFFBOARD only)."""


@dataclass(frozen=True, slots=True)
class SafetyStatus:
    """For telemetry and the CLI's ``status``."""

    action: FailsafeAction
    cause: Condition | None
    delayed_action: FailsafeAction
    active: tuple[Condition, ...]
    battery_warning: BatteryWarning
    fence: FenceStatus
    gcs_link_lost: bool


class SafetyStage:
    """See the module docstring."""

    def __init__(self, params: ParamStore | None = None) -> None:
        self.machine = FailsafeMachine()
        self.geofence = GeofenceStage()
        self._links = LinkTimes()
        self._user_mode = FlightMode.READY
        self._user_change = False
        self._last: FailsafeOutput | None = None
        self._check: FenceCheck | None = None
        if params is not None:
            self.configure(params)

    def configure(self, params: ParamStore) -> None:
        """Decode the parameters (call when the store's version changes)."""
        self.machine.configure(FailsafeConfig.from_params(params))
        self.geofence.configure(GeofenceConfig.from_params(params))

    def reset(self) -> None:
        self.machine.reset()
        self._last = None

    # ---- inputs from the shell and the commander ------------------------------------------------------
    def set_links(self, links: LinkTimes) -> None:
        self._links = links

    @property
    def links(self) -> LinkTimes:
        return self._links

    def user_mode(self, mode: FlightMode) -> None:
        """The user (GCS, script, mission start) chose ``mode``: a takeover of HOLD/RTL/LAND failsafes."""
        self._user_mode = mode
        self._user_change = True

    # ---- per frame ------------------------------------------------------------------------------
    def step(self, t_s: float, inp: SafetyInputs) -> FailsafeOutput:
        """Check the fence and run the failsafe machine at time ``t_s`` (the flight clock)."""
        check = self.geofence.update(t_s, inp.home, inp.pos_rel_home_ned_m, inp.vel_ned_m_s)
        self._check = check
        links = self._links
        if not inp.armed:
            self._user_mode = inp.mode
        out = self.machine.update(FailsafeInputs(
            armed=inp.armed, in_air=inp.in_air, mode=inp.mode, user_mode=self._user_mode,
            user_mode_change=self._user_change, gcs_quiet_s=links.gcs_quiet_s,
            offboard_lost=inp.offboard_lost, sim_quiet_s=links.sim_quiet_s,
            battery_remaining=inp.battery_remaining, fence_breach=check.act_on, fence_text=check.text,
            pos_horiz_valid=inp.pos_horiz_valid, pos_horiz_accuracy_m=inp.pos_horiz_accuracy_m), t_s)
        self._user_change = False
        self._last = out
        return out

    @property
    def resume_mode(self) -> FlightMode:
        """The mode the user chose last (what :attr:`FailsafeOutput.resume_user_mode` means to resume)."""
        return self._user_mode

    # ---- checks and read-outs -------------------------------------------------------------------------
    def arming_refusal(self, home: GeoPoint | None, pos_rel_home_ned_m: Vec3) -> CommandReason:
        """Why arming is refused (NONE: it is not): the battery at CRITICAL or worse, or outside an enabled fence."""
        if self.machine.battery_warning >= BatteryWarning.CRITICAL:
            return CommandReason.BATTERY_CRITICAL
        if self.geofence.arming_refusal(home, pos_rel_home_ned_m) is not None:
            return CommandReason.OUTSIDE_GEOFENCE
        return CommandReason.NONE

    def mission_refusal(self, home: GeoPoint | None, items: Sequence[MissionItem]) -> str | None:
        return self.geofence.mission_refusal(home, items)

    def rtl_target(self, home: GeoPoint, lat_deg: float, lon_deg: float) -> GeoPoint:
        return self.geofence.rtl_target(home, lat_deg, lon_deg)

    def status(self) -> SafetyStatus:
        out = self._last
        return SafetyStatus(
            action=out.action if out is not None else FailsafeAction.NONE,
            cause=out.cause if out is not None else None,
            delayed_action=out.delayed_action if out is not None else FailsafeAction.NONE,
            active=out.active if out is not None else (),
            battery_warning=self.machine.battery_warning,
            fence=self.geofence.status(),
            gcs_link_lost=self.machine.gcs_link_lost,
        )


__all__ = ["FailsafeEvent", "LinkTimes", "SafetyInputs", "SafetyStage", "SafetyStatus"]
