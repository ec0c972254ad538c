"""The autopilot process's one thread: a poll loop over the simulator link and the ground-station endpoints.

:class:`AutopilotShell` wires the flight core to the outside world (built by ``autopilot.__main__``):

- the simulator socket (:class:`~autopilot.shell.sim_link.SimLink`): each frame is answered at once,
  with one HIL_ACTUATOR_CONTROLS (the core runs once per new frame); this is the hot path and does
  nothing else per frame;
- the ground-station endpoints (UDP out, UDP server, serial): what arrives is parsed per peer and
  dispatched (:mod:`autopilot.shell.gcs`), at most ``MAX_DATAGRAMS_PER_READ`` datagrams per endpoint
  per iteration, so that ground-station traffic cannot starve the simulator;
- a wall-clock tick every ``tick_interval_s`` (5 ms), checked on every iteration, so that a simulator
  running at ``--speed max`` cannot starve the ground stations: the core's events (MISSION_ITEM_REACHED,
  STATUSTEXT, mode changes), MISSION_CURRENT and EXTENDED_SYS_STATE when they change, the 1 Hz HEARTBEAT
  (and one at once on a mode or arming change), link-loss detection (offboard setpoints, GCS
  heartbeats), the telemetry streams that are due, the protocols' retries and paced replies, the
  simulator's hello and stall reports, serial flushing, peer expiry.

Telemetry is built at its wall-clock rates from one status snapshot per tick (never per frame); the
time fields inside are simulated time. Parameters set over MAVLink are persisted to ``--params``
atomically (:mod:`autopilot.shell.param_file`).
"""

from __future__ import annotations

import contextlib
import logging
import select
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from autopilot.flight.core import AutopilotCore, MissionItemReached, ModeChanged, StatusText
from autopilot.flight.modes import CommandResult, FlightMode, MavSeverity
from autopilot.flight.safety import LinkTimes
from autopilot.hil.records import HilActuatorControls, SimFrame
from autopilot.mission.fence import fence_from_items, rally_from_items, validate_fence_item, validate_rally_item
from autopilot.mission.items import MissionItem, MissionItemError, MissionResult, MissionType
from autopilot.model.params import ParamStore
from autopilot.shell.commands import CommandHandler
from autopilot.shell.endpoints import Endpoint, SerialEndpoint, UdpOutEndpoint, UdpServerEndpoint
from autopilot.shell.gcs import GcsDispatcher, GcsHub
from autopilot.shell.mission_protocol import BROADCAST, ListHandlers, MissionProtocol
from autopilot.shell.param_file import save_params
from autopilot.shell.param_protocol import ParamProtocol
from autopilot.shell.personality import Personality, capabilities
from autopilot.shell.sim_link import SimLink
from autopilot.shell.storage import StoredMission, VehicleStorage
from autopilot.shell.telemetry import MessageFactory, Snapshot

log = logging.getLogger("autopilot")

_SEVERITY_TO_LEVEL = {0: logging.CRITICAL, 1: logging.CRITICAL, 2: logging.CRITICAL, 3: logging.ERROR,
                      4: logging.WARNING, 5: logging.INFO, 6: logging.INFO, 7: logging.DEBUG}
_POLLIN = select.POLLIN | select.POLLPRI


@dataclass(frozen=True, slots=True)
class ShellConfig:
    """Where the autopilot talks (ARCHITECTURE.md, processes and links). Ports already resolved."""

    sysid: int
    compid: int
    sim_address: tuple[str, int]
    outs: tuple[tuple[str, int], ...]
    bind_host: str = "127.0.0.1"
    gcs_port: int | None = None
    """The UDP server port; None = no server."""
    serial: tuple[str, int] | None = None
    params_path: Path | None = None
    storage: VehicleStorage | None = None
    """Where missions are kept across restarts (:mod:`autopilot.shell.storage`); None = not kept."""
    stall_timeout_s: float = 1.0
    tick_interval_s: float = 0.005
    heartbeat_interval_s: float = 1.0
    personality: Personality = Personality.PX4
    """The MAVLink identity (:mod:`autopilot.shell.personality`)."""

    def __post_init__(self) -> None:
        if not 1 <= self.sysid <= 255:
            raise ValueError(f"system id must be 1..255, got {self.sysid}")
        if not 0 < self.compid <= 255:
            raise ValueError(f"component id must be 1..255, got {self.compid}")
        if not 0 < self.tick_interval_s <= 0.1:
            raise ValueError(f"tick_interval_s must be in (0, 0.1], got {self.tick_interval_s}")


