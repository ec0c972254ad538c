"""The vehicle's telemetry as the ground station knows it; pure (time is passed in, messages are duck-typed).

:class:`TelemetryTracker` is fed every MAVLink message from the vehicle (pymavlink message objects, or anything
with ``get_type()`` and the message's fields) and keeps the latest of each kind; :meth:`TelemetryTracker.snapshot`
returns a frozen :class:`VehicleSnapshot` in SI units (MAVLink's degE7, mm, cm/s converted here, once):

  HEARTBEAT -> mode, armed; EXTENDED_SYS_STATE -> landed state; GLOBAL_POSITION_INT -> position, velocity
  (NED), heading; BATTERY_STATUS (else SYS_STATUS) -> battery; GPS_RAW_INT -> GPS; MISSION_CURRENT and
  MISSION_ITEM_REACHED -> mission progress; HOME_POSITION -> home; LOCAL_POSITION_NED and
  POSITION_TARGET_LOCAL_NED -> local position and setpoint; STATUSTEXT -> the last messages (and the last
  failsafe text); FENCE_STATUS and the SYS_STATUS geofence bits -> fence; BATTERY_STATUS charge_state -> the
  battery warning level.

Imports: the standard library and groundstation.modes only.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

from groundstation.modes import MAV_MODE_FLAG_SAFETY_ARMED, decode_mode

LANDED_STATE_NAMES = {0: "UNDEFINED", 1: "ON_GROUND", 2: "IN_AIR", 3: "TAKEOFF", 4: "LANDING"}
MAV_LANDED_STATE_ON_GROUND = 1
GPS_FIX_NAMES = {0: "NO_GPS", 1: "NO_FIX", 2: "2D", 3: "3D", 4: "DGPS", 5: "RTK_FLOAT", 6: "RTK_FIXED", 7: "STATIC",
                 8: "PPP"}
MISSION_STATE_NAMES = {0: "UNKNOWN", 1: "NO_MISSION", 2: "NOT_STARTED", 3: "ACTIVE", 4: "PAUSED", 5: "COMPLETE"}
MISSION_STATE_COMPLETE = 5
AUTOPILOT_NAMES = {0: "GENERIC", 3: "ARDUPILOTMEGA", 8: "INVALID", 12: "PX4"}
MAV_TYPE_NAMES = {0: "GENERIC", 1: "FIXED_WING", 2: "QUADROTOR", 3: "COAXIAL", 4: "HELICOPTER", 6: "GCS",
                  13: "HEXAROTOR", 14: "OCTOROTOR", 15: "TRICOPTER"}
SEVERITY_NAMES = {0: "EMERGENCY", 1: "ALERT", 2: "CRITICAL", 3: "ERROR", 4: "WARNING", 5: "NOTICE", 6: "INFO",
                  7: "DEBUG"}
MAV_SYS_STATUS_PREARM_CHECK = 0x10000000
MAV_SYS_STATUS_GEOFENCE = 0x100000
CHARGE_STATE_NAMES = {0: "UNDEFINED", 1: "OK", 2: "LOW", 3: "CRITICAL", 4: "EMERGENCY", 5: "FAILED", 6: "UNHEALTHY",
                      7: "CHARGING"}
FENCE_BREACH_NAMES = {0: "none", 1: "minimum altitude", 2: "maximum altitude", 3: "boundary"}
MAV_STATE_NAMES = {0: "UNINIT", 1: "BOOT", 2: "CALIBRATING", 3: "STANDBY", 4: "ACTIVE", 5: "CRITICAL",
                   6: "EMERGENCY", 7: "POWEROFF", 8: "FLIGHT_TERMINATION"}
_UINT16_UNKNOWN = 65535


@dataclass(frozen=True)
class Position:
    """GLOBAL_POSITION_INT: degrees, metres (AMSL and above home), NED velocity in m/s, heading in degrees."""

    time_boot_ms: int
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float
    alt_rel_m: float
    vel_ned_m_s: tuple[float, float, float]
    heading_deg: float | None


@dataclass(frozen=True)
class LocalPosition:
    """LOCAL_POSITION_NED (or POSITION_TARGET_LOCAL_NED): metres and m/s in the vehicle's local NED frame."""

    time_boot_ms: int
    pos_ned_m: tuple[float, float, float]
    vel_ned_m_s: tuple[float, float, float]


