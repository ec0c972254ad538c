"""Wind estimators: the paper's (section V, eqs. 23-30) and a drag-model disturbance observer.

Both have the same interface, ``update(state, applied, dt_s) -> WindEstimate`` once per control period:
``state`` carries the accelerometer's specific force (FRD); ``applied`` is the wrench the mixer achieved
during the period that ended at ``state.time_s`` (the previous mixer output). Both start from the same
measured residual, the aerodynamic force on the vehicle:

    accelerometer:  f = (-T e3 + F_aero) / m     (FRD)   =>   F_aero = m f + T e3

with ``T`` the applied thrust passed through the motor lag (first order in rotor speed, the airframe's
time constant; thrust ~ speed^2) and ``m`` the nominal mass (NOM_MASS). Its body x and y components
need no thrust model at all. In NED this is the paper's ``x_a - x_m`` (eq. 24): the measured acceleration
minus the model's acceleration for the input applied.

``WindEstimate.force_ned_n`` is the force to hand to a controller's ``set_disturbance_force_ned``: the
controller then asks the thrust for ``m a - m g e3 - force`` (see :mod:`autopilot.control.base`).

**PaperWindEstimator** (V). The vehicle is a plank: wind ``V`` relative to the vehicle, hitting a plate
tilted by ``theta``, gives the acceleration ``C V|V| sin^2(theta)`` along the wind (eq. 23; ``C`` = WE_P_C in
1/m, ``0.5 rho C_D A / m`` of the plate; the default is a 0.17 m square plate, C_D 1.17, 0.18 kg) and
``C V|V| sin(theta) cos(theta)`` vertically. So, per horizontal axis of the heading frame (forward with
pitch, right with roll: the paper's 2-D model applied on each axis),

    V = sign(x~) sqrt(|x~| / (C sin^2(theta)))         (eqs. 25-26)   [or eq. 27 from z~ when WE_P_USE_Z = 1]

undefined while the plate is level: a sample is taken only when |sin(theta)| >= WE_P_MIN_SIN. The wind
sample is the vehicle velocity plus V (in NED), averaged over the last N = WE_P_N samples (eq. 28) after
the weighting of eqs. 29-30. Two departures there, both needed for the recursion to converge at all:
  - eq. 29 as printed, ``V_t = ((1 - K_k) V_x + K_k V_est N) / (N + 1)``, has weights that do not sum to one:
    for a constant V_x its fixed point is V_x/(N+1) with K = 0 and it diverges for K >~ 1 (checked
    numerically). It is used normalised, ``V_t = ((1 - K_k) V_x + K_k N V_est) / ((1 - K_k) + K_k N)``: K_k = 0
    takes the new sample, K_k = 1 holds the estimate;
  - eq. 30, ``K_k = K (V_est - V_x) / V_est``, divides by V_est (0 at the start and whenever the wind is
    calm) and goes negative: it is used as ``K_k = min(1, K |V_est - V_x| / max(|V_est|, WE_P_VMIN))``, a
    relative-deviation (outlier) weight, and K_k = 0 until the window is full.
Its force is the plank model at the estimate: ``m C V|V| sin^2`` per axis. The model (force ~ sin^2 of the
tilt, nothing when level) is not the plant's: on a body with rotor and parasitic drag the speed comes out
several times too large (the direction is right), and feeding its force back to a controller closes a
positive loop (cancelling it tilts the vehicle further, which raises the plank force): on the rigid-body
test model that diverges. Use it to compare estimates, the drag observer to compensate.

**DragWindEstimator** (beyond the paper). The body-frame aerodynamic force above, low-passed at WE_LPF_HZ,
is inverted through the plant's own drag model, with the airframe's aero constants and air density 1.225:

    F_aero = -0.5 rho |v_a| CdA (.) v_a  -  k_d (sum_i w_i) (v_a,x, v_a,y, 0)        (FRD)

``v_a`` = velocity relative to the air, ``w_i`` the rotor speeds from the lagged thrust. Two equations
(body x, y) fix v_a's in-plane part; the third unknown is fixed by assuming no vertical wind
(``(R v_a)_down = v_down``); ``|v_a|`` couples them and is found by a fixed-point iteration (a contraction:
its slope is c|v_a| / (c|v_a| + k) < 1). Then ``wind = v - R v_a``. Its force is the low-passed measured
F_aero rotated to NED (body z included only if WE_FORCE_Z = 1: that component depends on the thrust model).
Valid once the filter has settled (3 time constants) and while the thrust exceeds WE_MIN_THRUST of the
nominal weight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from autopilot.control.base import ControllerError, NominalModel, check_dt
from autopilot.model.frames import GRAVITY_M_S2, Vec3
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import VehicleState, Wrench, fast_init
from autopilot.model.vehicle import Airframe

AIR_DENSITY_KG_M3 = 1.225
"""The estimators' model air density (ISA sea level)."""

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("WE_LPF_HZ", 2.0, 0.01, 100.0, "Hz", "Drag estimator: low-pass cutoff of the measured aero force"),
    ParamSpec("WE_MIN_THRUST", 0.3, 0.0, 2.0, "-", "Estimates valid only above this fraction of the weight"),
    ParamSpec("WE_FORCE_Z", 0.0, 0.0, 1.0, "bool", "Drag estimator: 1 = include the body-z residual in the force"),
    ParamSpec("WE_P_C", 0.12, 1e-6, 1e3, "1/m", "Paper estimator: plank coefficient C of eq. 23"),
    ParamSpec("WE_P_N", 250.0, 1.0, 5000.0, "samples", "Paper estimator: averaging window N of eq. 28"),
    ParamSpec("WE_P_K", 0.5, 0.0, 100.0, "-", "Paper estimator: K of eq. 30"),
    ParamSpec("WE_P_VMIN", 0.5, 1e-3, 10.0, "m/s", "Paper estimator: floor of |V_est| in eq. 30's division"),
    ParamSpec("WE_P_MIN_SIN", 0.02, 1e-4, 0.5, "-", "Paper estimator: least |sin(tilt)| for eqs. 25-27"),
    ParamSpec("WE_P_USE_Z", 0.0, 0.0, 1.0, "bool", "Paper estimator: 1 = eq. 27 (vertical residual), 0 = eq. 26"),
)

