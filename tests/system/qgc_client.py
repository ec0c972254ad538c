"""A pymavlink ground station that does what QGroundControl's PX4 plugin does, step for step.

Read from QGroundControl's source (``mavlink/qgroundcontrol`` master, as mirrored by HTRamsey/qgroundcontrol
@c15cc32; only read, nothing copied). What QGC does with a vehicle whose HEARTBEAT says ``MAV_AUTOPILOT_PX4``:

Connect (``Vehicle/InitialConnectStateMachine.cc``, states in this order):

1. AUTOPILOT_VERSION: ``REQUEST_MESSAGE(148)`` to compid 1 (``Vehicle::requestMessage``: COMMAND_LONG, unused
   params 0). From it: ``uid``, ``flight_sw_version`` (major.minor.patch.type, bytes 3..0), for PX4 the custom
   version from ``flight_custom_version[2], [1], [0]``, and the capability bits. No answer (or not ACCEPTED):
   capabilities are assumed, MAVLINK2 only, plus MISSION_INT | COMMAND_INT | MISSION_FENCE | MISSION_RALLY
   for PX4 and ArduPilot. The PX4 plugin (``PX4FirmwarePlugin::_handleAutopilotVersion``) warns once when
   ``flight_sw_version`` is 0 or below 1.4.1.
2. Standard modes (``Vehicle/StandardModes.cc``): ``REQUEST_MESSAGE(435 AVAILABLE_MODES, param2 = index)`` for
   index 1, 2, ... until ``mode_index >= number_modes``; any failure ends the state with no change. Standard
   modes get QGC's names (SAFE_RECOVERY -> "Safe Recovery", MISSION -> "Mission", LAND -> "Land", TAKEOFF
   -> "Takeoff", ...); the PX4 plugin then replaces its mode table (``_updateFlightModeList``) by the list.
3. Component information (``ComponentInformationManager.cc``): ``REQUEST_MESSAGE(397 COMPONENT_METADATA)``,
   then the deprecated ``REQUEST_MESSAGE(395 COMPONENT_INFORMATION)``; a refusal skips it.
4. Parameters (``FactSystem/ParameterManager.cc``): ``PARAM_REQUEST_LIST`` to component 0 (MAV_COMP_ID_ALL;
   FTP is not tried, ``_tryftp`` is false); after 3 s without a new value the missing indices are asked for
   with ``PARAM_REQUEST_READ`` (5 retries per index). When loaded, the PX4 autopilot plugin checks setup
   (``AutoPilotPlugins/PX4``): ``SYS_AUTOSTART`` != 0, ``CAL_GYRO0_ID``, ``CAL_ACC0_ID``, ``CAL_MAG0_ID`` != 0
   (unless ``SYS_HAS_MAG`` exists and is 0), ``COM_RC_IN_MODE`` == 1 or ``RC_MAP_ROLL/PITCH/YAW/THROTTLE`` != 0.
   Each of those read with ``getParameter`` while missing raises "Parameters are missing from firmware";
   a component not set up sends the user to the setup pages.
5. Mission (``MissionManager/PlanManager.cc``): ``MISSION_REQUEST_LIST(type 0)`` -> ``MISSION_COUNT``;
   then one ``MISSION_REQUEST_INT`` per seq (1.5 s ack timeout, 5 retries), the items in
   ``MISSION_ITEM_INT``; a final ``MISSION_ACK(ACCEPTED)``.
6. Fence (type 1), only if the MISSION_FENCE bit is set (``GeoFenceManager::supported``); 7. rally (type 2),
   only if MISSION_RALLY is set. Then "initial connect complete".

Uploading a plan (``PlanManager::writeMissionItems``): the PX4 plugin does not send home
(``sendHomePositionToVehicle`` false), so seq 0 is the first real item; ``MISSION_COUNT``, then each
``MISSION_REQUEST(_INT)`` is answered with ``MISSION_ITEM_INT`` (x/y degE7 except in frame MISSION,
``current = seq == 0``) until ``MISSION_ACK``.

Flying (``FirmwarePlugin.cc``, ``PX4FirmwarePlugin.cc``, ``Vehicle.cc``):

- Mode change (``_setFlightModeAndValidate``): the SET_MODE *message* (``MAV_CMD_DO_SET_MODE_is_supported()``
  is false for PX4: no command, no ACK), base_mode = the last HEARTBEAT's base_mode with
  CUSTOM_MODE_ENABLED; success is seen in a HEARTBEAT within 1.3 s (13 x 100 ms); three tries.
- Arm (``_armVehicleAndValidate``): ``COMMAND_LONG 400 p1=1`` once; the HEARTBEAT must show armed within 1.5 s.
- Takeoff (``guidedModeTakeoff``): ``COMMAND_LONG NAV_TAKEOFF`` p1 -1, p2-p3 0, p4-p6 NaN, p7 = the takeoff
  altitude above the vehicle plus the vehicle's AMSL altitude; on ACK ACCEPTED, if not armed, arm
  (``_mavCommandResult``).
- Start mission (``startMission``): mode Mission, then arm (and validate).
- Pause (``pauseVehicle``): ``COMMAND_LONG DO_REPOSITION`` p1 -1, p2 CHANGE_MODE (1), p3 0, p4-p7 NaN.
- Change altitude (``guidedModeChangeAltitude``): pause, then DO_REPOSITION with a NaN position and the new
  AMSL altitude (home altitude + relative altitude + change).
- Go to (``guidedModeGotoLocation``): with the COMMAND_INT bit, ``COMMAND_INT DO_REPOSITION`` frame GLOBAL (0),
  p1 -1, p2 CHANGE_MODE, p3 0, p4 NaN, x/y = lat/lon degE7, z = the vehicle's AMSL altitude (else the same
  as COMMAND_LONG with float degrees).
- RTL / Land: the modes named for PX4's AUTO_RTL / AUTO_LAND (``guidedModeRTL``, ``guidedModeLand``).
- ``flying`` comes only from EXTENDED_SYS_STATE.landed_state (TAKEOFF, IN_AIR, LANDING; ON_GROUND clears it);
  the fly view offers RTL, Land, Pause and Go-to only while flying. Ready-to-fly comes from SYS_STATUS:
  PREARM_CHECK in ``onboard_control_sensors_enabled``, its health bit set (``Vehicle::_handleSysStatus``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20 import development as dev
from stack import GcsClient

MAV_COMP_ID_MISSIONPLANNER = 190
MSG_COMPONENT_INFORMATION = 395
MSG_COMPONENT_METADATA = 397
QGC_MIN_PX4_VERSION = (1, 4, 1)
SET_MODE_TRIES = 3
SET_MODE_WAIT_S = 1.3
ARM_WAIT_S = 1.5
PARAM_WAIT_S = 3.0
PARAM_RETRIES = 5
PLAN_ACK_TIMEOUT_S = 1.5
PLAN_RETRIES = 5

PX4_SETUP_PARAMS = ("SYS_AUTOSTART", "CAL_GYRO0_ID", "CAL_ACC0_ID", "CAL_MAG0_ID", "COM_RC_IN_MODE")
RC_MAP_PARAMS = ("RC_MAP_ROLL", "RC_MAP_PITCH", "RC_MAP_YAW", "RC_MAP_THROTTLE")

_AUTO = 4 << 16
PX4_MODES: dict[str, int] = {  # PX4FirmwarePlugin's own table (px4_custom_mode.h), before AVAILABLE_MODES
    "Manual": 1 << 16, "Altitude": 2 << 16, "Position": 3 << 16, "Acro": 5 << 16, "Offboard": 6 << 16,
    "Stabilized": 7 << 16, "Ready": _AUTO | 1 << 24, "Takeoff": _AUTO | 2 << 24, "Hold": _AUTO | 3 << 24,
    "Mission": _AUTO | 4 << 24, "Return": _AUTO | 5 << 24, "Land": _AUTO | 6 << 24,
}
AUTO_TAKEOFF, AUTO_LOITER, AUTO_MISSION = PX4_MODES["Takeoff"], PX4_MODES["Hold"], PX4_MODES["Mission"]
AUTO_RTL, AUTO_LAND = PX4_MODES["Return"], PX4_MODES["Land"]
_STANDARD_NAMES = {dev.MAV_STANDARD_MODE_POSITION_HOLD: "Position", dev.MAV_STANDARD_MODE_ORBIT: "Orbit",
                   dev.MAV_STANDARD_MODE_CRUISE: "Cruise", dev.MAV_STANDARD_MODE_ALTITUDE_HOLD: "Altitude",
                   dev.MAV_STANDARD_MODE_SAFE_RECOVERY: "Safe Recovery", dev.MAV_STANDARD_MODE_MISSION: "Mission",
                   dev.MAV_STANDARD_MODE_LAND: "Land", dev.MAV_STANDARD_MODE_TAKEOFF: "Takeoff"}
FLYING_STATES = (dev.MAV_LANDED_STATE_TAKEOFF, dev.MAV_LANDED_STATE_IN_AIR, dev.MAV_LANDED_STATE_LANDING)


class QgcError(AssertionError):
    """What QGC would show the user (its app message), or a step QGC would not offer."""


@dataclass
class PlanItem:
    """One QGC mission item as it goes on the wire (param5/6 in degrees unless the frame is MISSION)."""

    command: int
    frame: int
    params: tuple[float, float, float, float, float, float, float]
    autocontinue: int = 1


@dataclass
class ConnectReport:
    """What the initial connect sequence found (and would have shown the user)."""

    autopilot: int = -1
    capabilities: int = 0
    flight_sw_version: tuple[int, int, int] = (0, 0, 0)
    custom_version: tuple[int, int, int] = (0, 0, 0)
    version_warning: bool = False
    available_modes: list[Any] = field(default_factory=list)
    comp_info_results: dict[int, int] = field(default_factory=dict)
    params: dict[str, float] = field(default_factory=dict)
    param_count: int = 0
    missing_params: list[str] = field(default_factory=list)
    setup_incomplete: list[str] = field(default_factory=list)
    plans: dict[int, list[Any]] = field(default_factory=dict)
    """Downloaded lists by mission_type (0 mission, 1 fence, 2 rally); absent = not asked (no capability)."""
    steps: list[str] = field(default_factory=list)


class QgcClient(GcsClient):
    """A ground station on ``url`` (sysid 255, compid 190 as QGC) driving ``target_system`` as QGC's PX4 plugin."""

    def __init__(self, url: str, target_system: int) -> None:
        conn = mavutil.mavlink_connection(url, source_system=255, source_component=MAV_COMP_ID_MISSIONPLANNER,
                                          dialect="development")
        super().__init__(url, target_system, 255, MAV_COMP_ID_MISSIONPLANNER, conn=conn)
        self.report = ConnectReport()
        self.modes: dict[int, str] = {v: k for k, v in PX4_MODES.items()}
        """custom_mode -> name: the PX4 plugin's table, replaced by AVAILABLE_MODES when the vehicle has them."""
        self.last_hb: Any = None
        self.landed_state = dev.MAV_LANDED_STATE_UNDEFINED
        self.ready_to_fly: bool | None = None
        self.alt_amsl_m = math.nan
        self.lat_deg = math.nan
        self.lon_deg = math.nan

    # ---- state QGC tracks from telemetry ----------------------------------------------------------
    def recv(self, types: Any = None, timeout_s: float = 5.0, cond: Callable[[Any], bool] | None = None) -> Any:
        """As :meth:`GcsClient.recv`, and every message seen on the way updates the vehicle state as QGC's."""
        wanted = {types} if isinstance(types, str) else set(types) if types is not None else None

        def track(msg: Any) -> bool:
            self._track(msg)
            return (wanted is None or msg.get_type() in wanted) and (cond is None or cond(msg))
        return super().recv(None, timeout_s, cond=track)

    def _track(self, msg: Any) -> None:
        t = msg.get_type()
        if t == "HEARTBEAT" and msg.get_srcComponent() == 1:
            self.last_hb = msg
        elif t == "EXTENDED_SYS_STATE":
            self.landed_state = msg.landed_state
        elif t == "SYS_STATUS" and msg.onboard_control_sensors_enabled & dev.MAV_SYS_STATUS_PREARM_CHECK:
            self.ready_to_fly = bool(msg.onboard_control_sensors_health & dev.MAV_SYS_STATUS_PREARM_CHECK)
        elif t == "GLOBAL_POSITION_INT":
            self.alt_amsl_m, self.lat_deg, self.lon_deg = msg.alt * 1e-3, msg.lat * 1e-7, msg.lon * 1e-7

    @property
    def flying(self) -> bool:
        return self.landed_state in FLYING_STATES

    @property
    def armed(self) -> bool:
        return self.last_hb is not None and bool(self.last_hb.base_mode & dev.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def flight_mode(self) -> str:
        hb = self.last_hb
        if hb is None or not hb.base_mode & dev.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return "Unknown"
        return self.modes.get(int(hb.custom_mode), f"Unknown {hb.base_mode}:{hb.custom_mode}")

    def mode_name(self, custom_mode: int) -> str:
        """The plugin's name for a PX4 custom mode (``rtlFlightMode()`` and friends)."""
        return self.modes[custom_mode]

    def wait_for(self, cond: Callable[[], bool], timeout_s: float) -> bool:
        """Watch telemetry until ``cond()`` holds (QGC's UI state), or the timeout."""
        deadline = time.monotonic() + timeout_s
        while not cond():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.recv(None, min(left, 0.1))
        return True

    # ---- requests ---------------------------------------------------------------------------------
    def request_message(self, msg_id: int, param2: float = 0.0, timeout_s: float = 3.0) -> tuple[int, Any]:
        """``Vehicle::requestMessage``: (MAV_RESULT or -1 for no ACK, the message or None)."""
        self.mav.command_long_send(self.target_system, 1, dev.MAV_CMD_REQUEST_MESSAGE, 0,
                                   float(msg_id), param2, 0, 0, 0, 0, 0)
        ack = self.recv("COMMAND_ACK", timeout_s, cond=lambda m: m.command == dev.MAV_CMD_REQUEST_MESSAGE)
        if ack is None:
            return -1, None
        if ack.result != dev.MAV_RESULT_ACCEPTED:
            return int(ack.result), None
        want = dev.mavlink_map[msg_id].msgname if msg_id in dev.mavlink_map else None
        return int(ack.result), self.recv(want, timeout_s) if want else None

    def command_ack(self, command: int, params: list[float], timeout_s: float = 3.0) -> Any:
        """``Vehicle::sendMavCommand`` (COMMAND_LONG, unset params 0) and its ACK (None: no ACK)."""
        p = params + [0.0] * (7 - len(params))
        self.mav.command_long_send(self.target_system, 1, command, 0, *p)
        return self.recv("COMMAND_ACK", timeout_s, cond=lambda m: m.command == command)

    # ---- flying, as the PX4 plugin does it --------------------------------------------------------
    def set_flight_mode(self, name: str) -> bool:
        """``_setFlightModeAndValidate``: SET_MODE (no ACK), checked in the HEARTBEAT for 1.3 s; three tries."""
        if self.flight_mode == name:
            return True
        custom = next((c for c, n in self.modes.items() if n == name), None)
        if custom is None:
            raise QgcError(f"Unknown flight Mode {name}")
        for _ in range(SET_MODE_TRIES):
            base = (int(self.last_hb.base_mode) if self.last_hb is not None else 0)
            base = (base & ~dev.MAV_MODE_FLAG_DECODE_POSITION_CUSTOM_MODE) | dev.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            self.mav.set_mode_send(self.target_system, base, custom)
            if self.wait_for(lambda: self.flight_mode == name, SET_MODE_WAIT_S):
                return True
        return False

    def arm_and_validate(self) -> bool:
        """``_armVehicleAndValidate``: one ARM, then 1.5 s for the HEARTBEAT to say armed."""
        if self.armed:
            return True
        self.mav.command_long_send(self.target_system, 1, dev.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        return self.wait_for(lambda: self.armed, ARM_WAIT_S)

    def guided_takeoff(self, alt_rel_m: float) -> Any:
        """``guidedModeTakeoff``: NAV_TAKEOFF with the AMSL altitude; on ACCEPTED, arm if not armed. The ACK."""
        if math.isnan(self.alt_amsl_m):
            raise QgcError("Unable to takeoff, vehicle position not known.")
        nan = math.nan
        self.mav.command_long_send(self.target_system, 1, dev.MAV_CMD_NAV_TAKEOFF, 0,
                                   -1, 0, 0, nan, nan, nan, alt_rel_m + self.alt_amsl_m)
        ack = self.recv("COMMAND_ACK", 3.0, cond=lambda m: m.command == dev.MAV_CMD_NAV_TAKEOFF)
        if ack is not None and ack.result == dev.MAV_RESULT_ACCEPTED and not self.armed:
            self.mav.command_long_send(self.target_system, 1, dev.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                       1, 0, 0, 0, 0, 0, 0)
        return ack

    def start_mission(self) -> None:
        """``PX4FirmwarePlugin::startMission``: mode Mission, then arm."""
        if not self.set_flight_mode(self.mode_name(AUTO_MISSION)):
            raise QgcError(f"Unable to start mission: Vehicle not changing to {self.mode_name(AUTO_MISSION)} "
                           "flight mode.")
        if not self.arm_and_validate():
            raise QgcError("Unable to start mission: Vehicle rejected arming.")

    def _need_flying(self, action: str) -> None:
        if not self.flying:
            raise QgcError(f"{action}: QGC offers it only while flying (EXTENDED_SYS_STATE)")

    def pause(self) -> Any:
        """``pauseVehicle``: DO_REPOSITION with a NaN position and CHANGE_MODE. The ACK."""
        self._need_flying("Pause")
        nan = math.nan
        return self.command_ack(dev.MAV_CMD_DO_REPOSITION, [-1, dev.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0,
                                                            nan, nan, nan, nan])

    def change_altitude(self, change_m: float, home_alt_amsl_m: float, alt_rel_m: float) -> Any:
        """``guidedModeChangeAltitude`` (pause first): DO_REPOSITION with a NaN position, then on ACCEPTED one with
        the new AMSL altitude (home's AMSL altitude + the relative altitude + the change). The second ACK."""
        ack = self.pause()
        if ack is None or ack.result != dev.MAV_RESULT_ACCEPTED:
            raise QgcError("Unable to pause vehicle.")
        nan = math.nan
        return self.command_ack(dev.MAV_CMD_DO_REPOSITION, [-1, dev.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0,
                                                            nan, nan, nan, home_alt_amsl_m + alt_rel_m + change_m])

    def goto(self, lat_deg: float, lon_deg: float) -> Any:
        """``guidedModeGotoLocation``: DO_REPOSITION at the current AMSL altitude, as COMMAND_INT if capable."""
        self._need_flying("Go to location")
        if math.isnan(self.alt_amsl_m):
            raise QgcError("Unable to go to location, vehicle position not known.")
        flags, nan = dev.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, math.nan
        if self.report.capabilities & dev.MAV_PROTOCOL_CAPABILITY_COMMAND_INT:
            self.mav.command_int_send(self.target_system, 1, dev.MAV_FRAME_GLOBAL, dev.MAV_CMD_DO_REPOSITION, 0, 0,
                                      -1, flags, 0, nan, round(lat_deg * 1e7), round(lon_deg * 1e7), self.alt_amsl_m)
        else:
            self.mav.command_long_send(self.target_system, 1, dev.MAV_CMD_DO_REPOSITION, 0,
                                       -1, flags, 0, nan, lat_deg, lon_deg, self.alt_amsl_m)
        return self.recv("COMMAND_ACK", 3.0, cond=lambda m: m.command == dev.MAV_CMD_DO_REPOSITION)

    def rtl(self) -> bool:
        self._need_flying("Return")
        return self.set_flight_mode(self.mode_name(AUTO_RTL))

    def land(self) -> bool:
        self._need_flying("Land")
        return self.set_flight_mode(self.mode_name(AUTO_LAND))


class PlanManager:
    """``MissionManager/PlanManager.cc`` for one mission_type: download and upload with QGC's timeouts."""

    def __init__(self, qgc: QgcClient, mission_type: int) -> None:
        self.qgc = qgc
        self.mission_type = mission_type

    def _send_request(self, seq: int) -> None:
        q = self.qgc
        if q.report.capabilities & dev.MAV_PROTOCOL_CAPABILITY_MISSION_INT:
            q.mav.mission_request_int_send(q.target_system, 1, seq, self.mission_type)
        else:
            q.mav.mission_request_send(q.target_system, 1, seq, self.mission_type)

    def _expect(self, types: tuple[str, ...], cond: Callable[[Any], bool], resend: Callable[[], None]) -> Any:
        for _ in range(PLAN_RETRIES + 1):
            msg = self.qgc.recv(list(types), PLAN_ACK_TIMEOUT_S,
                                cond=lambda m: getattr(m, "mission_type", 0) == self.mission_type and cond(m))
            if msg is not None:
                return msg
            resend()
        raise QgcError(f"mission type {self.mission_type}: no {'/'.join(types)} after {PLAN_RETRIES} retries")

    def load_from_vehicle(self) -> list[Any]:
        """REQUEST_LIST -> COUNT; one REQUEST_INT per seq -> ITEM_INT; ACK ACCEPTED. The items."""
        q = self.qgc

        def request_list() -> None:
            q.mav.mission_request_list_send(q.target_system, 1, self.mission_type)
        request_list()
        count = self._expect(("MISSION_COUNT",), lambda m: True, request_list).count
        items: list[Any] = []
        for seq in range(count):
            self._send_request(seq)
            items.append(self._expect(("MISSION_ITEM_INT", "MISSION_ITEM"), lambda m, s=seq: m.seq == s,
                                      lambda s=seq: self._send_request(s)))
        q.mav.mission_ack_send(q.target_system, 1, dev.MAV_MISSION_ACCEPTED, self.mission_type)
        return items

    def write(self, items: list[PlanItem]) -> int:
        """``writeMissionItems`` (home already dropped for PX4): the final MISSION_ACK type."""
        q = self.qgc

        def send_count() -> None:
            q.mav.mission_count_send(q.target_system, 1, len(items), self.mission_type)
        send_count()
        while True:
            msg = self._expect(("MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"), lambda m: True, send_count)
            if msg.get_type() == "MISSION_ACK":
                return int(msg.type)
            seq = int(msg.seq)
            if seq >= len(items):
                raise QgcError(f"Vehicle requested item outside range, count:request {len(items)}:{seq}")
            it = items[seq]
            p = it.params
            scale = 1.0 if it.frame == dev.MAV_FRAME_MISSION else 1e7
            q.mav.mission_item_int_send(q.target_system, 1, seq, it.frame, it.command, int(seq == 0),
                                        it.autocontinue, p[0], p[1], p[2], p[3], round(p[4] * scale),
                                        round(p[5] * scale), p[6], self.mission_type)


class InitialConnect:
    """``InitialConnectStateMachine``: the states in QGC's order, filling :attr:`QgcClient.report`."""

    def __init__(self, qgc: QgcClient) -> None:
        self.qgc = qgc
        self.report = qgc.report

    def run(self) -> ConnectReport:
        hb = self.qgc.recv("HEARTBEAT", 10.0, cond=lambda m: m.get_srcComponent() == 1)
        if hb is None:
            raise QgcError("no vehicle heartbeat")
        self.report.autopilot = int(hb.autopilot)
        for step in (self.autopilot_version, self.standard_modes, self.component_information, self.parameters,
                     self.mission, self.geofence, self.rally_points):
            step()
            self.report.steps.append(step.__name__)
        return self.report

    def autopilot_version(self) -> None:
        r = self.report
        result, ver = self.qgc.request_message(dev.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        if ver is None:  # QGC assumes capabilities for a known firmware
            r.capabilities = dev.MAV_PROTOCOL_CAPABILITY_MAVLINK2
            if r.autopilot in (dev.MAV_AUTOPILOT_PX4, dev.MAV_AUTOPILOT_ARDUPILOTMEGA):
                r.capabilities |= (dev.MAV_PROTOCOL_CAPABILITY_MISSION_INT | dev.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                                   | dev.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
                                   | dev.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY)
            return
        r.capabilities = int(ver.capabilities)
        v = int(ver.flight_sw_version)
        r.flight_sw_version = ((v >> 24) & 0xFF, (v >> 16) & 0xFF, (v >> 8) & 0xFF)
        c = list(ver.flight_custom_version)
        r.custom_version = (c[2], c[1], c[0])
        r.version_warning = v == 0 or r.flight_sw_version < QGC_MIN_PX4_VERSION

    def standard_modes(self) -> None:
        modes: list[Any] = []
        index = 1
        while True:
            result, m = self.qgc.request_message(dev.MAVLINK_MSG_ID_AVAILABLE_MODES, float(index))
            if m is None or m.mode_index != index:
                break  # failed: QGC keeps what it has (QGC itself would ask again for mode_index + 1, forever)
            modes.append(m)
            if m.mode_index >= m.number_modes:
                self.report.available_modes = modes
                self.qgc.modes = {int(x.custom_mode): _STANDARD_NAMES.get(int(x.standard_mode), x.mode_name)
                                  for x in modes}
                break
            index += 1

    def component_information(self) -> None:
        for msg_id in (MSG_COMPONENT_METADATA, MSG_COMPONENT_INFORMATION):
            result, _ = self.qgc.request_message(msg_id)
            self.report.comp_info_results[msg_id] = result

    def parameters(self) -> None:
        q, r = self.qgc, self.report
        by_index: dict[int, tuple[str, float]] = {}
        retries: dict[int, int] = {}
        q.mav.param_request_list_send(q.target_system, 0)
        while True:
            msg = q.recv("PARAM_VALUE", PARAM_WAIT_S)
            if msg is not None:
                r.param_count = int(msg.param_count)
                by_index[int(msg.param_index)] = (msg.param_id, float(msg.param_value))
                if len(by_index) < r.param_count:
                    continue
                break  # every index received: the initial load is complete
            missing = [i for i in range(r.param_count) if i not in by_index and retries.get(i, 0) < PARAM_RETRIES]
            if not missing:
                break
            for i in missing:  # _waitingParamTimeout: re-ask by index
                retries[i] = retries.get(i, 0) + 1
                q.mav.param_request_read_send(q.target_system, 1, b"", i)
        r.params = dict(by_index.values())
        self._check_setup()

    def _check_setup(self) -> None:
        """The PX4 autopilot plugin's setupComplete checks, and the parameters they would find missing."""
        r = self.report
        p = r.params
        reads = list(PX4_SETUP_PARAMS)
        if p.get("COM_RC_IN_MODE") != 1.0:
            reads += list(RC_MAP_PARAMS)
        r.missing_params = [n for n in reads if n not in p]
        if p.get("SYS_AUTOSTART", 0.0) == 0.0:
            r.setup_incomplete.append("Airframe")
        if any(p.get(n, 0.0) == 0.0 for n in ("CAL_GYRO0_ID", "CAL_ACC0_ID", "CAL_MAG0_ID")):
            r.setup_incomplete.append("Sensors")
        if p.get("COM_RC_IN_MODE") != 1.0 and any(p.get(n, 0.0) == 0.0 for n in RC_MAP_PARAMS):
            r.setup_incomplete.append("Radio")

    def mission(self) -> None:
        self.report.plans[dev.MAV_MISSION_TYPE_MISSION] = PlanManager(self.qgc, dev.MAV_MISSION_TYPE_MISSION
                                                                      ).load_from_vehicle()

    def geofence(self) -> None:
        if self.report.capabilities & dev.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE:
            self.report.plans[dev.MAV_MISSION_TYPE_FENCE] = PlanManager(self.qgc, dev.MAV_MISSION_TYPE_FENCE
                                                                        ).load_from_vehicle()

    def rally_points(self) -> None:
        if self.report.capabilities & dev.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY:
            self.report.plans[dev.MAV_MISSION_TYPE_RALLY] = PlanManager(self.qgc, dev.MAV_MISSION_TYPE_RALLY
                                                                        ).load_from_vehicle()
