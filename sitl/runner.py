"""The in-process runner: an autopilot flown against the plant without sockets, through the same frames as UDP.

:class:`Runner` does, per frame, exactly what the lockstep server (:mod:`sitl.lockstep`) and the autopilot's
simulator link (:mod:`autopilot.shell.sim_link`) do between them, in the same order, minus the sockets, with the
same protocol object (:mod:`autopilot.hil.lockstep`: ``SimSide`` for the frames and the reset flag,
``AutopilotSide`` for the replies):

  1. ``readings = plant.sensors()`` (once per frame: it advances the noise state), ``state = plant.state``;
  2. with ``codec=True`` (default), the datagram the server sends: HIL_SENSOR + HIL_STATE_QUATERNION
     (+ HIL_GPS when a fix is due), encoded by :mod:`autopilot.hil.codec` from :mod:`sitl.hil_frames`' field
     values exactly as the server encodes them, and decoded again, as the autopilot receives it; with
     ``codec=False``, ``build_frame(state, readings, home, reset)`` (:mod:`sitl.hil_frames`: the same records);
  3. ``autopilot.step(frame)``; the reply's ``time_usec`` is forced to the frame's and ``flags`` gets the
     lockstep bit (as the sim link does), and with ``codec=True`` it is encoded and decoded again (the
     controls become float32 as on the wire);
  4. the per-frame log row (:mod:`sitl.framelog`: the state and readings the frame carried, the commands
     answered) when a log is open;
  5. ``plant.step(controls[0:4], armed, frame period)``; non-finite commands are read as 0 (motor stopped),
     as the server does.

The run ends once the plant's time reaches the end time (``--max-time`` semantics: the frame that reaches it
is the last one stepped), or after the frame for which ``stop`` returns True. Randomness: the seed becomes
``numpy.random.default_rng(seed)`` handed to the :class:`~sitl.physics.plant.Plant`, as ``python -m sitl --seed S``
does, so a flight with the same seed and the same inputs at the same simulated times gives the same log,
bit for bit, in-process and over UDP.

:func:`run_in_process` flies the whole flight core (:class:`autopilot.flight.core.AutopilotCore`) with an optional
mission file and a script of timed commands, as ``python -m autopilot`` would against ``python -m sitl``.

Pure: no sockets, clocks or threads (the log file is the only I/O, and only when asked for).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from autopilot.flight.core import AutopilotCore
from autopilot.flight.param_table import make_param_store
from autopilot.flight.script import ScriptedStart, load_script
from autopilot.hil.codec import DecodeStats, decode, decode_frame
from autopilot.hil.lockstep import SIM_COMPID, SIM_SYSID, AutopilotSide, SimSide, plant_commands, stamp_reply
from autopilot.hil.records import HilActuatorControls, SimFrame
from autopilot.mission.plan_file import load_plan
from autopilot.model.frames import GeoPoint
from autopilot.model.types import TrajectoryPoint, fast_init
from autopilot.model.vehicle import Airframe
from sitl.framelog import FrameLog
from sitl.hil_frames import build_frame, gps_message, sensor_values, state_values
from sitl.physics.plant import Plant, PlantConfig, PlantState
from sitl.physics.sensors import SensorReadings

AUTOPILOT_SYSID = 1
AUTOPILOT_COMPID = 1
"""The ids of instance 0's autopilot (ARCHITECTURE.md: system id N + 1, component 1)."""
DEFAULT_FRAME_RATE_HZ = 500.0


class RunnerError(ValueError):
    """Invalid runner input (names the argument and value), or a frame the codec could not carry."""


class Autopilot(Protocol):
    """What the runner flies: :class:`autopilot.flight.core.AutopilotCore`,
    :class:`autopilot.flight.follower.TrajectoryFollower`."""

    def step(self, frame: SimFrame) -> HilActuatorControls: ...


def frame_period_usec(frame_rate_hz: float, physics_period_usec: int) -> int:
    """The frame period in us: a whole number of microseconds and of physics periods, else RunnerError."""
    if not (math.isfinite(frame_rate_hz) and frame_rate_hz > 0.0):
        raise RunnerError(f"frame_rate_hz must be a finite number > 0, got {frame_rate_hz!r}")
    period = 1e6 / frame_rate_hz
    if round(period) < 1 or abs(period - round(period)) > 1e-6:
        raise RunnerError(f"frame_rate_hz {frame_rate_hz:g} gives a frame period of {period:g} us, "
                          f"not a whole number of microseconds")
    p = round(period)
    if p % physics_period_usec != 0:
        raise RunnerError(f"frame_rate_hz {frame_rate_hz:g} ({p} us) is not a whole number of physics periods "
                          f"({physics_period_usec} us)")
    return p