WIND_ESTIMATOR_NAMES: tuple[str, ...] = ("paper", "drag")

_ZERO: Vec3 = (0.0, 0.0, 0.0)


@fast_init
@dataclass(frozen=True, slots=True)
class WindEstimate:
    """Estimated wind (air velocity, NED, m/s), the aerodynamic force on the vehicle (NED, N), validity."""

    wind_ned_m_s: Vec3
    force_ned_n: Vec3
    valid: bool


INVALID_ESTIMATE = WindEstimate(wind_ned_m_s=_ZERO, force_ned_n=_ZERO, valid=False)


@runtime_checkable
class WindEstimator(Protocol):
    name: str

    def reset(self) -> None: ...

    def update(self, state: VehicleState, applied: Wrench, dt_s: float) -> WindEstimate: ...


def _rotation(q: tuple[float, float, float, float]) -> tuple[float, ...]:
    w, x, y, z = q
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


class _AeroResidual:
    """The measured aerodynamic force in FRD, ``m f + T_lagged e3`` (shared by both estimators)."""

    def __init__(self, airframe: Airframe) -> None:
        self._kf = airframe.thrust_coefficient_n_per_rad2_s2
        self._n = len(airframe.motors)
        self._tau = airframe.motor_time_constant_s
        self.rotor_speed_rad_s = 0.0
        """Lagged speed of one rotor (all equal: the collective part)."""

    def reset(self) -> None:
        self.rotor_speed_rad_s = 0.0

    def thrust_n(self, applied: Wrench, dt_s: float) -> float:
        w_cmd = math.sqrt(max(applied.thrust_n, 0.0) / (self._n * self._kf))
        self.rotor_speed_rad_s += (1.0 - math.exp(-dt_s / self._tau)) * (w_cmd - self.rotor_speed_rad_s)
        return self._n * self._kf * self.rotor_speed_rad_s * self.rotor_speed_rad_s

    @property
    def rotor_speed_sum_rad_s(self) -> float:
        return self._n * self.rotor_speed_rad_s