FrameHook = Callable[[SimFrame], None]
"""Called with each new frame before the core steps (the scripted start applies timed commands)."""


def _frame_step(core: AutopilotCore, before_step: FrameHook | None) -> Callable[[SimFrame], HilActuatorControls]:
    """What the sim link runs on each new frame: ``before_step(frame)`` (if any), then ``core.step(frame)``."""
    if before_step is None:
        return core.step
    core_step = core.step

    def step(frame: SimFrame) -> HilActuatorControls:
        before_step(frame)
        return core_step(frame)

    return step


def _open_endpoints(config: ShellConfig) -> list[Endpoint]:
    """The ground-station endpoints (UDP outs, the UDP server, serial); on an OSError those opened are closed."""
    endpoints: list[Endpoint] = []
    try:
        for target in config.outs:
            endpoints.append(UdpOutEndpoint(target, config.bind_host))
        if config.gcs_port is not None:
            endpoints.append(UdpServerEndpoint(config.bind_host, config.gcs_port))
        if config.serial is not None:
            endpoints.append(SerialEndpoint(*config.serial))
    except OSError:
        for ep in endpoints:
            ep.close()
        raise
    return endpoints


def _list_handlers(core: AutopilotCore, changed: Callable[[], None],
                   stored: StoredMission) -> dict[int, ListHandlers]:
    """The fence and rally lists of the mission protocol (mission_type 1 and 2), kept by the core's safety stage
    and in the vehicle's storage (fence.json, rally.json). An upload is validated whole (fence_from_items /
    rally_from_items raise MissionItemError: the old list stays)."""
    stage = core.safety.geofence

    def fence_replaced(items: list[MissionItem]) -> None:
        fence = fence_from_items(items)
        stage.set_fence(fence)
        stored.save(items, MissionType.FENCE)
        changed()
        log.info("fence of %d items accepted (%d polygons, %d circles)", len(items), len(fence.polygons),
                 len(fence.circles))

    def rally_replaced(items: list[MissionItem]) -> None:
        stage.set_rally(rally_from_items(items), items)
        stored.save(items, MissionType.RALLY)
        changed()
        log.info("%d rally points accepted", len(items))

    return {MissionType.FENCE: ListHandlers(validate_fence_item, fence_replaced, lambda: stage.fence.items,
                                            lambda: fence_replaced([])),
            MissionType.RALLY: ListHandlers(validate_rally_item, rally_replaced, lambda: stage.rally_items,
                                            lambda: rally_replaced([]))}


def _load_lists(stored: StoredMission, lists: dict[int, ListHandlers]) -> None:
    """The stored fence and rally lists installed at start (before the mission, which is checked against the
    fence); a stored list that does not validate whole is reported and left empty."""
    for mission_type in (MissionType.FENCE, MissionType.RALLY):
        handlers = lists[mission_type]
        items = stored.load(mission_type, handlers.validate_item)
        if not items:
            continue
        try:
            handlers.on_replaced(list(items))
        except MissionItemError as exc:
            stored.unusable(mission_type, str(exc), str(exc))