@fast_init
@dataclass(frozen=True, slots=True)
class FrameRecord:
    """One stepped frame, handed to ``on_frame`` and ``stop`` after the autopilot answered it."""

    index: int
    """0-based count of frames in this run."""
    time_usec: int
    state: PlantState
    """The true state the frame carried (before the step)."""
    readings: SensorReadings
    frame: SimFrame
    """The frame as the autopilot received it (decoded from the wire with ``codec=True``)."""
    reply: HilActuatorControls
    """The autopilot's answer as the plant received it."""


@dataclass(frozen=True)
class RunResult:
    """A run's per-frame record (row k = frame k: the state it carried and the reply to it), SI units, NED.

    Arrays: ``time_s`` (N,), ``pos_ned_m`` (N, 3), ``vel_ned_m_s`` (N, 3), ``q_ned_frd`` (N, 4),
    ``rate_frd_rad_s`` (N, 3), ``motor_speeds_rad_s`` (N, 4), ``wind_ned_m_s`` (N, 3), ``landed`` (N,) bool,
    ``commands`` (N, 4), ``armed`` (N,) bool; ``setpoint_pos_ned_m`` / ``setpoint_vel_ned_m_s`` (N, 3) are the
    setpoint the autopilot flew to on that frame, NaN where it had none (``has_setpoint`` False).
    ``final_state`` is the plant's state after the last step.
    """

    time_s: np.ndarray
    pos_ned_m: np.ndarray
    vel_ned_m_s: np.ndarray
    q_ned_frd: np.ndarray
    rate_frd_rad_s: np.ndarray
    motor_speeds_rad_s: np.ndarray
    wind_ned_m_s: np.ndarray
    landed: np.ndarray
    commands: np.ndarray
    armed: np.ndarray
    setpoint_pos_ned_m: np.ndarray
    setpoint_vel_ned_m_s: np.ndarray
    has_setpoint: np.ndarray
    final_state: PlantState
    final_time_usec: int
    frames: int
    stopped: bool
    """True when ``stop`` ended the run before its end time."""
    decode_stats: DecodeStats

    @property
    def pos_error_m(self) -> np.ndarray:
        """|position - setpoint| per frame (N,), NaN without a setpoint."""
        return np.asarray(np.linalg.norm(self.pos_ned_m - self.setpoint_pos_ned_m, axis=1))


def _setpoint_source(autopilot: Autopilot) -> Callable[[], TrajectoryPoint | None]:
    """How to read the setpoint an autopilot flew to on its last step."""
    current = getattr(autopilot, "current_setpoint", None)
    if callable(current):
        return current  # type: ignore[no-any-return]
    status = getattr(autopilot, "status", None)
    if callable(status):
        return lambda: status().setpoint
    return lambda: None


