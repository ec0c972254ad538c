"""A scripted flight of the bare plant (no autopilot): spin-up, climb, hover, descend, land.

What ``python -m sitl demo`` (and ``make demo``) runs, in-process, at the lockstep frame rate. All four
motors always get the same command, so the vehicle stays level by symmetry and only a vertical law
is needed: a PD law on the true altitude and climb rate, written here, that asks for the total thrust
``T = m (g + kp (h_sp - h) + kd (vs_sp - vs))`` and splits it equally (``airframe.thrust_to_command``).
It is a plant demonstration, not the autopilot's controller.

Phases:
1. spin-up: armed on the ground, motors ramp to a fraction of the hover speed; the vehicle stays landed.
2. climb: the altitude setpoint rises at ``climb_rate_m_s`` to ``hover_alt_m``.
3. hover: holds ``hover_alt_m``.
4. descend: the setpoint sinks at ``descent_rate_m_s`` to just below the ground, until touchdown.
5. land: disarmed on the ground; the rotors spin down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from autopilot.model.frames import GRAVITY_M_S2
from autopilot.model.vehicle import Airframe
from sitl.physics.plant import Plant, PlantConfig, PlantState


@dataclass(frozen=True, slots=True)
class DemoScript:
    """The scenario's numbers (SI)."""

    frame_period_usec: int = 2000
    spin_up_s: float = 1.0
    spin_up_fraction_of_hover_speed: float = 0.5
    climb_rate_m_s: float = 1.0
    hover_alt_m: float = 2.0
    hover_s: float = 4.0
    hover_settle_s: float = 2.0
    """The hover error is measured after this long (the climb's overshoot has died out)."""
    descent_rate_m_s: float = 0.5
    touchdown_margin_m: float = 0.3
    """The descent setpoint ends this far below the ground, so the vehicle touches down."""
    descend_timeout_s: float = 15.0
    land_s: float = 1.0
    kp_1_s2: float = 4.0
    """Altitude gain (1/s^2): about 2 rad/s natural frequency."""
    kd_1_s: float = 3.0
    """Climb-rate gain (1/s): damping ratio about 0.75."""


@dataclass(frozen=True, slots=True)
class PhaseResult:
    """The vehicle at the end of one phase."""

    phase: str
    time_s: float
    alt_m: float
    """Height above home (up positive)."""
    climb_rate_m_s: float
    """Vertical speed (up positive)."""
    motor_speed_rad_s: float
    """Mean rotor speed."""
    landed: bool


@dataclass(frozen=True, slots=True)
class DemoTrace:
    """The flight frame by frame (after each frame's step), for figures."""

    time_s: tuple[float, ...]
    alt_m: tuple[float, ...]
    """Height above home (up positive)."""
    climb_rate_m_s: tuple[float, ...]
    command: tuple[float, ...]
    """The motor command of the frame (all four motors alike, 0..1)."""


@dataclass(frozen=True, slots=True)
class DemoReport:
    phases: tuple[PhaseResult, ...]
    hover_alt_error_max_m: float
    """Largest |altitude - hover altitude| in the hover phase once settled (after ``hover_settle_s``)."""
    touchdown_speed_m_s: float
    """Descent speed at the first ground contact of the descent (:attr:`Plant.touchdown_speed_m_s`)."""
    max_alt_m: float
    trace: DemoTrace = DemoTrace((), (), (), ())


def _result(phase: str, plant: Plant) -> PhaseResult:
    s = plant.state
    return PhaseResult(phase, plant.time_s, -s.pos_ned_m[2], -s.vel_ned_m_s[2],
                       sum(s.motor_speeds_rad_s) / 4.0, s.landed)


