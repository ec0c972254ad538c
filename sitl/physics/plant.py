"""The plant: the airframe's dynamics, wind and sensors, stepped per lockstep frame (pure, deterministic).

:class:`Plant` owns simulated time (integer microseconds, no float drift). Each :meth:`Plant.step`
holds the motor commands (zero-order hold) over a whole number of fixed RK4 physics steps at
``PlantConfig.physics_rate_hz`` (see :mod:`sitl.physics.dynamics`); :meth:`Plant.sensors` samples the sensors
from the true state (see :mod:`sitl.physics.sensors`), once per frame.

Per physics step: the wind is advanced (:mod:`sitl.physics.wind`) and held over the step; the motor lag is
integrated exactly; the rigid body is integrated with RK4 unless it rests on the ground. Ground
contact (the home ground plane, down = 0): a resting vehicle is level, keeps its yaw, does not move
(differential motor torques while resting are taken by the ground) and reads ``landed``; it lifts off
in the first physics step that starts with the net vertical force pointing up (thrust above weight);
a flying vehicle that reaches down >= 0 is put back onto the plane at rest (no sinking, no bounce); in the frame of
that touchdown the specific force (what the accelerometer reads) carries the stopping impulse as the mean
deceleration over the step, as an integrating IMU sees it.

Rotor aero effects (ground effect, inflow and translational lift, blade flapping; :mod:`sitl.physics.aero`):
the airframe file switches each on or off, ``PlantConfig.aero_effects`` overrides that for a run.

Randomness: two child generators are drawn from the Generator passed in at construction, one for
the wind and one for the sensors, so switching turbulence on does not change the sensor noise
sequence. Same seed, same calls: bit-identical states and readings.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from autopilot.model.frames import DEFAULT_HOME, GeoPoint, Quat, Vec3, rotate_ned_to_frd
from autopilot.model.types import fast_init
from autopilot.model.vehicle import AERO_EFFECTS, Airframe
from sitl.physics.dynamics import (
    BodyState,
    DynamicsParams,
    QuadDynamics,
    RotorLoads,
    motor_speeds_after,
    settle_on_ground,
)
from sitl.physics.faults import Fault, FaultSchedule, GpsOff, GpsOffset, MotorFailure
from sitl.physics.sensors import GpsReading, SensorModel, SensorReadings
from sitl.physics.wind import Gust, WindConfig, WindModel

__all__ = [
    "Gust",
    "GpsReading",
    "Plant",
    "PlantConfig",
    "PlantState",
    "SensorReadings",
    "WindConfig",
]

MotorSpeeds = tuple[float, float, float, float]
_INF = math.inf


def _finite(name: str, v: float) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v!r}")


def _finite_vec(name: str, v: Sequence[float], n: int) -> None:
    if len(v) != n:
        raise ValueError(f"{name} must have {n} elements, got {v!r}")
    for i, c in enumerate(v):
        _finite(f"{name}[{i}]", c)


@dataclass(frozen=True, slots=True)
class PlantConfig:
    """How the plant is simulated. SI units; positions NED relative to ``home``."""

    physics_rate_hz: float = 1000.0
    """RK4 steps per simulated second; the period must be a whole number of microseconds."""
    noise: bool = True
    """False: exact sensor values (no white noise, no bias)."""
    wind: WindConfig = WindConfig()
    home: GeoPoint = DEFAULT_HOME
    """Geodetic origin of the NED frame; the ground plane is at its altitude (down = 0)."""
    air_density_kg_m3: float = 1.225
    mag_field_ned_gauss: Vec3 = (0.21, 0.015, 0.43)
    """Earth's field at home (NED, gauss); Zurich-like."""
    initial_pos_ned_m: Vec3 = (0.0, 0.0, 0.0)
    """Start position; down = 0 is on the ground (landed), down < 0 in the air."""
    initial_yaw_rad: float = 0.0
    initial_vel_ned_m_s: Vec3 = (0.0, 0.0, 0.0)
    """Start velocity (NED, m/s); must be zero when starting on the ground."""
    initial_motor_speeds_rad_s: MotorSpeeds = (0.0, 0.0, 0.0, 0.0)
    """Rotor speeds at time 0 (rad/s, motor index order), e.g. hover speed to start a hover in the air."""
    aero_effects: tuple[str, ...] | None = None
    """The rotor aero effects switched on (names of :data:`autopilot.model.vehicle.AERO_EFFECTS`); None: the
    airframe file's ``enabled`` keys; ``()``: none (the fast path of :mod:`sitl.physics.dynamics`)."""
    faults: tuple[Fault, ...] = ()
    """Scheduled sensor and motor faults (:mod:`sitl.physics.faults`)."""

    def __post_init__(self) -> None:
        _finite("PlantConfig.physics_rate_hz", self.physics_rate_hz)
        if self.physics_rate_hz <= 0.0:
            raise ValueError(f"PlantConfig.physics_rate_hz must be > 0, got {self.physics_rate_hz!r}")
        period = 1e6 / self.physics_rate_hz
        if round(period) < 1 or abs(period - round(period)) > 1e-6:
            raise ValueError(f"PlantConfig.physics_rate_hz must give a whole number of microseconds per step, "
                             f"got {self.physics_rate_hz!r} ({period!r} us)")
        if not isinstance(self.noise, bool):
            raise ValueError(f"PlantConfig.noise must be a bool, got {self.noise!r}")
        if not isinstance(self.wind, WindConfig):
            raise ValueError(f"PlantConfig.wind must be a WindConfig, got {self.wind!r}")
        if not isinstance(self.home, GeoPoint):
            raise ValueError(f"PlantConfig.home must be a GeoPoint, got {self.home!r}")
        _finite("PlantConfig.air_density_kg_m3", self.air_density_kg_m3)
        if self.air_density_kg_m3 <= 0.0:
            raise ValueError(f"PlantConfig.air_density_kg_m3 must be > 0, got {self.air_density_kg_m3!r}")
        _finite_vec("PlantConfig.mag_field_ned_gauss", self.mag_field_ned_gauss, 3)
        _finite_vec("PlantConfig.initial_pos_ned_m", self.initial_pos_ned_m, 3)
        if self.initial_pos_ned_m[2] > 0.0:
            raise ValueError(f"PlantConfig.initial_pos_ned_m must not be below the ground (down <= 0), "
                             f"got {self.initial_pos_ned_m!r}")
        _finite("PlantConfig.initial_yaw_rad", self.initial_yaw_rad)
        _finite_vec("PlantConfig.initial_vel_ned_m_s", self.initial_vel_ned_m_s, 3)
        if self.initial_pos_ned_m[2] == 0.0 and any(v != 0.0 for v in self.initial_vel_ned_m_s):
            raise ValueError(f"PlantConfig.initial_vel_ned_m_s must be zero when starting on the ground (down = 0), "
                             f"got {self.initial_vel_ned_m_s!r}")
        _finite_vec("PlantConfig.initial_motor_speeds_rad_s", self.initial_motor_speeds_rad_s, 4)
        effects = self.aero_effects
        if effects is not None and (not isinstance(effects, tuple) or any(n not in AERO_EFFECTS for n in effects)):
            raise ValueError(f"PlantConfig.aero_effects must be a tuple of names out of "
                             f"{', '.join(AERO_EFFECTS)} (or None), got {effects!r}")
        for i, f in enumerate(self.faults):
            if not isinstance(f, (GpsOff, GpsOffset, MotorFailure)):
                raise ValueError(f"PlantConfig.faults[{i}] must be a sitl.physics.faults fault, got {f!r}")

    @property
    def physics_period_usec(self) -> int:
        return round(1e6 / self.physics_rate_hz)