class Runner:
    """A plant with its frame clock: flies autopilots frame by frame (see the module docstring).

    ``rng`` seeds the plant (``numpy.random.default_rng(seed)`` for ``--seed`` semantics). ``codec`` False skips
    the MAVLink encode/decode round trip (the frame records are then handed over directly; floats are already
    float32 and integers already rounded by :func:`~sitl.hil_frames.build_frame`, so only the reply's controls
    differ: float64 instead of float32). ``log_path`` opens a per-frame log (``python -m sitl --log``'s format);
    call :meth:`close` (or use ``with``) to flush it. Several :meth:`run` calls continue the same flight.
    """

    def __init__(self, airframe: Airframe, plant_config: PlantConfig, rng: np.random.Generator,
                 frame_rate_hz: float = DEFAULT_FRAME_RATE_HZ, *, codec: bool = True,
                 log_path: str | Path | None = None) -> None:
        self.airframe = airframe
        self.plant_config = plant_config
        self.plant = Plant(airframe, plant_config, rng)
        self.home: GeoPoint = plant_config.home
        self.frame_period_usec = frame_period_usec(frame_rate_hz, self.plant.physics_period_usec)
        self.codec = codec
        self.decode_stats = DecodeStats()
        self.frame_log: FrameLog | None = FrameLog(log_path) if log_path is not None else None
        self.sim_side = SimSide(SIM_SYSID, SIM_COMPID)
        self.autopilot_side = AutopilotSide(AUTOPILOT_SYSID, AUTOPILOT_COMPID)
        """The two ends of the lockstep protocol (:mod:`autopilot.hil.lockstep`), as the server and the sim link
        run them."""

    # ---- lifecycle ------------------------------------------------------------------------------------
    def close(self) -> None:
        if self.frame_log is not None:
            self.frame_log.close()

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def reset_plant(self) -> None:
        """Put the plant back at its initial state and t = 0; the next frame carries FIELDS_RESET."""
        self.plant.reset()
        self.sim_side.request_reset()

    # ---- one frame ------------------------------------------------------------------------------------
    def _frame_over_the_wire(self, state: PlantState, readings: SensorReadings) -> SimFrame:
        """The frame as the autopilot decodes it from the server's datagram (encoded by the protocol's
        :class:`~autopilot.hil.lockstep.SimSide` from :mod:`sitl.hil_frames`' field values, as :mod:`sitl.lockstep`
        does: the bytes :func:`~sitl.hil_frames.build_frame`'s records encode to)."""
        gps = readings.gps
        data = self.sim_side.encode_frame(sensor_values(readings, False),
                                          state_values(state, readings.time_usec, self.home),
                                          gps_message(gps) if gps is not None else None)
        frame = decode_frame(data, self.decode_stats)
        if frame is None:
            raise RunnerError(f"the frame at t={readings.time_usec} us did not survive the codec round trip")
        return frame

    def _frame(self, state: PlantState, readings: SensorReadings) -> SimFrame:
        """The next frame as the autopilot receives it (over the codec, or the records handed over)."""
        if self.codec:
            return self._frame_over_the_wire(state, readings)
        return build_frame(state, readings, self.home, self.sim_side.take_reset())

    def _answer(self, autopilot: Autopilot, frame: SimFrame) -> HilActuatorControls:
        """The autopilot's reply to a new frame as the plant receives it: stamped by the protocol's
        :class:`~autopilot.hil.lockstep.AutopilotSide` (and over the codec: float32 controls)."""
        side = self.autopilot_side
        side.receive(frame.time_usec, frame.is_reset)
        reply = autopilot.step(frame)
        if not self.codec:
            return stamp_reply(reply, frame.time_usec)
        msgs = decode(side.answer(reply), self.decode_stats)
        if len(msgs) != 1 or not isinstance(msgs[0], HilActuatorControls):
            raise RunnerError(f"the reply at t={frame.time_usec} us did not survive the codec round trip")
        return msgs[0]

    # ---- the loop -------------------------------------------------------------------------------------
    def run(self, autopilot: Autopilot, duration_s: float,
            on_frame: Callable[[FrameRecord], None] | None = None,
            stop: Callable[[FrameRecord], bool] | None = None) -> RunResult:
        """Fly ``autopilot`` for ``duration_s`` of simulated time from the plant's current time."""
        if not (math.isfinite(duration_s) and duration_s > 0.0):
            raise RunnerError(f"duration_s must be a finite number > 0, got {duration_s!r}")
        plant = self.plant
        period = self.frame_period_usec
        end_usec = plant.time_usec + max(1, round(duration_s * 1e6))
        frame_log = self.frame_log
        setpoint_of = _setpoint_source(autopilot)

        times_usec: list[int] = []
        states: list[PlantState] = []
        cmds: list[tuple[float, ...]] = []
        armed_l: list[bool] = []
        setpoints: list[TrajectoryPoint | None] = []
        stopped = False
        index = 0
        while plant.time_usec < end_usec:
            readings = plant.sensors()
            state = plant.state
            frame = self._frame(state, readings)
            t = frame.time_usec
            reply = self._answer(autopilot, frame)
            commands, armed, finite = plant_commands(reply)
            if frame_log is not None:
                frame_log.write(state, readings, reply.controls, armed, self.sim_side.frame_is_reset)
            plant.step(commands, armed, period)

            times_usec.append(t)
            states.append(state)
            cmds.append(commands if finite else reply.controls[:4])  # as answered (NaN kept)
            armed_l.append(armed)
            setpoints.append(setpoint_of())
            if on_frame is not None or stop is not None:
                rec = FrameRecord(index, t, state, readings, frame, reply)
                if on_frame is not None:
                    on_frame(rec)
                if stop is not None and stop(rec):
                    stopped = plant.time_usec < end_usec
                    index += 1
                    break
            index += 1

        return self._result(times_usec, states, cmds, armed_l, setpoints, index, stopped)

    def _result(self, times_usec: list[int], states: list[PlantState], cmds: list[tuple[float, ...]], armed: list[bool],
                setpoints: list[TrajectoryPoint | None], frames: int, stopped: bool) -> RunResult:
        n = len(states)
        chain = itertools.chain.from_iterable
        # One flat row of floats per frame, read by np.fromiter in one pass and cut into columns: three times
        # faster than np.asarray over lists of tuples, which inspects every tuple (a few us per frame).
        table = np.fromiter(chain((*s.pos_ned_m, *s.vel_ned_m_s, *s.q_ned_frd, *s.rate_frd_rad_s,
                                   *s.motor_speeds_rad_s, *s.wind_ned_m_s, s.landed) for s in states),
                            dtype=float, count=21 * n).reshape(n, 21)
        nan6 = (math.nan,) * 6
        sp_table = np.fromiter(chain(nan6 if sp is None else (*sp.pos_ned_m, *sp.vel_ned_m_s) for sp in setpoints),
                               dtype=float, count=6 * n).reshape(n, 6)

        def cols(t: np.ndarray, a: int, b: int) -> np.ndarray:
            return np.ascontiguousarray(t[:, a:b])

        plant = self.plant
        return RunResult(
            time_s=np.asarray(times_usec, dtype=float).reshape(n) * 1e-6,
            pos_ned_m=cols(table, 0, 3), vel_ned_m_s=cols(table, 3, 6), q_ned_frd=cols(table, 6, 10),
            rate_frd_rad_s=cols(table, 10, 13), motor_speeds_rad_s=cols(table, 13, 17),
            wind_ned_m_s=cols(table, 17, 20), landed=table[:, 20] != 0.0,
            commands=np.fromiter(chain(cmds), dtype=float, count=4 * n).reshape(n, 4),
            armed=np.asarray(armed, dtype=bool).reshape(n),
            setpoint_pos_ned_m=cols(sp_table, 0, 3), setpoint_vel_ned_m_s=cols(sp_table, 3, 6),
            has_setpoint=np.asarray([sp is not None for sp in setpoints], dtype=bool).reshape(n),
            final_state=plant.state, final_time_usec=plant.time_usec, frames=frames, stopped=stopped,
            decode_stats=self.decode_stats,
        )