@dataclass(frozen=True)
class Battery:
    voltage_v: float | None
    remaining_pct: float | None
    current_a: float | None
    source: str
    charge_state: int | None = None
    """BATTERY_STATUS.charge_state (MAV_BATTERY_CHARGE_STATE); None from SYS_STATUS."""

    @property
    def charge_state_name(self) -> str | None:
        return None if self.charge_state is None else CHARGE_STATE_NAMES.get(self.charge_state, str(self.charge_state))


@dataclass(frozen=True)
class Fence:
    """SYS_STATUS geofence bits, and FENCE_STATUS when the vehicle sends it."""

    present: bool
    enabled: bool
    healthy: bool
    breach_status: int | None = None
    breach_count: int | None = None
    breach_type: int | None = None

    @property
    def breach_name(self) -> str:
        return FENCE_BREACH_NAMES.get(self.breach_type or 0, str(self.breach_type))


@dataclass(frozen=True)
class Gps:
    fix_type: int
    satellites: int | None
    eph_m: float | None
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float

    @property
    def fix_name(self) -> str:
        return GPS_FIX_NAMES.get(self.fix_type, str(self.fix_type))


@dataclass(frozen=True)
class MissionProgress:
    """MISSION_CURRENT (seq, total, mission_state) and the items reached (MISSION_ITEM_REACHED)."""

    seq: int | None = None
    total: int | None = None
    state: int | None = None
    last_reached: int | None = None
    reached: frozenset[int] = field(default_factory=frozenset)

    @property
    def state_name(self) -> str:
        return MISSION_STATE_NAMES.get(self.state, "UNKNOWN") if self.state is not None else "UNKNOWN"

    @property
    def complete(self) -> bool:
        """As MAVSDK decides (MAVLINK_REQUIREMENTS.md §4): state COMPLETE, or the last item reached."""
        if self.state == MISSION_STATE_COMPLETE:
            return True
        return bool(self.total and self.last_reached is not None and self.last_reached + 1 >= self.total)


@dataclass(frozen=True)
class Home:
    lat_deg: float
    lon_deg: float
    alt_amsl_m: float


@dataclass(frozen=True)
class StatusText:
    severity: int
    text: str

    @property
    def severity_name(self) -> str:
        return SEVERITY_NAMES.get(self.severity, str(self.severity))


@dataclass(frozen=True)
class VehicleSnapshot:
    """Everything known about the vehicle at ``time_s`` (the caller's wall clock); ``None`` = not received."""

    time_s: float
    sysid: int | None = None
    autopilot: int | None = None
    vehicle_type: int | None = None
    base_mode: int | None = None
    custom_mode: int | None = None
    mode: str | None = None
    armed: bool | None = None
    system_status: int | None = None
    heartbeat_time_s: float | None = None
    landed_state: int | None = None
    position: Position | None = None
    local_position: LocalPosition | None = None
    position_target: LocalPosition | None = None
    battery: Battery | None = None
    gps: Gps | None = None
    mission: MissionProgress = field(default_factory=MissionProgress)
    home: Home | None = None
    prearm_ok: bool | None = None
    status_texts: tuple[StatusText, ...] = ()
    fence: Fence | None = None
    failsafe_text: str | None = None
    """The last STATUSTEXT that starts with "Failsafe" (the vehicle's failsafe actions say so)."""

    @property
    def landed_name(self) -> str | None:
        return None if self.landed_state is None else LANDED_STATE_NAMES.get(self.landed_state, str(self.landed_state))

    @property
    def heartbeat_age_s(self) -> float | None:
        return None if self.heartbeat_time_s is None else self.time_s - self.heartbeat_time_s

    @property
    def on_ground(self) -> bool:
        return self.landed_state == MAV_LANDED_STATE_ON_GROUND


