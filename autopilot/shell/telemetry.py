"""What the vehicle tells ground stations: the MAVLink messages and their wall-clock stream rates.

:class:`MessageFactory` builds each message from a :class:`Snapshot` (the flight core's
:class:`~autopilot.flight.core.VehicleStatus` plus what only the shell knows: the last HIL_GPS, whether the
simulator link is alive, link error counters). SI units inside, MAVLink units (degE7, mm, cm/s, cdeg)
only here. Every ``time_boot_ms``/``time_usec`` is simulated time: the last frame's ``time_usec``
(ARCHITECTURE.md, Time).

:class:`StreamSchedule` holds one link's stream intervals (wall clock) and says which messages are due.
Defaults (MAVLINK_REQUIREMENTS.md section 2): ATTITUDE 20 Hz; ATTITUDE_QUATERNION, GLOBAL_POSITION_INT,
LOCAL_POSITION_NED 10 Hz; VFR_HUD 4 Hz; EXTENDED_SYS_STATE 2 Hz; SYS_STATUS, GPS_RAW_INT,
BATTERY_STATUS, MISSION_CURRENT, SERVO_OUTPUT_RAW 1 Hz; FENCE_STATUS 1 Hz (only while a fence or limit is
set; the loop also sends it at once when the breach state changes); HOME_POSITION 0.5 Hz. HEARTBEAT is not a stream:
the loop sends it at 1 Hz whatever the rates. ``MAV_CMD_SET_MESSAGE_INTERVAL`` changes one message on
one link (-1 disables, 0 restores the default); ``REQUEST_DATA_STREAM`` (ArduPilot's legacy groups,
which MAVProxy sends) is mapped onto the same intervals by :data:`DATA_STREAM_GROUPS`. Messages that
are only sent on request (AUTOPILOT_VERSION, PROTOCOL_VERSION) are in :data:`ON_REQUEST`.

The identity (HEARTBEAT.autopilot, AUTOPILOT_VERSION's versions and capability bits, the standard-modes
messages AVAILABLE_MODES and CURRENT_MODE) follows the vehicle's :class:`~autopilot.shell.personality.
Personality` (``px4`` by default); see :mod:`autopilot.shell.personality`. CURRENT_MODE is streamed at 1 Hz
(and sent by the loop with the HEARTBEAT on every mode change); AVAILABLE_MODES only on request, by index.
"""

from __future__ import annotations

import hashlib
import math
import struct
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import common as mavlink2

from autopilot.estimation.reporting import sys_status_sensors
from autopilot.flight.failsafe import FailsafeAction
from autopilot.flight.modes import FlightMode, MissionState, px4_custom_mode
from autopilot.hil.records import HilGps
from autopilot.model.frames import euler_from_quat, ned_from_geodetic
from autopilot.shell import telemetry_estimator as tel_est
from autopilot.shell.personality import (
    AVAILABLE_MODES,
    MSG_ID_AVAILABLE_MODES,
    MSG_ID_CURRENT_MODE,
    Personality,
    available_modes_message,
    capabilities,
    current_mode_message,
    flight_custom_version,
    os_custom_version,
)

if TYPE_CHECKING:
    from autopilot.flight.core import VehicleStatus
    from autopilot.flight.geofence import FenceStatus

m2 = mavlink2

MSG_ID_PROTOCOL_VERSION = 300
POSITION_TARGET_TYPE_MASK = 0
"""POSITION_TARGET_LOCAL_NED.type_mask: every field (position, velocity, acceleration, yaw, yaw rate) is set."""