@fast_init
@dataclass(frozen=True, slots=True)
class PlantState:
    """The true state after the last step (NED world, FRD body, SI units)."""

    pos_ned_m: Vec3
    vel_ned_m_s: Vec3
    q_ned_frd: Quat
    """Body(FRD)-to-NED quaternion (w, x, y, z), unit norm."""
    rate_frd_rad_s: Vec3
    motor_speeds_rad_s: MotorSpeeds
    accel_ned_m_s2: Vec3
    """Acceleration at the end of the last step (zero while landed)."""
    specific_force_frd_m_s2: Vec3
    """Acceleration minus gravity in FRD, what an ideal accelerometer reads: (0, 0, -g) resting level."""
    landed: bool
    wind_ned_m_s: Vec3
    """Velocity of the air at the vehicle (held over the last physics step)."""


class Plant:
    """The simulated vehicle. ``rng`` seeds all randomness (wind turbulence, sensor noise)."""

    def __init__(self, airframe: Airframe, config: PlantConfig, rng: np.random.Generator) -> None:
        for i, w in enumerate(config.initial_motor_speeds_rad_s):
            if not 0.0 <= w <= airframe.motor_speed_max_rad_s:
                raise ValueError(f"PlantConfig.initial_motor_speeds_rad_s[{i}] must be within "
                                 f"[0, {airframe.motor_speed_max_rad_s}] rad/s, got {w!r}")
        self.airframe = airframe
        self.config = config
        aero = airframe.rotor_aero
        if config.aero_effects is not None:
            aero = aero.with_effects(config.aero_effects)  # ValueError when the airframe has no [aero_effects]
        self.dynamics = QuadDynamics(DynamicsParams.from_airframe(airframe, config.air_density_kg_m3,
                                                                  rotor_aero=aero))
        wind_rng = np.random.default_rng(int(rng.integers(0, 2**63)))
        sensor_rng = np.random.default_rng(int(rng.integers(0, 2**63)))
        self._wind = WindModel(config.wind, wind_rng)
        self._sensors = SensorModel(airframe.sensors, config.home, config.mag_field_ned_gauss, config.noise,
                                    sensor_rng)
        self._period_usec = config.physics_period_usec
        self._dt_s = self._period_usec * 1e-6
        # Constants of the per-frame path, looked up once.
        self._decays = self.dynamics.motor_decays(self._dt_s)
        self._w_max = airframe.motor_speed_max_rad_s
        self._constant_wind = config.wind.is_constant
        self._mean_wind = config.wind.mean_ned_m_s
        self._faults = FaultSchedule(config.faults) if config.faults else None
        self.reset()

    # ---- time ----------------------------------------------------------------------------------
    @property
    def time_usec(self) -> int:
        """Simulated time (integer microseconds since the start or the last reset)."""
        return self._time_usec

    @property
    def time_s(self) -> float:
        return self._time_usec * 1e-6

    @property
    def physics_period_usec(self) -> int:
        return self._period_usec

    # ---- lifecycle ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the initial state at time 0; wind filters and sensor biases too (rng NOT reseeded)."""
        cfg = self.config
        half = 0.5 * cfg.initial_yaw_rad
        pn, pe, pd = (float(c) for c in cfg.initial_pos_ned_m)
        vn, ve, vd = (float(c) for c in cfg.initial_vel_ned_m_s)
        self._body: BodyState = (pn, pe, pd, vn, ve, vd, math.cos(half), 0.0, 0.0, math.sin(half), 0.0, 0.0, 0.0)
        w0, w1, w2, w3 = (float(c) for c in cfg.initial_motor_speeds_rad_s)
        self._w: MotorSpeeds = (w0, w1, w2, w3)
        self._targets: MotorSpeeds = self._w
        self._loads: RotorLoads | None = None
        self._landed = pd == 0.0
        self._touchdown_down_m_s: float | None = None
        self._time_usec = 0
        self._wind.reset()
        self._sensors.reset()
        self._last_sensor_usec: int | None = None
        self._last_step_s: float | None = None
        self._touchdown_vel: Vec3 | None = None
        """The velocity with which the vehicle touched down in the last step (None: it did not)."""
        self._state: PlantState | None = None

    # ---- stepping ----------------------------------------------------------------------------------
    def step(self, commands: Sequence[float], armed: bool, duration_usec: int) -> None:
        """Advance ``duration_usec`` (a multiple of the physics period) holding ``commands``.

        ``commands``: 4 motor commands in motor index order, 0..1 (values outside are clipped);
        disarmed: every rotor is commanded to 0 rad/s.
        """
        if len(commands) != 4:
            raise ValueError(f"commands must have 4 elements (one per motor), got {len(commands)}: {commands!r}")
        c0, c1, c2, c3 = commands
        # One comparison instead of four isfinite() calls: a NaN or an infinity makes the sum fail it (so
        # would an overflowing sum of huge finite values, which the exact check below then lets through).
        if not -_INF < c0 + c1 + c2 + c3 < _INF:
            for i, c in enumerate(commands):
                _finite(f"commands[{i}]", c)
        if type(duration_usec) is not int and (isinstance(duration_usec, bool) or not isinstance(duration_usec, int)):
            raise ValueError(f"duration_usec must be an int, got {duration_usec!r}")
        period = self._period_usec
        if duration_usec <= 0 or duration_usec % period != 0:
            raise ValueError(f"duration_usec must be a positive multiple of the physics period "
                             f"{period} us, got {duration_usec!r}")
        w_max = self._w_max
        if armed:
            # Airframe.command_to_speed_rad_s, inlined: commands outside [0, 1] are clipped.
            targets: MotorSpeeds = (0.0 if c0 <= 0.0 else w_max if c0 >= 1.0 else c0 * w_max,
                                    0.0 if c1 <= 0.0 else w_max if c1 >= 1.0 else c1 * w_max,
                                    0.0 if c2 <= 0.0 else w_max if c2 >= 1.0 else c2 * w_max,
                                    0.0 if c3 <= 0.0 else w_max if c3 >= 1.0 else c3 * w_max)
        else:
            targets = (0.0, 0.0, 0.0, 0.0)
        if self._faults is not None:
            scales = self._faults.motor_scales(self._time_usec)
            if scales is not None:
                targets = (targets[0] * scales[0], targets[1] * scales[1], targets[2] * scales[2],
                           targets[3] * scales[3])
        body, landed, loads, e = self._substeps(targets, duration_usec // period)
        w0, w1, w2, w3 = motor_speeds_after(self._w, targets, e)  # in [0, w_max] but for rounding:
        self._w = (0.0 if w0 < 0.0 else w_max if w0 > w_max else w0, 0.0 if w1 < 0.0 else w_max if w1 > w_max else w1,
                   0.0 if w2 < 0.0 else w_max if w2 > w_max else w2, 0.0 if w3 < 0.0 else w_max if w3 > w_max else w3)
        self._loads = loads  # at the end of the step, for the state's acceleration
        self._targets = targets
        self._body = body
        self._landed = landed
        self._time_usec += duration_usec
        self._last_step_s = duration_usec * 1e-6
        self._state = None

    def _substeps(self, targets: MotorSpeeds, n: int) -> tuple[BodyState, bool, RotorLoads, float]:
        """``n`` physics periods of RK4 from the current state, the rotors heading for ``targets``: the body state,
        landed, the rotor loads at the end and the motor-lag decay factor ``e`` reached."""
        dyn = self.dynamics
        loads_at = dyn.loads_at
        rk4_step = dyn.rk4_step
        dt = self._dt_s
        decay_half, decay_full = self._decays
        # Motor speeds over the held command: w(t) = c + (w0 - c) e, e = exp(-t / tau) (exact).
        coefs = dyn.load_coefficients(self._w, targets)
        wind_model = self._wind
        constant_wind = self._constant_wind
        wind = self._mean_wind
        body = self._body
        landed = self._landed
        e = 1.0
        loads = loads_at(coefs, e)
        t0_usec = self._time_usec
        period = self._period_usec
        touchdown: Vec3 | None = None
        for k in range(n):
            if not constant_wind:
                wind = wind_model.update((t0_usec + k * period) * 1e-6, dt, -body[2], (body[3], body[4], body[5]))
            loads_half = loads_at(coefs, e * decay_half)
            e *= decay_full
            loads_end = loads_at(coefs, e)
            if landed:
                # Lift off when the net vertical force at rest points up (thrust above weight).
                if dyn.accelerations(body, loads, wind[0], wind[1], wind[2])[2] < 0.0:
                    landed = False
                    body = rk4_step(body, loads, loads_half, loads_end, wind, dt)
            else:
                body = rk4_step(body, loads, loads_half, loads_end, wind, dt)
            if not landed and body[2] >= 0.0:
                self._touchdown_down_m_s = body[5]
                touchdown = (body[3], body[4], body[5])
                body = settle_on_ground(body)
                landed = True
            loads = loads_end
        self._touchdown_vel = touchdown
        return body, landed, loads, e

    # ---- outputs -----------------------------------------------------------------------------------
    @property
    def touchdown_speed_m_s(self) -> float | None:
        """Down speed (m/s) with which the vehicle last reached the ground (at the end of the physics step that
        did), None if it has not since the start or the last reset. In ground effect a vehicle near hover
        thrust can touch down, lift off again and touch down once more: this is the latest."""
        return self._touchdown_down_m_s

    @property
    def state(self) -> PlantState:
        """The true state now (built once per step, on first use)."""
        if self._state is not None:
            return self._state
        b = self._body
        q = (b[6], b[7], b[8], b[9])
        wind = self._mean_wind if self._constant_wind else self._wind.wind_ned_m_s
        if self._landed:
            accel: Vec3 = (0.0, 0.0, 0.0)
            g = self.dynamics.params.gravity_m_s2
            tv = self._touchdown_vel
            if tv is not None and self._last_step_s:
                # touchdown in the last step: the ground stopped the vehicle; an accelerometer integrates that
                # impulse over its sample, so it reads the mean deceleration over the step (-v / step)
                k = -1.0 / self._last_step_s
                specific_force = rotate_ned_to_frd(q, (k * tv[0], k * tv[1], k * tv[2] - g))
            else:
                specific_force = rotate_ned_to_frd(q, (0.0, 0.0, -g))
        else:
            if self._loads is None:
                self._loads = self.dynamics.rotor_loads(self._w, self._targets)
            an, ae, ad, fx, fy, fz = self.dynamics.accelerations(b, self._loads, wind[0], wind[1], wind[2])
            accel = (an, ae, ad)
            specific_force = (fx, fy, fz)
        self._state = PlantState(
            pos_ned_m=(b[0], b[1], b[2]),
            vel_ned_m_s=(b[3], b[4], b[5]),
            q_ned_frd=q,
            rate_frd_rad_s=(b[10], b[11], b[12]),
            motor_speeds_rad_s=self._w,
            accel_ned_m_s2=accel,
            specific_force_frd_m_s2=specific_force,
            landed=self._landed,
            wind_ned_m_s=wind,
        )
        return self._state

    def sensors(self) -> SensorReadings:
        """Sensor readings now; advances the sensor noise state once: call exactly once per frame.

        The white noise and bias steps use the time since the previous call (the frame interval); the
        first call uses the last step's duration, or the physics period before any step.
        """
        now = self._time_usec
        last = self._last_sensor_usec
        if last is not None and now > last:
            interval_s = (now - last) * 1e-6
        elif self._last_step_s is not None:
            interval_s = self._last_step_s
        else:
            interval_s = self._dt_s
        self._last_sensor_usec = now
        st = self.state
        readings = self._sensors.sample(now, interval_s, st.pos_ned_m, st.vel_ned_m_s, st.q_ned_frd,
                                        st.rate_frd_rad_s, st.specific_force_frd_m_s2)
        if self._faults is not None and readings.gps is not None:
            gps = self._faults.gps(readings.gps, now, self.config.home.lat_deg)
            if gps is not readings.gps:
                readings = dataclasses.replace(readings, gps=gps)
        return readings