class DragWindEstimator:
    """Disturbance-force observer from the IMU, inverted through the plant's drag model (see module doc)."""

    name = "drag"

    def __init__(self, params: ParamStore, airframe: Airframe, model: NominalModel | None = None) -> None:
        self._params = params
        self._fixed_model = model
        self._version = -1
        self._airframe = airframe
        cx, cy, cz = airframe.drag_area_frd_m2
        self._c = (0.5 * AIR_DENSITY_KG_M3 * cx, 0.5 * AIR_DENSITY_KG_M3 * cy, 0.5 * AIR_DENSITY_KG_M3 * cz)
        self._kd = airframe.rotor_drag_coefficient_n_s_per_rad_m
        self._residual = _AeroResidual(airframe)
        self._mass = airframe.mass_kg
        self._lpf_hz = 2.0
        self._min_thrust_n = 0.0
        self._use_fz = False
        self._sync()
        self.reset()

    def _sync(self) -> None:
        p = self._params
        if p.version != self._version:
            self._version = p.version
            self._mass = (self._fixed_model or NominalModel.from_params(p)).mass_kg
            self._lpf_hz = p.get("WE_LPF_HZ")
            self._min_thrust_n = p.get("WE_MIN_THRUST") * self._mass * GRAVITY_M_S2
            self._use_fz = p.get("WE_FORCE_Z") >= 0.5

    def reset(self) -> None:
        self._residual.reset()
        self._force_frd: Vec3 = _ZERO
        self._age_s = 0.0
        self._speed_air = 0.0
        self.last: WindEstimate = INVALID_ESTIMATE

    def update(self, state: VehicleState, applied: Wrench, dt_s: float) -> WindEstimate:
        check_dt(dt_s)
        self._sync()
        m = self._mass
        thrust = self._residual.thrust_n(applied, dt_s)
        fx, fy, fz = state.specific_force_frd_m_s2
        raw = (m * fx, m * fy, m * fz + thrust)
        k = 1.0 - math.exp(-2.0 * math.pi * self._lpf_hz * dt_s)
        f0, f1, f2 = self._force_frd
        f0 += k * (raw[0] - f0)
        f1 += k * (raw[1] - f1)
        f2 += k * (raw[2] - f2)
        self._force_frd = (f0, f1, f2)
        self._age_s += dt_s

        r = _rotation(state.q_ned_frd)
        fz_used = f2 if self._use_fz else 0.0
        force_ned = (r[0] * f0 + r[1] * f1 + r[2] * fz_used, r[3] * f0 + r[4] * f1 + r[5] * fz_used,
                     r[6] * f0 + r[7] * f1 + r[8] * fz_used)
        # invert the drag model for the air-relative velocity (body frame), no vertical wind assumed
        cx, cy = self._c[0], self._c[1]
        krot = self._kd * self._residual.rotor_speed_sum_rad_s
        vel = state.vel_ned_m_s
        s = self._speed_air
        vax = vay = vaz = 0.0
        r22 = r[8] if abs(r[8]) > 1e-3 else 1e-3
        for _ in range(30):
            dx = cx * s + krot
            dy = cy * s + krot
            vax = -f0 / dx if dx > 1e-12 else 0.0
            vay = -f1 / dy if dy > 1e-12 else 0.0
            vaz = (vel[2] - r[6] * vax - r[7] * vay) / r22
            s_new = math.sqrt(vax * vax + vay * vay + vaz * vaz)
            if abs(s_new - s) < 1e-7:
                s = s_new
                break
            s = s_new
        self._speed_air = s
        va_n = r[0] * vax + r[1] * vay + r[2] * vaz
        va_e = r[3] * vax + r[4] * vay + r[5] * vaz
        va_d = r[6] * vax + r[7] * vay + r[8] * vaz
        wind = (vel[0] - va_n, vel[1] - va_e, vel[2] - va_d)
        settle_s = 3.0 / (2.0 * math.pi * self._lpf_hz)
        valid = self._age_s >= settle_s and thrust >= self._min_thrust_n
        self.last = WindEstimate(wind_ned_m_s=wind, force_ned_n=force_ned, valid=valid)
        return self.last