class AutopilotShell:
    """Everything around the core, driven by :meth:`run` (one thread)."""

    def __init__(self, config: ShellConfig, core: AutopilotCore, store: ParamStore,
                 before_step: FrameHook | None = None, clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config
        self.core = core
        self.store = store
        self._clock = clock
        now = clock()
        self._stop = False
        self.factory = MessageFactory(config.sysid, config.compid, config.personality)

        self.sim = SimLink(config.sim_address, _frame_step(core, before_step), config.sysid, config.compid,
                           self.report, now, stall_timeout_s=config.stall_timeout_s)
        try:
            endpoints = _open_endpoints(config)
        except OSError:
            self.sim.close()
            raise
        self.endpoints = endpoints
        self.hub = GcsHub(config.sysid, config.compid, endpoints, now)

        self.stored_mission = StoredMission(config.storage, self.report)
        lists = _list_handlers(core, self._invalidate, self.stored_mission)
        self.commands = CommandHandler(core, self.factory, self.snapshot, lambda: self.sim.alive(self._clock()))
        self.mission_protocol = MissionProtocol(
            config.sysid, config.compid, self._on_mission_replaced, self._get_mission, self._on_mission_clear,
            self._on_set_current, mission_current=lambda: self.factory.mission_current(self.snapshot()),
            lists=lists, mav=self.factory.mav)
        # AUTOPILOT_VERSION's MISSION_FENCE / MISSION_RALLY bits: true only of the lists stored
        self.factory.capabilities = capabilities(self.mission_protocol.stored_types)
        self.param_protocol = ParamProtocol(store, self._on_param_changed, sysid=config.sysid,
                                            compid=config.compid, mav=self.factory.mav)
        self.dispatcher = GcsDispatcher(self.hub, self.factory, self.commands, core, self.snapshot,
                                        (self.mission_protocol, self.param_protocol), BROADCAST)
        self.dispatcher.on_command = self._invalidate


        self._snap: Snapshot | None = None
        self._snap_key: tuple[int, int] = (-1, -1)
        self._epoch = 0
        _load_lists(self.stored_mission, lists)
        stored = self.stored_mission.load()
        if stored:
            core.set_mission(stored)
        self._next_tick = now
        self._next_heartbeat = now
        self._next_slow = now
        self._last_mission_current: tuple[int, int, int, int] | None = None
        self._last_armed_mode: tuple[bool, Any] | None = None
        self._last_landed_state: int | None = None
        self._busy_s = 0.0
        self._load_window_start = now
        self.load_pct = 0.0
        self._fds: dict[int, Endpoint] = {}
        self._last_fence_status: tuple[int, int] | None = None
        self.iterations = 0
        self.busy_total_s = 0.0
        """Wall-clock seconds spent outside poll() (frames, ground stations, ticks), for the summary."""

    # ---- callbacks ------------------------------------------------------------------------------
    def report(self, severity: int, text: str) -> None:
        """An event for people: stderr log and a STATUSTEXT to every ground station."""
        log.log(_SEVERITY_TO_LEVEL.get(severity, logging.INFO), "%s", text)
        for m in self.factory.statustext(severity, text):
            self.hub.broadcast(m)

    def _invalidate(self) -> None:
        self._epoch += 1

    def _on_mission_replaced(self, items: list[MissionItem]) -> None:
        why = self.core.safety.mission_refusal(self.core.status().home or self.core.origin, items)
        if why is not None:
            raise MissionItemError(MissionResult.DENIED, "mission", why)
        self.core.set_mission(items)
        self._invalidate()
        log.info("mission of %d items accepted", len(items))
        self.stored_mission.save(items)

    def _get_mission(self) -> list[MissionItem]:
        return list(self.core.mission_items)

    def _on_mission_clear(self) -> None:
        self.core.clear_mission()
        self._invalidate()
        log.info("mission cleared")
        self.stored_mission.save([])

    def _on_set_current(self, seq: int) -> CommandResult:
        result = self.core.set_current_item(seq)
        self._invalidate()
        return result

    def _on_param_changed(self, name: str) -> None:
        self._invalidate()
        path = self.config.params_path
        if path is None:
            return
        try:
            save_params(path, self.store, self.config.sysid, self.config.compid)
        except OSError as exc:
            self.report(MavSeverity.ERROR, f"cannot save parameters to {path}: {exc.strerror or exc}")

    # ---- state ----------------------------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """The vehicle status for telemetry, cached until the next frame or command."""
        key = (self.sim.stats.frames, self._epoch)
        if self._snap is None or key != self._snap_key:
            status = self.core.status() if self.sim.has_frames else None
            totals = self.hub.totals()
            dropped = totals.bad_data + totals.signing_rejected  # SYS_STATUS errors_comm and drop rate
            received = totals.messages + dropped
            drop = 100.0 * dropped / received if received else 0.0
            safety = status.safety if status is not None else None
            self._snap = Snapshot(status, self.sim.last_gps, self.sim.alive(self._clock()),
                                  dropped, drop, self.load_pct,
                                  fence=safety.fence if safety is not None else None,
                                  battery_charge_state=int(safety.battery_warning) if safety is not None else 0)
            self._snap_key = key
        return self._snap

    # ---- the loop -------------------------------------------------------------------------------
    def request_stop(self) -> None:
        """Ask :meth:`run` to return (safe from a signal handler)."""
        self._stop = True

    def _register(self, poller: Any) -> None:
        current: dict[int, Endpoint] = {}
        for ep in self.endpoints:
            fd = ep.fileno()
            if fd is not None:
                current[fd] = ep
        for fd in set(self._fds) - set(current):
            with contextlib.suppress(KeyError, ValueError, OSError):
                poller.unregister(fd)
        for fd in set(current) - set(self._fds):
            poller.register(fd, _POLLIN)
        self._fds = current

    def run(self, duration_s: float | None = None) -> None:
        """Serve until :meth:`request_stop` (or ``duration_s`` wall-clock seconds, for tests)."""
        clock = self._clock
        poller = select.poll()
        sim = self.sim
        sim_fd = sim.fileno()
        poller.register(sim_fd, _POLLIN)
        self._register(poller)
        fds = self._fds
        hub = self.hub
        dispatcher = self.dispatcher
        tick_interval = self.config.tick_interval_s
        end = None if duration_s is None else clock() + duration_s
        log.info("autopilot sysid %d (%s personality): simulator %s:%d; endpoints: %s", self.config.sysid,
                 self.config.personality.value, *self.config.sim_address,
                 ", ".join(ep.name for ep in self.endpoints) or "none")
        after_poll = clock()
        while not self._stop:
            before = clock()
            busy = before - after_poll
            self._busy_s += busy
            self.busy_total_s += busy
            wait = self._next_tick - before
            events = poller.poll(0 if wait <= 0.0 else int(wait * 1000.0) + 1)
            now = after_poll = clock()
            self.iterations += 1
            for fd, _ev in events:
                if fd == sim_fd:
                    sim.on_readable(now)
                    continue
                ep = fds.get(fd)
                if ep is None:
                    continue
                for link, msg in hub.receive(ep, now):
                    dispatcher.handle(link, msg, now)
                if ep.fileno() != fd:  # the endpoint closed (a failed serial port): stop polling its old fd
                    with contextlib.suppress(KeyError, ValueError, OSError):
                        poller.unregister(fd)
                    fds.pop(fd, None)
            if now >= self._next_tick:
                self._next_tick = now + tick_interval
                self.tick(now)
                if now >= self._next_slow:
                    self._next_slow = now + 1.0
                    self._register(poller)
                    fds = self._fds
                    if end is not None and now >= end:
                        break

    def tick(self, now: float) -> None:
        """The wall-clock work (see the module docstring)."""
        heartbeat_now = self._flush_events()
        for text in self.stored_mission.errors_due(len(self.hub.links)):  # a damaged storage file, for each GCS
            for m in self.factory.statustext(MavSeverity.ERROR, text):
                self.hub.broadcast(m)
        snap = self.snapshot()
        st = snap.status
        if st is not None:
            mc = (st.mission_seq, st.mission_total, int(st.mission_state), 1 if st.mode is FlightMode.MISSION else 2)
            if mc != self._last_mission_current:
                if self._last_mission_current is not None:
                    self.hub.broadcast(self.factory.mission_current(snap))
                self._last_mission_current = mc
            if st.landed_state != self._last_landed_state:
                if self._last_landed_state is not None:
                    msg = self.factory.extended_sys_state(snap)
                    if msg is not None:
                        self.hub.broadcast(msg)
                self._last_landed_state = st.landed_state
            self._send_fence_status_on_change(snap)
            armed_mode = (st.armed, st.mode)
            if armed_mode != self._last_armed_mode:
                heartbeat_now = heartbeat_now or self._last_armed_mode is not None
                self._last_armed_mode = armed_mode
        if heartbeat_now or now >= self._next_heartbeat:
            self.hub.broadcast(self.factory.heartbeat(snap))
            if heartbeat_now:  # a mode or arming change: QGC checks the next HEARTBEAT (1.3 s), CURRENT_MODE too
                self.hub.broadcast(self.factory.current_mode(snap))
            interval = self.config.heartbeat_interval_s
            nxt = self._next_heartbeat + interval
            self._next_heartbeat = now + interval if heartbeat_now or nxt <= now else nxt
        built: dict[int, Any] = {}
        factory = self.factory
        for link in list(self.hub.links.values()):
            sched = link.schedule
            if now < sched.next_due_s:
                continue
            for msg_id in sched.due(now):
                if msg_id in built:
                    msg = built[msg_id]
                else:
                    try:
                        msg = factory.build(msg_id, snap)
                    except Exception:
                        log.exception("cannot build telemetry message %d", msg_id)
                        msg = None
                    built[msg_id] = msg
                if msg is not None:
                    link.send(msg)
        self.dispatcher.poll(now)
        self._link_loss(now)
        self.sim.poll(now)
        for ep in self.endpoints:
            ep.poll(now)
        if now - self._load_window_start >= 1.0:
            self.load_pct = min(100.0, 100.0 * self._busy_s / (now - self._load_window_start))
            self._busy_s = 0.0
            self._load_window_start = now
            self.hub.expire(now)

    def _link_loss(self, now: float) -> None:
        """The wall-clock link times (ARCHITECTURE.md "Time": ground-station link-loss detection is wall clock):
        the offboard setpoint stream (COM_OF_LOSS_T), and for the failsafes the quiet time of the GCS heartbeats
        (type GCS only) and of the simulator frames."""
        last_sp = self.dispatcher.last_offboard_s
        if last_sp is not None and now - last_sp > self.store.get("COM_OF_LOSS_T"):
            self.dispatcher.last_offboard_s = None
            log.info("offboard setpoints stopped %.1f s ago", now - last_sp)
            self.core.offboard_link_lost()
            self._invalidate()
        last_hb = self.hub.last_gcs_heartbeat_s
        sim_quiet = self.sim.quiet_for_s(now) if self.sim.has_frames else 0.0
        self.core.safety.set_links(LinkTimes(
            gcs_quiet_s=None if last_hb is None else now - last_hb, sim_quiet_s=sim_quiet))
        if sim_quiet > self.store.get("COM_SIMLNK_T"):
            self.core.poll_safety()  # no frames step the failsafes now: run them here
            self._invalidate()

    def _send_fence_status_on_change(self, snap: Snapshot) -> None:
        """FENCE_STATUS at once when a breach starts or ends (the 1 Hz stream would be up to a second late)."""
        fence = snap.fence
        fs = (fence.breach_status, fence.breach_count) if fence is not None else None
        if fs != self._last_fence_status:
            msg = self.factory.fence_status(snap)
            if msg is not None and self._last_fence_status is not None:
                self.hub.broadcast(msg)
            self._last_fence_status = fs

    def _flush_events(self) -> bool:
        """Broadcast the core's events; True if a HEARTBEAT should go out now (mode change)."""
        heartbeat = False
        for ev in self.core.pop_events():
            self._invalidate()
            if isinstance(ev, MissionItemReached):
                self.hub.broadcast(self.factory.mission_item_reached(ev.seq))
                log.info("mission item %d reached", ev.seq)
            elif isinstance(ev, StatusText):
                self.report(ev.severity, ev.text)
            elif isinstance(ev, ModeChanged):
                heartbeat = True
                log.info("mode %s", ev.mode.name)
        return heartbeat

    def close(self) -> None:
        self.sim.close()
        for ep in self.endpoints:
            ep.close()