# MAV_SYS_STATUS_SENSOR bits
_S = m2
SENSORS_PRESENT = (
    _S.MAV_SYS_STATUS_SENSOR_3D_GYRO | _S.MAV_SYS_STATUS_SENSOR_3D_ACCEL | _S.MAV_SYS_STATUS_SENSOR_3D_MAG
    | _S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | _S.MAV_SYS_STATUS_SENSOR_GPS
    | _S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | _S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | _S.MAV_SYS_STATUS_SENSOR_YAW_POSITION | _S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | _S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | _S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | _S.MAV_SYS_STATUS_AHRS | _S.MAV_SYS_STATUS_SENSOR_BATTERY | _S.MAV_SYS_STATUS_PREARM_CHECK
)
_IMU_BITS = (_S.MAV_SYS_STATUS_SENSOR_3D_GYRO | _S.MAV_SYS_STATUS_SENSOR_3D_ACCEL | _S.MAV_SYS_STATUS_SENSOR_3D_MAG
             | _S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | _S.MAV_SYS_STATUS_AHRS)
_CONTROL_BITS = (_S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | _S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
                 | _S.MAV_SYS_STATUS_SENSOR_YAW_POSITION | _S.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
                 | _S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | _S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)

_EST_BITS = (_S.MAV_SYS_STATUS_SENSOR_GPS | _S.MAV_SYS_STATUS_AHRS | _S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
             | _S.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL)
"""The SYS_STATUS bits that follow the EKF when the vehicle flies on it."""

# ---- streams ----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class StreamSpec:
    msg_id: int
    name: str
    default_interval_s: float | None
    """None: not streamed by default (may be enabled with SET_MESSAGE_INTERVAL)."""