class PaperWindEstimator:
    """The paper's plank-model estimator (V, eqs. 23-30), with the guards of the module docstring."""

    name = "paper"

    def __init__(self, params: ParamStore, airframe: Airframe, model: NominalModel | None = None) -> None:
        self._params = params
        self._fixed_model = model
        self._version = -1
        self._residual = _AeroResidual(airframe)
        self._mass = airframe.mass_kg
        self._c = 0.12
        self._n = 250
        self._k = 0.5
        self._vmin = 0.5
        self._min_sin = 0.02
        self._use_z = False
        self._min_thrust_n = 0.0
        self._buf_n: list[float] = []
        self._buf_e: list[float] = []
        self._sums = [0.0, 0.0]
        self._sync()
        self.reset()

    def _sync(self) -> None:
        p = self._params
        if p.version != self._version:
            self._version = p.version
            self._mass = (self._fixed_model or NominalModel.from_params(p)).mass_kg
            self._c = p.get("WE_P_C")
            n = int(round(p.get("WE_P_N")))
            if n < 1:
                raise ControllerError(f"WE_P_N must be >= 1, got {p.get('WE_P_N')!r}")
            if n != self._n:
                self._n = n
                self._buf_n, self._buf_e, self._idx, self._sums = [], [], 0, [0.0, 0.0]
            self._k = p.get("WE_P_K")
            self._vmin = p.get("WE_P_VMIN")
            self._min_sin = p.get("WE_P_MIN_SIN")
            self._use_z = p.get("WE_P_USE_Z") >= 0.5
            self._min_thrust_n = p.get("WE_MIN_THRUST") * self._mass * GRAVITY_M_S2

    def reset(self) -> None:
        self._residual.reset()
        self._buf_n = []
        self._buf_e = []
        self._idx = 0
        self._sums = [0.0, 0.0]
        self._est: tuple[float, float] = (0.0, 0.0)
        self.last: WindEstimate = INVALID_ESTIMATE

    def _plank_speed(self, residual: float, trig: float) -> float | None:
        """Eqs. 25-27: V with V|V| = residual / (C trig); None when the plate gives no information."""
        denom = self._c * trig
        if abs(denom) < 1e-12:
            return None
        ratio = residual / denom
        return math.copysign(math.sqrt(abs(ratio)), ratio)

    def _average(self, axis: int, buf: list[float], v_x: float, v_est: float, full: bool) -> float:
        """Eqs. 28-30 (normalised eq. 29, guarded eq. 30) on one component; returns the new V_est.

        The window sum is kept running (re-summed exactly once per window against rounding drift).
        """
        n = self._n
        k_k = min(1.0, self._k * abs(v_est - v_x) / max(abs(v_est), self._vmin)) if full else 0.0
        v_t = ((1.0 - k_k) * v_x + k_k * n * v_est) / ((1.0 - k_k) + k_k * n)
        sums = self._sums
        if full:
            sums[axis] += v_t - buf[self._idx]
            buf[self._idx] = v_t          # replace the oldest
            if self._idx == 0:
                sums[axis] = math.fsum(buf)
        else:
            sums[axis] += v_t
            buf.append(v_t)
        return sums[axis] / len(buf)

    def update(self, state: VehicleState, applied: Wrench, dt_s: float) -> WindEstimate:
        check_dt(dt_s)
        self._sync()
        m = self._mass
        thrust = self._residual.thrust_n(applied, dt_s)
        fx, fy, fz = state.specific_force_frd_m_s2
        r = _rotation(state.q_ned_frd)
        # eq. 24: x~ = x_a - x_m = R (f + (T/m) e3), NED
        ax, ay, az = fx, fy, fz + thrust / m
        xn = r[0] * ax + r[1] * ay + r[2] * az
        xe = r[3] * ax + r[4] * ay + r[5] * az
        xd = r[6] * ax + r[7] * ay + r[8] * az
        qw, qx, qy, qz = state.q_ned_frd
        phi = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        s_th = max(-1.0, min(1.0, 2.0 * (qw * qy - qz * qx)))
        theta = math.asin(s_th)
        psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        cpsi, spsi = math.cos(psi), math.sin(psi)
        x_fwd = cpsi * xn + spsi * xe
        x_right = -spsi * xn + cpsi * xe
        z_up = -xd                                               # the paper's z~ is up
        sth, sph = math.sin(theta), math.sin(phi)
        if self._use_z:                                          # eq. 27 on each axis
            v_fwd = self._plank_speed(z_up, sth * math.cos(theta)) if abs(sth) >= self._min_sin else None
            v_right = self._plank_speed(z_up, sph * math.cos(phi)) if abs(sph) >= self._min_sin else None
        else:                                                    # eq. 26 on each axis
            v_fwd = self._plank_speed(x_fwd, sth * sth) if abs(sth) >= self._min_sin else None
            v_right = self._plank_speed(x_right, sph * sph) if abs(sph) >= self._min_sin else None
        vel = state.vel_ned_m_s
        est_n, est_e = self._est
        # relative wind estimate in the heading frame, to fill an axis without information this sample
        rel_n, rel_e = est_n - vel[0], est_e - vel[1]
        if v_fwd is None:
            v_fwd = cpsi * rel_n + spsi * rel_e
        if v_right is None:
            v_right = -spsi * rel_n + cpsi * rel_e
        sample_n = vel[0] + cpsi * v_fwd - spsi * v_right
        sample_e = vel[1] + spsi * v_fwd + cpsi * v_right
        airborne = thrust >= self._min_thrust_n
        if airborne:
            full = len(self._buf_n) >= self._n
            est_n = self._average(0, self._buf_n, sample_n, est_n, full)
            est_e = self._average(1, self._buf_e, sample_e, est_e, full)
            if full:
                self._idx = (self._idx + 1) % self._n
            self._est = (est_n, est_e)
        # the plank force at the estimate (per heading axis), eq. 23 times m
        rel_f = cpsi * (est_n - vel[0]) + spsi * (est_e - vel[1])
        rel_r = -spsi * (est_n - vel[0]) + cpsi * (est_e - vel[1])
        f_f = m * self._c * rel_f * abs(rel_f) * sth * sth
        f_r = m * self._c * rel_r * abs(rel_r) * sph * sph
        force = (cpsi * f_f - spsi * f_r, spsi * f_f + cpsi * f_r, 0.0)
        valid = airborne and len(self._buf_n) >= self._n
        self.last = WindEstimate(wind_ned_m_s=(est_n, est_e, 0.0), force_ned_n=force, valid=valid)
        return self.last


def make_wind_estimator(name: str, params: ParamStore, airframe: Airframe) -> WindEstimator:
    """A wind estimator by name (one of :data:`WIND_ESTIMATOR_NAMES`); unknown -> ValueError listing them."""
    if name == "drag":
        return DragWindEstimator(params, airframe)
    if name == "paper":
        return PaperWindEstimator(params, airframe)
    raise ValueError(f"unknown wind estimator {name!r}; choose one of {', '.join(WIND_ESTIMATOR_NAMES)}")