class ScriptedCore:
    """The flight core with its scripted start (:class:`autopilot.flight.script.ScriptedStart`) called right before
    each ``core.step(frame)``, as the autopilot process's loop does with ``--mission`` / ``--script``."""

    def __init__(self, core: AutopilotCore, hook: ScriptedStart | None) -> None:
        self.core = core
        self.hook = hook
        # The setpoint per frame: from a cheap accessor when the core has one, else from its full status()
        # snapshot (which builds a VehicleStatus: about a tenth of the core's per-frame cost).
        accessor = getattr(core, "current_setpoint", None)
        self._setpoint_of: Callable[[], TrajectoryPoint | None] = (
            accessor if callable(accessor) else lambda: core.status().setpoint)

    def step(self, frame: SimFrame) -> HilActuatorControls:
        if self.hook is not None:
            self.hook(frame)
        return self.core.step(frame)

    def current_setpoint(self) -> TrajectoryPoint | None:
        return self._setpoint_of()


def run_in_process(airframe: Airframe, plant_config: PlantConfig, seed: int, controller: str, duration_s: float,
                   mission_file: str | Path | None = None, script_file: str | Path | None = None,
                   log_path: str | Path | None = None, frame_rate_hz: float = DEFAULT_FRAME_RATE_HZ) -> RunResult:
    """Fly the flight core as ``python -m autopilot --controller C [--mission F] [--script S]`` would fly against
    ``python -m sitl --seed SEED [--log L] --max-time DURATION``, without sockets (same frames, same log).

    ``mission_file`` is a QGC WPL 110 file (:func:`autopilot.mission.plan_file.load_plan`), ``script_file`` a
    script of timed commands (:func:`autopilot.flight.script.load_script`); parameters are the defaults
    (:func:`autopilot.flight.param_table.make_param_store`). Raises the loaders' errors for bad files.
    """
    core = AutopilotCore(airframe, make_param_store(), controller=controller)
    hook = None
    if mission_file is not None or script_file is not None:
        mission = load_plan(mission_file) if mission_file is not None else None
        script = load_script(script_file) if script_file is not None else None
        hook = ScriptedStart(core, mission, script)
    with Runner(airframe, plant_config, np.random.default_rng(seed), frame_rate_hz, log_path=log_path) as runner:
        return runner.run(ScriptedCore(core, hook), duration_s)