STREAMS: tuple[StreamSpec, ...] = (
    StreamSpec(m2.MAVLINK_MSG_ID_ATTITUDE, "ATTITUDE", 0.05),
    StreamSpec(m2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, "ATTITUDE_QUATERNION", 0.1),
    StreamSpec(m2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, "GLOBAL_POSITION_INT", 0.1),
    StreamSpec(m2.MAVLINK_MSG_ID_LOCAL_POSITION_NED, "LOCAL_POSITION_NED", 0.1),
    StreamSpec(m2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, "POSITION_TARGET_LOCAL_NED", 0.1),
    StreamSpec(m2.MAVLINK_MSG_ID_VFR_HUD, "VFR_HUD", 0.25),
    StreamSpec(m2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, "EXTENDED_SYS_STATE", 0.5),
    StreamSpec(m2.MAVLINK_MSG_ID_SYS_STATUS, "SYS_STATUS", 1.0),
    StreamSpec(m2.MAVLINK_MSG_ID_GPS_RAW_INT, "GPS_RAW_INT", 1.0),
    StreamSpec(m2.MAVLINK_MSG_ID_BATTERY_STATUS, "BATTERY_STATUS", 1.0),
    StreamSpec(m2.MAVLINK_MSG_ID_MISSION_CURRENT, "MISSION_CURRENT", 1.0),
    StreamSpec(m2.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, "SERVO_OUTPUT_RAW", 1.0),
    StreamSpec(m2.MAVLINK_MSG_ID_FENCE_STATUS, "FENCE_STATUS", 1.0),
    StreamSpec(m2.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION", 2.0),
    StreamSpec(MSG_ID_CURRENT_MODE, "CURRENT_MODE", 1.0),
    StreamSpec(m2.MAVLINK_MSG_ID_SYSTEM_TIME, "SYSTEM_TIME", None),
    StreamSpec(tel_est.MSG_ID_ESTIMATOR_STATUS, "ESTIMATOR_STATUS", 1.0),
    StreamSpec(tel_est.MSG_ID_EKF_STATUS_REPORT, "EKF_STATUS_REPORT", 1.0),
    StreamSpec(tel_est.MSG_ID_ODOMETRY, "ODOMETRY", 0.1),
)
STREAM_BY_ID: dict[int, StreamSpec] = {s.msg_id: s for s in STREAMS}

ON_REQUEST: frozenset[int] = frozenset(
    {m2.MAVLINK_MSG_ID_HEARTBEAT, m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION, MSG_ID_PROTOCOL_VERSION, MSG_ID_AVAILABLE_MODES}
)
"""Messages sent only when asked for (REQUEST_MESSAGE); HEARTBEAT also goes out at 1 Hz regardless."""

DATA_STREAM_GROUPS: dict[int, tuple[int, ...]] = {
    m2.MAV_DATA_STREAM_RAW_SENSORS: (m2.MAVLINK_MSG_ID_GPS_RAW_INT,),
    m2.MAV_DATA_STREAM_EXTENDED_STATUS: (m2.MAVLINK_MSG_ID_SYS_STATUS, m2.MAVLINK_MSG_ID_MISSION_CURRENT,
                                         m2.MAVLINK_MSG_ID_GPS_RAW_INT, m2.MAVLINK_MSG_ID_BATTERY_STATUS,
                                         m2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE),
    m2.MAV_DATA_STREAM_RC_CHANNELS: (m2.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,),
    m2.MAV_DATA_STREAM_POSITION: (m2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, m2.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
    m2.MAV_DATA_STREAM_EXTRA1: (m2.MAVLINK_MSG_ID_ATTITUDE, m2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION),
    m2.MAV_DATA_STREAM_EXTRA2: (m2.MAVLINK_MSG_ID_VFR_HUD,),
}
"""ArduPilot's REQUEST_DATA_STREAM groups (GCS_MAVLink ``STREAM_*``), for the messages we stream."""

_ALL_STREAMS_GROUP = m2.MAV_DATA_STREAM_ALL


def data_stream_messages(stream_id: int) -> tuple[int, ...]:
    """The message ids a REQUEST_DATA_STREAM group covers (ALL = every group); () for unknown groups."""
    if stream_id == _ALL_STREAMS_GROUP:
        ids: list[int] = []
        for group in DATA_STREAM_GROUPS.values():
            ids.extend(i for i in group if i not in ids)
        return tuple(ids)
    return DATA_STREAM_GROUPS.get(stream_id, ())


class StreamSchedule:
    """One link's stream intervals and due times (wall-clock seconds)."""

    def __init__(self, now: float, streams: Iterable[StreamSpec] = STREAMS) -> None:
        self._specs = {s.msg_id: s for s in streams}
        self._interval: dict[int, float | None] = {i: s.default_interval_s for i, s in self._specs.items()}
        self._next: dict[int, float] = {}
        for k, (i, iv) in enumerate(self._interval.items()):
            if iv is not None:
                self._next[i] = now + 0.003 * k  # staggered so a tick does not build everything at once
        self.next_due_s = min(self._next.values(), default=math.inf)

    def knows(self, msg_id: int) -> bool:
        return msg_id in self._specs

    def interval_s(self, msg_id: int) -> float | None:
        """The current interval, None when disabled; KeyError for a message that is not a stream."""
        return self._interval[msg_id]

    def set_interval_us(self, msg_id: int, interval_us: float, now: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics: -1 disables, 0 restores the default, > 0 sets it (µs).

        Returns False for a message that is not a stream here (the command is then DENIED).
        """
        spec = self._specs.get(msg_id)
        if spec is None or not math.isfinite(interval_us):
            return False
        if interval_us < 0:
            iv: float | None = None
        elif interval_us == 0:
            iv = spec.default_interval_s
        else:
            iv = max(interval_us * 1e-6, 0.001)
        self._set(msg_id, iv, now)
        return True

    def set_rate_hz(self, msg_id: int, rate_hz: float | None, now: float) -> None:
        """Set a stream by rate (REQUEST_DATA_STREAM): None or <= 0 disables."""
        if msg_id in self._specs:
            self._set(msg_id, None if rate_hz is None or rate_hz <= 0 else 1.0 / rate_hz, now)

    def _set(self, msg_id: int, iv: float | None, now: float) -> None:
        self._interval[msg_id] = iv
        if iv is None:
            self._next.pop(msg_id, None)
        else:
            self._next[msg_id] = min(self._next.get(msg_id, now), now + iv)
        self.next_due_s = min(self._next.values(), default=math.inf)

    def due(self, now: float) -> list[int]:
        """The message ids due at ``now``; their next due times advance by their interval."""
        if now < self.next_due_s:
            return []
        out: list[int] = []
        for msg_id, t in self._next.items():
            if t <= now:
                out.append(msg_id)
                iv = self._interval[msg_id]
                assert iv is not None
                nxt = t + iv
                self._next[msg_id] = nxt if nxt > now else now + iv  # no bursts after a pause
        self.next_due_s = min(self._next.values(), default=math.inf)
        return out


def _follow_estimator(st: VehicleStatus, present: int, enabled: int, health: int, sim_alive: bool) -> tuple[int, int,
                                                                                                         int]:
    """SYS_STATUS bits on the EKF (PX4's SYS_STATUS stream): GPS present, enabled and healthy only while it is
    fused; AHRS and attitude stabilisation healthy while the attitude is valid, XY position control while the
    horizontal position is."""
    est_present, _, est_health = sys_status_sensors(st.estimator)
    gps = _S.MAV_SYS_STATUS_SENSOR_GPS
    if not est_present & gps:
        present &= ~gps
        enabled &= ~gps
    health &= ~_EST_BITS
    if sim_alive:
        health |= est_health & _EST_BITS
    return present, enabled, health


# ---- the messages -----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Snapshot:
    """Everything telemetry is built from, taken once per loop tick."""

    status: VehicleStatus | None
    """None before the first simulator frame."""
    gps: HilGps | None
    sim_alive: bool
    errors_comm: int = 0
    drop_rate_comm_pct: float = 0.0
    load_pct: float = 0.0
    fence: FenceStatus | None = None
    """FENCE_STATUS and the SYS_STATUS geofence bits; None: no geofence stage."""
    battery_charge_state: int = m2.MAV_BATTERY_CHARGE_STATE_UNDEFINED
    """BATTERY_STATUS.charge_state (MAV_BATTERY_CHARGE_STATE: the failsafe's battery warning level)."""


def _int(value: float, lo: int, hi: int, default: int = 0) -> int:
    """Round to an int clamped into [lo, hi]; non-finite -> ``default``."""
    if not math.isfinite(value):
        return default
    v = int(round(value))
    return lo if v < lo else hi if v > hi else v


_I16 = (-32768, 32767)
_I32 = (-(2**31), 2**31 - 1)
_U16 = (0, 65535)


def _e7(deg: float) -> int:
    return _int(deg * 1e7, *_I32)


def _mm(m: float) -> int:
    return _int(m * 1000.0, *_I32)


def _cm_s(v: float) -> int:
    return _int(v * 100.0, *_I16)


def _heading_cdeg(rad: float) -> int:
    if not math.isfinite(rad):
        return 65535
    return _int(math.degrees(rad) % 360.0 * 100.0, 0, 35999)


def autopilot_uid(sysid: int) -> int:
    """A stable, nonzero 64-bit uid for AUTOPILOT_VERSION (per system id)."""
    uid = int.from_bytes(hashlib.sha256(f"quadpilot-sysid-{sysid}".encode()).digest()[:8], "little")
    return uid or 1


class _ProtocolVersionMessage(mavlink2.MAVLink_message):
    """PROTOCOL_VERSION (300), which pymavlink 2.4.50 does not generate (QGC asks for it)."""

    id = MSG_ID_PROTOCOL_VERSION
    msgname = "PROTOCOL_VERSION"
    fieldnames = ["version", "min_version", "max_version", "spec_version_hash", "library_version_hash"]
    ordered_fieldnames = fieldnames
    fieldtypes = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
    orders = [0, 1, 2, 3, 4]
    lengths = [1, 1, 1, 8, 8]
    array_lengths = [0, 0, 0, 8, 8]
    crc_extra = 217
    unpacker = struct.Struct("<HHH8B8B")
    instance_field = None
    instance_offset = -1

    def __init__(self, version: int, min_version: int, max_version: int) -> None:
        mavlink2.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self.version = version
        self.min_version = min_version
        self.max_version = max_version
        self.spec_version_hash = [0] * 8
        self.library_version_hash = [0] * 8

    def pack(self, mav: mavlink2.MAVLink, force_mavlink1: bool = False) -> bytes:
        return self._pack(mav, self.crc_extra, self.unpacker.pack(
            self.version, self.min_version, self.max_version, *self.spec_version_hash, *self.library_version_hash),
            force_mavlink1=force_mavlink1)


STATUSTEXT_CHUNK_LEN = 50


class MessageFactory:
    """Builds the vehicle's MAVLink messages (unpacked; each link packs them with its own sequence)."""

    def __init__(self, sysid: int, compid: int, personality: Personality = Personality.PX4,
                 stored_mission_types: frozenset[int] = frozenset({m2.MAV_MISSION_TYPE_MISSION})) -> None:
        self.sysid = sysid
        self.compid = compid
        self.personality = personality
        self._mav = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self._statustext_id = 0
        self.uid = autopilot_uid(sysid)
        self.flight_sw_version = personality.flight_sw_version
        self.capabilities = capabilities(stored_mission_types)
        """AUTOPILOT_VERSION.capabilities (fence/rally bits from the mission list types that are stored)."""
        self._builders = {
            m2.MAVLINK_MSG_ID_HEARTBEAT: self.heartbeat,
            m2.MAVLINK_MSG_ID_SYS_STATUS: self.sys_status,
            m2.MAVLINK_MSG_ID_GPS_RAW_INT: self.gps_raw_int,
            m2.MAVLINK_MSG_ID_ATTITUDE: self.attitude,
            m2.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: self.attitude_quaternion,
            m2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.global_position_int,
            m2.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.local_position_ned,
            m2.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: self.position_target_local_ned,
            m2.MAVLINK_MSG_ID_VFR_HUD: self.vfr_hud,
            m2.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: self.extended_sys_state,
            m2.MAVLINK_MSG_ID_BATTERY_STATUS: self.battery_status,
            m2.MAVLINK_MSG_ID_MISSION_CURRENT: self.mission_current,
            m2.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self.servo_output_raw,
            m2.MAVLINK_MSG_ID_FENCE_STATUS: self.fence_status,
            m2.MAVLINK_MSG_ID_HOME_POSITION: self.home_position,
            m2.MAVLINK_MSG_ID_SYSTEM_TIME: self.system_time,
            m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION: lambda _s: self.autopilot_version(),
            MSG_ID_PROTOCOL_VERSION: lambda _s: self.protocol_version(),
            MSG_ID_CURRENT_MODE: self.current_mode,
            tel_est.MSG_ID_ESTIMATOR_STATUS: lambda s: None if s.status is None else tel_est.estimator_status(
                self._mav, s.status),
            tel_est.MSG_ID_EKF_STATUS_REPORT: lambda s: None if s.status is None else tel_est.ekf_status(s.status),
            tel_est.MSG_ID_ODOMETRY: lambda s: None if s.status is None else tel_est.odometry(self._mav, s.status),
        }

    @property
    def mav(self) -> mavlink2.MAVLink:
        """The MAVLink object used to build messages (never writes; the links pack)."""
        return self._mav

    def can_build(self, msg_id: int) -> bool:
        """True for every message this vehicle sends (on request: AVAILABLE_MODES, by index)."""
        return msg_id in self._builders or msg_id == MSG_ID_AVAILABLE_MODES

    def build(self, msg_id: int, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        """The message ``msg_id`` now, or None if it cannot be sent yet (e.g. no position before the
        first frame, no HOME_POSITION before home is set). KeyError for an id we never send."""
        return self._builders[msg_id](snap)

    def build_requested(self, msg_id: int, param2: float, snap: Snapshot) -> list[mavlink2.MAVLink_message]:
        """What REQUEST_MESSAGE(``msg_id``, param2) answers: :meth:`build`'s message, except for AVAILABLE_MODES,
        where param2 is the 1-based mode index and 0 asks for every mode (MAVLink standard modes protocol).
        An empty list when there is nothing to send now (or the index is out of range); KeyError for an id we
        never send."""
        if msg_id == MSG_ID_AVAILABLE_MODES:
            if math.isnan(param2) or param2 != int(param2):
                return []
            if int(param2) == 0:
                return [m for k in range(1, len(AVAILABLE_MODES) + 1) if (m := available_modes_message(k)) is not None]
            one = available_modes_message(int(param2))
            return [] if one is None else [one]
        msg = self.build(msg_id, snap)
        return [] if msg is None else [msg]

    # ---- identity and state -------------------------------------------------------------------
    def heartbeat(self, snap: Snapshot) -> mavlink2.MAVLink_message:
        st = snap.status
        mode = st.mode if st is not None else FlightMode.READY
        armed = st.armed if st is not None else False
        base = (m2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | m2.MAV_MODE_FLAG_STABILIZE_ENABLED
                | m2.MAV_MODE_FLAG_GUIDED_ENABLED)
        if mode.is_auto or mode is FlightMode.HOLD:
            base |= m2.MAV_MODE_FLAG_AUTO_ENABLED
        if armed:
            base |= m2.MAV_MODE_FLAG_SAFETY_ARMED
        state = m2.MAV_STATE_ACTIVE if armed else m2.MAV_STATE_STANDBY
        safety = st.safety if st is not None else None
        if armed and (not snap.sim_alive or (safety is not None and safety.action >= FailsafeAction.HOLD)):
            state = m2.MAV_STATE_CRITICAL  # a failsafe in progress (as PX4 reports it)
        return self._mav.heartbeat_encode(m2.MAV_TYPE_QUADROTOR, self.personality.mav_autopilot, base,
                                          px4_custom_mode(mode), state)

    def current_mode(self, snap: Snapshot) -> mavlink2.MAVLink_message:
        st = snap.status
        return current_mode_message(st.mode if st is not None else FlightMode.READY)

    def autopilot_version(self) -> mavlink2.MAVLink_message:
        """See :mod:`autopilot.shell.personality` for what each field says."""
        return self._mav.autopilot_version_encode(
            self.capabilities, self.flight_sw_version, 0, 0, 0, flight_custom_version(), [0] * 8,
            os_custom_version(), 0, 0, self.uid)

    def protocol_version(self) -> mavlink2.MAVLink_message:
        return _ProtocolVersionMessage(200, 100, 200)

    def sys_status(self, snap: Snapshot) -> mavlink2.MAVLink_message:
        st = snap.status
        # MAV_SYS_STATUS_GEOFENCE: present with a fence or limit, enabled per DO_FENCE_ENABLE, healthy unless
        # breached (MAVProxy's fence module reads a clear health bit as a breach, so it is set without a fence).
        fence = snap.fence
        present = SENSORS_PRESENT
        health = _S.MAV_SYS_STATUS_GEOFENCE
        enabled = SENSORS_PRESENT & ~_CONTROL_BITS
        if fence is not None and fence.present:
            present |= _S.MAV_SYS_STATUS_GEOFENCE
            if fence.enabled:
                enabled |= _S.MAV_SYS_STATUS_GEOFENCE
            if fence.breach_status:
                health &= ~_S.MAV_SYS_STATUS_GEOFENCE
        if snap.sim_alive:
            health |= _IMU_BITS | _S.MAV_SYS_STATUS_SENSOR_BATTERY | _CONTROL_BITS
        voltage_mv, current_ca, remaining = 0, -1, -1
        if st is not None:
            if st.ekf_in_use:
                present, enabled, health = _follow_estimator(st, present, enabled, health, snap.sim_alive)
            elif st.gps_ok:
                health |= _S.MAV_SYS_STATUS_SENSOR_GPS
            if st.arming_ok and snap.sim_alive:
                health |= _S.MAV_SYS_STATUS_PREARM_CHECK
            if st.armed:
                enabled |= _CONTROL_BITS
            voltage_mv = _int(st.battery_voltage_v * 1000.0, 0, 65534)
            current_ca = _int(st.battery_current_a * 100.0, -1, 32767, default=-1)
            remaining = _int(st.battery_remaining_pct, -1, 100, default=-1)
        return self._mav.sys_status_encode(
            present, enabled, health, _int(snap.load_pct * 10.0, 0, 1000), voltage_mv, current_ca,
            remaining, _int(snap.drop_rate_comm_pct * 100.0, 0, 10000), _int(snap.errors_comm, 0, 65535), 0, 0, 0, 0)

    def battery_status(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        if st is None:
            return None
        voltages = [65535] * 10
        voltages[0] = _int(st.battery_voltage_v * 1000.0, 0, 65534)
        return self._mav.battery_status_encode(
            0, m2.MAV_BATTERY_FUNCTION_ALL, m2.MAV_BATTERY_TYPE_LIPO, 32767, voltages,
            _int(st.battery_current_a * 100.0, -1, 32767, default=-1), -1, -1,
            _int(st.battery_remaining_pct, -1, 100, default=-1), 0, snap.battery_charge_state)

    def fence_status(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        """FENCE_STATUS (162): only while a fence or a GF_MAX_* limit is set (else None: not sent)."""
        fence = snap.fence
        if fence is None or not fence.present:
            return None
        return self._mav.fence_status_encode(fence.breach_status, _int(fence.breach_count, 0, 65535),
                                             int(fence.breach_type), _int(fence.breach_time_ms, 0, 2**32 - 1),
                                             m2.FENCE_MITIGATE_UNKNOWN)

    def gps_raw_int(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        g = snap.gps
        st = snap.status
        if g is None:
            if st is None:
                return None
            return self._mav.gps_raw_int_encode(st.time_usec, m2.GPS_FIX_TYPE_NO_FIX, 0, 0, 0, 65535, 65535,
                                                65535, 65535, 0)
        t = st.time_usec if st is not None else g.time_usec
        return self._mav.gps_raw_int_encode(
            t, g.fix_type, g.lat, g.lon, g.alt, _int(g.eph, *_U16), _int(g.epv, *_U16), _int(g.vel, *_U16),
            _int(g.cog, *_U16), g.satellites_visible, 0, _int(g.eph * 10.0, 0, 2**32 - 1),
            _int(g.epv * 10.0, 0, 2**32 - 1))

    def attitude(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        if st is None:
            return None
        roll, pitch, yaw = euler_from_quat(st.q_ned_frd)
        p, q, r = st.rate_frd_rad_s
        return self._mav.attitude_encode(st.time_usec // 1000 & 0xFFFFFFFF, roll, pitch, yaw, p, q, r)

    def attitude_quaternion(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        if st is None:
            return None
        w, x, y, z = st.q_ned_frd
        p, q, r = st.rate_frd_rad_s
        return self._mav.attitude_quaternion_encode(st.time_usec // 1000 & 0xFFFFFFFF, w, x, y, z, p, q, r,
                                                    [0.0, 0.0, 0.0, 0.0])

    def global_position_int(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        if st is None:
            return None
        vn, ve, vd = st.vel_ned_m_s
        return self._mav.global_position_int_encode(
            st.time_usec // 1000 & 0xFFFFFFFF, _e7(st.lat_deg), _e7(st.lon_deg), _mm(st.alt_amsl_m),
            _mm(st.alt_rel_m), _cm_s(vn), _cm_s(ve), _cm_s(vd), _heading_cdeg(st.heading_rad))

    def local_position_ned(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        if st is None:
            return None
        x, y, z = st.pos_ned_m
        vx, vy, vz = st.vel_ned_m_s
        return self._mav.local_position_ned_encode(st.time_usec // 1000 & 0xFFFFFFFF, x, y, z, vx, vy, vz)

    def position_target_local_ned(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        """The guidance setpoint the controller follows (position, velocity, acceleration, yaw), as PX4
        streams it; nothing while the vehicle is on the ground or disarmed (no setpoint)."""
        st = snap.status
        if st is None or st.setpoint is None:
            return None
        sp = st.setpoint
        x, y, z = sp.pos_ned_m
        vx, vy, vz = sp.vel_ned_m_s
        ax, ay, az = sp.acc_ned_m_s2
        return self._mav.position_target_local_ned_encode(
            st.time_usec // 1000 & 0xFFFFFFFF, m2.MAV_FRAME_LOCAL_NED, POSITION_TARGET_TYPE_MASK,
            x, y, z, vx, vy, vz, ax, ay, az, sp.yaw_rad, sp.yaw_rate_rad_s)

    def vfr_hud(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        if st is None:
            return None
        vn, ve, vd = st.vel_ned_m_s
        ground_speed = math.hypot(vn, ve)
        throttle = sum(st.motor_commands) / 4.0 * 100.0
        heading = _int(math.degrees(st.heading_rad) % 360.0, 0, 359)
        return self._mav.vfr_hud_encode(ground_speed, ground_speed, heading, _int(throttle, 0, 100),
                                        st.alt_amsl_m, -vd)

    def extended_sys_state(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        landed = int(st.landed_state) if st is not None else m2.MAV_LANDED_STATE_UNDEFINED
        return self._mav.extended_sys_state_encode(m2.MAV_VTOL_STATE_UNDEFINED, landed)

    def mission_current(self, snap: Snapshot) -> mavlink2.MAVLink_message:
        st = snap.status
        if st is None:
            return self._mav.mission_current_encode(0, 0, int(MissionState.NO_MISSION), 0)
        mission_mode = 1 if st.mode is FlightMode.MISSION else 2
        return self._mav.mission_current_encode(_int(st.mission_seq, *_U16), _int(st.mission_total, *_U16),
                                                int(st.mission_state), mission_mode)

    def servo_output_raw(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        if st is None:
            return None
        pwm = [_int(1000.0 + 1000.0 * u, 1000, 2000) if st.armed else 0 for u in st.motor_commands]
        return self._mav.servo_output_raw_encode(st.time_usec & 0xFFFFFFFF, 0, *pwm, 0, 0, 0, 0)

    def home_position(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        if st is None or st.home is None:
            return None
        home = st.home
        if st.home_ned_m is not None:
            hx, hy, hz = st.home_ned_m
        else:  # home in the local frame: the vehicle's position minus its offset from home
            dn, de, dd = ned_from_geodetic(home, st.lat_deg, st.lon_deg, st.alt_amsl_m)
            px, py, pz = st.pos_ned_m
            hx, hy, hz = px - dn, py - de, pz - dd
        return self._mav.home_position_encode(_e7(home.lat_deg), _e7(home.lon_deg), _mm(home.alt_m), hx, hy, hz,
                                              [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, st.time_usec)

    def system_time(self, snap: Snapshot) -> mavlink2.MAVLink_message | None:
        st = snap.status
        if st is None:
            return None
        return self._mav.system_time_encode(0, st.time_usec // 1000 & 0xFFFFFFFF)

    # ---- events ---------------------------------------------------------------------------------
    def mission_item_reached(self, seq: int) -> mavlink2.MAVLink_message:
        return self._mav.mission_item_reached_encode(_int(seq, *_U16))

    def statustext(self, severity: int, text: str) -> list[mavlink2.MAVLink_message]:
        """STATUSTEXT; a text longer than 50 characters goes out in chunks (``id``/``chunk_seq``)."""
        data = text.encode("ascii", errors="replace")
        if len(data) <= STATUSTEXT_CHUNK_LEN:
            return [self._mav.statustext_encode(severity, data, 0, 0)]
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = [data[i:i + STATUSTEXT_CHUNK_LEN] for i in range(0, len(data), STATUSTEXT_CHUNK_LEN)]
        if len(chunks[-1]) == STATUSTEXT_CHUNK_LEN:
            chunks.append(b"")  # a NUL marks the last chunk
        return [self._mav.statustext_encode(severity, c, self._statustext_id, k) for k, c in enumerate(chunks[:256])]

    def command_ack(self, command: int, result: int, target_system: int, target_component: int
                    ) -> mavlink2.MAVLink_message:
        return self._mav.command_ack_encode(command, result, 0, 0, target_system, target_component)