class TelemetryTracker:
    """Latest telemetry of one vehicle (system id ``sysid``, autopilot component); feed it with :meth:`update`.

    ``mode_table(vehicle_type)`` returns an ArduPilot vehicle's number -> name table (or None); it is called for
    ArduPilot heartbeats only.
    """

    MAX_STATUS_TEXTS = 8

    def __init__(self, sysid: int | None = None,
                 mode_table: Callable[[int], Mapping[int, str] | None] | None = None) -> None:
        self.sysid = sysid
        self._mode_table = mode_table
        self._snap = VehicleSnapshot(time_s=0.0, sysid=sysid)

    def snapshot(self, now_s: float | None = None) -> VehicleSnapshot:
        return self._snap if now_s is None else replace(self._snap, time_s=now_s)

    def update(self, msg: Any, now_s: float) -> None:
        """Take in one message (others' system ids are ignored once ``sysid`` is known)."""
        if self.sysid is not None and msg.get_srcSystem() != self.sysid:
            return
        kind = msg.get_type()
        handler = self._HANDLERS.get(kind)
        if handler is not None:
            self._snap = handler(self, msg, replace(self._snap, time_s=now_s))

    # handlers: (self, msg, snapshot) -> snapshot

    def _heartbeat(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        if msg.get_srcComponent() != 1:
            return s
        table = self._mode_table(msg.type) if (self._mode_table and msg.autopilot == 3) else None
        return replace(s, sysid=msg.get_srcSystem(), autopilot=msg.autopilot, vehicle_type=msg.type,
                       base_mode=msg.base_mode, custom_mode=msg.custom_mode,
                       mode=decode_mode(msg.autopilot, msg.base_mode, msg.custom_mode, table),
                       armed=bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED), system_status=msg.system_status,
                       heartbeat_time_s=s.time_s)

    def _extended_sys_state(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        return replace(s, landed_state=msg.landed_state)

    def _global_position(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        heading = None if msg.hdg == _UINT16_UNKNOWN else msg.hdg / 100.0
        pos = Position(time_boot_ms=msg.time_boot_ms, lat_deg=msg.lat / 1e7, lon_deg=msg.lon / 1e7,
                       alt_amsl_m=msg.alt / 1000.0, alt_rel_m=msg.relative_alt / 1000.0,
                       vel_ned_m_s=(msg.vx / 100.0, msg.vy / 100.0, msg.vz / 100.0), heading_deg=heading)
        return replace(s, position=pos)

    def _local_position(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        return replace(s, local_position=LocalPosition(msg.time_boot_ms, (msg.x, msg.y, msg.z),
                                                       (msg.vx, msg.vy, msg.vz)))

    def _position_target(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        return replace(s, position_target=LocalPosition(msg.time_boot_ms, (msg.x, msg.y, msg.z),
                                                        (msg.vx, msg.vy, msg.vz)))

    def _battery_status(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        volts = 0.0
        for mv in msg.voltages:
            if mv == _UINT16_UNKNOWN:
                break
            volts += mv / 1000.0
        voltage = volts if volts > 0 else None
        remaining = None if msg.battery_remaining < 0 else float(msg.battery_remaining)
        current = None if msg.current_battery < 0 else msg.current_battery / 100.0
        charge = getattr(msg, "charge_state", None)
        return replace(s, battery=Battery(voltage, remaining, current, "BATTERY_STATUS",
                                          int(charge) if charge is not None else None))

    def _sys_status(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        prearm = None
        if msg.onboard_control_sensors_present & MAV_SYS_STATUS_PREARM_CHECK:
            prearm = bool(msg.onboard_control_sensors_health & MAV_SYS_STATUS_PREARM_CHECK)
        present = bool(msg.onboard_control_sensors_present & MAV_SYS_STATUS_GEOFENCE)
        old = s.fence
        fence = Fence(present, bool(msg.onboard_control_sensors_enabled & MAV_SYS_STATUS_GEOFENCE),
                      bool(msg.onboard_control_sensors_health & MAV_SYS_STATUS_GEOFENCE),
                      *((old.breach_status, old.breach_count, old.breach_type) if old is not None else ()))
        s = replace(s, prearm_ok=prearm, fence=fence)
        if s.battery is not None and s.battery.source == "BATTERY_STATUS":
            return s
        voltage = None if msg.voltage_battery in (0, _UINT16_UNKNOWN) else msg.voltage_battery / 1000.0
        remaining = None if msg.battery_remaining < 0 else float(msg.battery_remaining)
        current = None if msg.current_battery < 0 else msg.current_battery / 100.0
        return replace(s, battery=Battery(voltage, remaining, current, "SYS_STATUS"))

    def _fence_status(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        old = s.fence or Fence(True, True, msg.breach_status == 0)
        return replace(s, fence=replace(old, breach_status=msg.breach_status, breach_count=msg.breach_count,
                                        breach_type=msg.breach_type))

    def _gps_raw(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        sats = None if msg.satellites_visible == 255 else msg.satellites_visible
        eph = None if msg.eph == _UINT16_UNKNOWN else msg.eph / 100.0
        return replace(s, gps=Gps(fix_type=msg.fix_type, satellites=sats, eph_m=eph, lat_deg=msg.lat / 1e7,
                                  lon_deg=msg.lon / 1e7, alt_amsl_m=msg.alt / 1000.0))

    def _mission_current(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        state = getattr(msg, "mission_state", None)
        total = getattr(msg, "total", None)
        m = s.mission
        new_total = total if total not in (None, _UINT16_UNKNOWN) else m.total
        reached = m.reached
        last = m.last_reached
        if new_total is not None and m.total is not None and new_total != m.total:
            reached, last = frozenset(), None  # a different mission
        return replace(s, mission=replace(m, seq=msg.seq, total=new_total, state=state or m.state,
                                          reached=reached, last_reached=last))

    def _mission_item_reached(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        m = s.mission
        return replace(s, mission=replace(m, last_reached=msg.seq, reached=m.reached | {msg.seq}))

    def _home(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        return replace(s, home=Home(msg.latitude / 1e7, msg.longitude / 1e7, msg.altitude / 1000.0))

    def _statustext(self, msg: Any, s: VehicleSnapshot) -> VehicleSnapshot:
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("ascii", "replace")
        text = text.rstrip("\0")
        texts = (*s.status_texts, StatusText(msg.severity, text))[-self.MAX_STATUS_TEXTS:]
        failsafe = text if text.startswith("Failsafe") else s.failsafe_text
        return replace(s, status_texts=texts, failsafe_text=failsafe)

    def reset_mission_progress(self) -> None:
        """Forget items reached (call before starting a mission)."""
        self._snap = replace(self._snap, mission=replace(self._snap.mission, reached=frozenset(), last_reached=None))

    _HANDLERS: dict[str, Callable[[TelemetryTracker, Any, VehicleSnapshot], VehicleSnapshot]] = {
        "HEARTBEAT": _heartbeat,
        "EXTENDED_SYS_STATE": _extended_sys_state,
        "GLOBAL_POSITION_INT": _global_position,
        "LOCAL_POSITION_NED": _local_position,
        "POSITION_TARGET_LOCAL_NED": _position_target,
        "BATTERY_STATUS": _battery_status,
        "SYS_STATUS": _sys_status,
        "FENCE_STATUS": _fence_status,
        "GPS_RAW_INT": _gps_raw,
        "MISSION_CURRENT": _mission_current,
        "MISSION_ITEM_REACHED": _mission_item_reached,
        "HOME_POSITION": _home,
        "STATUSTEXT": _statustext,
    }


def snapshot_dict(s: VehicleSnapshot) -> dict[str, Any]:
    """A JSON-ready dict of the snapshot, with names next to the numbers (``status --json``)."""
    d: dict[str, Any] = {
        "system_id": s.sysid,
        "autopilot": AUTOPILOT_NAMES.get(s.autopilot, s.autopilot) if s.autopilot is not None else None,
        "vehicle_type": MAV_TYPE_NAMES.get(s.vehicle_type, s.vehicle_type) if s.vehicle_type is not None else None,
        "mode": s.mode,
        "custom_mode": s.custom_mode,
        "armed": s.armed,
        "landed_state": s.landed_name,
        "heartbeat_age_s": s.heartbeat_age_s,
        "prearm_ok": s.prearm_ok,
        "position": asdict(s.position) if s.position else None,
        "battery": asdict(s.battery) if s.battery else None,
        "gps": ({**asdict(s.gps), "fix": s.gps.fix_name} if s.gps else None),
        "mission": {"seq": s.mission.seq, "total": s.mission.total, "state": s.mission.state_name,
                    "last_reached": s.mission.last_reached, "reached": sorted(s.mission.reached)},
        "home": asdict(s.home) if s.home else None,
        "status_texts": [{"severity": t.severity_name, "text": t.text} for t in s.status_texts],
        "system_status": MAV_STATE_NAMES.get(s.system_status, s.system_status) if s.system_status is not None
        else None,
        "fence": ({**asdict(s.fence), "breach": s.fence.breach_name} if s.fence else None),
        "failsafe": s.failsafe_text,
    }
    if s.battery is not None:
        d["battery"]["charge_state"] = s.battery.charge_state_name
    if d["position"] is not None:
        d["position"]["vel_ned_m_s"] = list(s.position.vel_ned_m_s) if s.position else None
    return d


__all__ = ["Battery", "Fence", "Gps", "Home", "LocalPosition", "MissionProgress", "Position", "StatusText",
           "TelemetryTracker", "VehicleSnapshot", "snapshot_dict"]