class _DemoFlight:
    """The plant under the script's altitude law, phase by phase (:func:`run_demo`), traced frame by frame."""

    def __init__(self, airframe: Airframe, plant: Plant, sc: DemoScript) -> None:
        self.airframe = airframe
        self.plant = plant
        self.sc = sc
        self.dt_s = sc.frame_period_usec * 1e-6
        self.max_alt = 0.0
        self.trace: tuple[list[float], list[float], list[float], list[float]] = ([], [], [], [])

    def frames(self, duration_s: float) -> int:
        return max(1, round(duration_s / self.dt_s))

    def step(self, u: float, armed: bool = True) -> PlantState:
        plant = self.plant
        plant.sensors()  # as in lockstep: one sensor sample per frame
        plant.step((u, u, u, u), armed, self.sc.frame_period_usec)
        s = plant.state
        for column, value in zip(self.trace, (plant.time_s, -s.pos_ned_m[2], -s.vel_ned_m_s[2], u), strict=True):
            column.append(value)
        return s

    def fly(self, alt_sp_m: float, climb_sp_m_s: float) -> PlantState:
        """One frame of the altitude PD to the setpoint; the state after it."""
        sc, airframe = self.sc, self.airframe
        s = self.plant.state
        alt, vs = -s.pos_ned_m[2], -s.vel_ned_m_s[2]
        accel_up = sc.kp_1_s2 * (alt_sp_m - alt) + sc.kd_1_s * (climb_sp_m_s - vs)
        thrust_n = max(0.0, airframe.mass_kg * (GRAVITY_M_S2 + accel_up))
        s = self.step(airframe.thrust_to_command(thrust_n / len(airframe.motors)))
        self.max_alt = max(self.max_alt, -s.pos_ned_m[2])
        return s

    def spin_up(self) -> None:
        sc, airframe = self.sc, self.airframe
        n = self.frames(sc.spin_up_s)
        for k in range(n):
            self.step(airframe.speed_to_command(airframe.hover_speed_rad_s * sc.spin_up_fraction_of_hover_speed
                                                * (k + 1) / n))

    def climb(self) -> None:
        sc = self.sc
        for k in range(self.frames(sc.hover_alt_m / sc.climb_rate_m_s)):
            self.fly(min(sc.hover_alt_m, sc.climb_rate_m_s * (k + 1) * self.dt_s), sc.climb_rate_m_s)

    def hover(self) -> float:
        """Hover; the largest altitude error once settled."""
        sc = self.sc
        hover_err = 0.0
        settled = self.frames(sc.hover_settle_s)
        for k in range(self.frames(sc.hover_s)):
            s = self.fly(sc.hover_alt_m, 0.0)
            if k >= settled:
                hover_err = max(hover_err, abs(-s.pos_ned_m[2] - sc.hover_alt_m))
        return hover_err

    def descend(self) -> float:
        """Descend until touchdown; the descent speed at the first ground contact (0 if none)."""
        sc = self.sc
        alt_sp = sc.hover_alt_m
        first_contact: float | None = None
        for _ in range(self.frames(sc.descend_timeout_s)):
            alt_sp = max(-sc.touchdown_margin_m, alt_sp - sc.descent_rate_m_s * self.dt_s)
            before = self.plant.state
            s = self.fly(alt_sp, -sc.descent_rate_m_s if alt_sp > -sc.touchdown_margin_m else 0.0)
            if first_contact is None and self.plant.touchdown_speed_m_s is not None:
                first_contact = self.plant.touchdown_speed_m_s  # in ground effect it may lift off again: fly on
            if s.landed:
                return before.vel_ned_m_s[2] if first_contact is None else first_contact
        return 0.0

    def land(self) -> None:
        """Disarmed on the ground."""
        for _ in range(self.frames(self.sc.land_s)):
            self.step(0.0, armed=False)


def run_demo(airframe: Airframe, seed: int = 0, script: DemoScript | None = None,
             config: PlantConfig | None = None) -> DemoReport:
    """Fly the script on a fresh plant and report each phase (deterministic for a seed):
    1. spin-up, 2. climb, 3. hover, 4. descend until touchdown, 5. land (disarmed)."""
    sc = script or DemoScript()
    plant = Plant(airframe, config or PlantConfig(), np.random.default_rng(seed))
    flight = _DemoFlight(airframe, plant, sc)
    phases: list[PhaseResult] = []
    flight.spin_up()
    phases.append(_result("spin-up", plant))
    flight.climb()
    phases.append(_result("climb", plant))
    hover_err = flight.hover()
    phases.append(_result("hover", plant))
    touchdown_speed = flight.descend()
    phases.append(_result("descend", plant))
    flight.land()
    phases.append(_result("land", plant))
    return DemoReport(tuple(phases), hover_err, touchdown_speed, flight.max_alt,
                      DemoTrace(*(tuple(c) for c in flight.trace)))


def format_report(report: DemoReport, airframe_name: str, aero_effects: tuple[str, ...] | None = None) -> str:
    """A short table of the phases, for people (``aero_effects``: named in the heading when given)."""
    aero = "" if aero_effects is None else f"; aero effects: {', '.join(aero_effects) or 'none'}"
    lines = [f"quadpilot sitl demo: airframe {airframe_name}, the bare plant under a scripted altitude law{aero}",
             "",
             f"{'phase':<9} {'time s':>7} {'alt m':>7} {'climb m/s':>10} {'motor rad/s':>12} {'landed':>7}"]
    for p in report.phases:
        alt, climb = round(p.alt_m, 3) + 0.0, round(p.climb_rate_m_s, 3) + 0.0  # no "-0.000"
        lines.append(f"{p.phase:<9} {p.time_s:7.2f} {alt:7.3f} {climb:10.3f} "
                     f"{p.motor_speed_rad_s:12.1f} {'yes' if p.landed else 'no':>7}")
    lines += ["",
              f"highest altitude {report.max_alt_m:.3f} m; settled hover altitude error at most "
              f"{report.hover_alt_error_max_m * 1000:.1f} mm; touchdown at {report.touchdown_speed_m_s:.2f} m/s"]
    return "\n".join(lines)
