"""A small rigid-body quadrotor model for the control unit tests, and tests of that model itself.

Not the project's plant (that is ``sitl``, flown by the closed-loop tests): a self-contained check that
the controllers close the loop on a 6-DOF rigid body with the airframe's mass, inertia, rotor
geometry, first-order motor lag (on rotor speed, thrust ~ speed^2), speed limits and the same drag model
(body drag and rotor drag against the air). Plain floats; explicit Euler on 0.5 ms substeps.

Other test modules import :class:`QuadSim` and :func:`fly` from here (pytest puts tests/unit on the path).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import pytest

from autopilot.control.base import Controller
from autopilot.control.mixer import Mixer
from autopilot.model.frames import (
    GRAVITY_M_S2,
    Vec3,
    quat_from_euler,
    quat_normalize,
    rotate_frd_to_ned,
    rotate_ned_to_frd,
)
from autopilot.model.types import NO_SATURATION, MixerOutput, Saturation, TrajectoryPoint, VehicleState, Wrench
from autopilot.model.vehicle import Airframe, load_airframe

CONTROL_DT_S = 0.002
AIR_DENSITY = 1.225


@dataclass
class QuadSim:
    """6-DOF rigid body, NED/FRD, quaternion attitude, motor lag, drag against a constant wind."""

    airframe: Airframe
    pos: Vec3 = (0.0, 0.0, -10.0)
    vel: Vec3 = (0.0, 0.0, 0.0)
    q: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    rate: Vec3 = (0.0, 0.0, 0.0)
    wind: Vec3 = (0.0, 0.0, 0.0)
    motor_lag: bool = True
    time_s: float = 0.0
    speeds: list[float] = field(default_factory=lambda: [0.0] * 4)
    last_specific_force: Vec3 = (0.0, 0.0, 0.0)

    def hover_init(self) -> None:
        self.speeds = [self.airframe.hover_speed_rad_s] * 4
        self.last_specific_force = (0.0, 0.0, -GRAVITY_M_S2)

    def state(self) -> VehicleState:
        return VehicleState(time_s=self.time_s, pos_ned_m=self.pos, vel_ned_m_s=self.vel, q_ned_frd=self.q,
                            rate_frd_rad_s=self.rate, specific_force_frd_m_s2=self.last_specific_force)

    def forces(self, speeds: list[float]) -> tuple[Vec3, Vec3, Vec3]:
        """(total force NED without gravity, torque FRD, aero force FRD)."""
        af = self.airframe
        kf, km = af.thrust_coefficient_n_per_rad2_s2, af.torque_coefficient_nm_per_rad2_s2
        thrusts = [kf * w * w for w in speeds]
        tx = ty = tz = 0.0
        for mot, f, w in zip(af.motors, thrusts, speeds, strict=True):
            x, y, _ = mot.position_frd_m
            tx += -y * f
            ty += x * f
            tz += mot.yaw_sign * km * w * w
        va_ned = (self.vel[0] - self.wind[0], self.vel[1] - self.wind[1], self.vel[2] - self.wind[2])
        va = rotate_ned_to_frd(self.q, va_ned)
        speed = math.sqrt(va[0] ** 2 + va[1] ** 2 + va[2] ** 2)
        cd = af.drag_area_frd_m2
        wsum = sum(speeds)
        kd = af.rotor_drag_coefficient_n_s_per_rad_m
        aero = tuple(-0.5 * AIR_DENSITY * speed * cd[i] * va[i] - (kd * wsum * va[i] if i < 2 else 0.0)
                     for i in range(3))
        f_body = (aero[0], aero[1], aero[2] - sum(thrusts))
        return rotate_frd_to_ned(self.q, f_body), (tx, ty, tz), (aero[0], aero[1], aero[2])

    def step(self, commands: tuple[float, float, float, float], dt_s: float, substeps: int = 4) -> None:
        af = self.airframe
        h = dt_s / substeps
        m = af.mass_kg
        ixx, iyy, izz = af.inertia_kg_m2
        a_lag = 1.0 - math.exp(-h / af.motor_time_constant_s)
        targets = [af.command_to_speed_rad_s(c) for c in commands]
        for _ in range(substeps):
            if self.motor_lag:
                self.speeds = [w + a_lag * (t - w) for w, t in zip(self.speeds, targets, strict=True)]
            else:
                self.speeds = list(targets)
            f_ned, (tx, ty, tz), _ = self.forces(self.speeds)
            acc = (f_ned[0] / m, f_ned[1] / m, f_ned[2] / m + GRAVITY_M_S2)
            p, q, r = self.rate
            pd = (tx - (izz - iyy) * q * r) / ixx
            qd = (ty - (ixx - izz) * r * p) / iyy
            rd = (tz - (iyy - ixx) * p * q) / izz
            self.pos = (self.pos[0] + h * self.vel[0], self.pos[1] + h * self.vel[1], self.pos[2] + h * self.vel[2])
            self.vel = (self.vel[0] + h * acc[0], self.vel[1] + h * acc[1], self.vel[2] + h * acc[2])
            w, x, y, z = self.q
            self.q = quat_normalize((w + 0.5 * h * (-x * p - y * q - z * r), x + 0.5 * h * (w * p + y * r - z * q),
                                     y + 0.5 * h * (w * q - x * r + z * p), z + 0.5 * h * (w * r + x * q - y * p)))
            self.rate = (p + h * pd, q + h * qd, r + h * rd)
            self.time_s += h
            sf = rotate_ned_to_frd(self.q, (acc[0], acc[1], acc[2] - GRAVITY_M_S2))
            self.last_specific_force = sf


@dataclass
class FlightLog:
    t: list[float] = field(default_factory=list)
    pos: list[Vec3] = field(default_factory=list)
    vel: list[Vec3] = field(default_factory=list)
    euler_q: list[tuple[float, float, float, float]] = field(default_factory=list)
    wrench: list[Wrench] = field(default_factory=list)
    mixer: list[MixerOutput] = field(default_factory=list)


def fly(sim: QuadSim, controller: Controller, setpoint: Callable[[float], TrajectoryPoint], duration_s: float,
        mixer: Mixer | None = None, on_step: Callable[[VehicleState, MixerOutput], None] | None = None,
        ) -> FlightLog:
    """Close the loop at 500 Hz: state -> controller -> mixer -> motors -> 2 ms of rigid body."""
    mixer = mixer or Mixer(sim.airframe)
    log = FlightLog()
    saturation: Saturation = NO_SATURATION
    steps = int(round(duration_s / CONTROL_DT_S))
    t0 = sim.time_s
    for _ in range(steps):
        state = sim.state()
        wrench = controller.update(state, setpoint(sim.time_s - t0), CONTROL_DT_S, saturation)
        out = mixer.mix(wrench)
        saturation = out.saturation
        if on_step is not None:
            on_step(state, out)
        sim.step(out.commands, CONTROL_DT_S)
        log.t.append(sim.time_s - t0)
        log.pos.append(sim.pos)
        log.vel.append(sim.vel)
        log.euler_q.append(sim.q)
        log.wrench.append(wrench)
        log.mixer.append(out)
    return log


def hover_sim(airframe: Airframe | None = None, **kw: object) -> QuadSim:
    sim = QuadSim(airframe or load_airframe(), **kw)  # type: ignore[arg-type]
    sim.hover_init()
    return sim


# ---- tests of the model itself -------------------------------------------------------------------------

def test_sim_holds_hover_at_the_hover_command(airframe: Airframe) -> None:
    # GIVEN the rotors at the hover speed, WHEN the hover command is held for 1 s, THEN nothing moves.
    sim = hover_sim(airframe)
    for _ in range(500):
        sim.step((airframe.hover_command,) * 4, CONTROL_DT_S)
    assert math.dist(sim.pos, (0.0, 0.0, -10.0)) < 1e-9
    assert max(abs(v) for v in sim.rate) < 1e-12
    assert sim.last_specific_force[2] == pytest.approx(-GRAVITY_M_S2, abs=1e-9)


def test_sim_falls_freely_without_thrust(airframe: Airframe) -> None:
    sim = QuadSim(dataclasses.replace(airframe, drag_area_frd_m2=(0.0, 0.0, 0.0)), motor_lag=False)
    for _ in range(250):
        sim.step((0.0,) * 4, CONTROL_DT_S)
    assert sim.vel[2] == pytest.approx(GRAVITY_M_S2 * 0.5, rel=1e-6)


def test_sim_tilt_and_drag_directions(airframe: Airframe) -> None:
    # a nose-down vehicle at hover thrust accelerates north; a north wind pushes it north
    sim = hover_sim(airframe, q=quat_from_euler(0.0, -0.1, 0.0), motor_lag=False)
    sim.step((airframe.hover_command,) * 4, 0.05)
    assert sim.vel[0] > 0.0
    sim = hover_sim(airframe, wind=(3.0, 0.0, 0.0))
    sim.step((airframe.hover_command,) * 4, 0.05)
    assert sim.vel[0] > 0.0
    assert abs(sim.vel[1]) < 1e-12
