"""What every controller shares: the :class:`Controller` protocol and the nominal model it believes in.

A controller turns the state estimate and a flat-output setpoint into a :class:`~autopilot.model.types.Wrench`
(collective thrust along -z FRD and body torques); the :class:`~autopilot.control.mixer.Mixer` turns that into
motor commands and reports :class:`~autopilot.model.types.Saturation`, which the next ``update`` receives so
that adaptation and integrators can freeze while the motors cannot deliver.

External disturbance force: every controller has ``set_disturbance_force_ned(force_ned_n)``. The force
(N, NED, acting *on* the vehicle, e.g. the wind force estimated by
:mod:`autopilot.control.wind_estimator`) is cancelled in the position loop: the thrust vector is asked to
produce ``m * a_cmd - m * g * e3 - force`` instead of ``m * a_cmd - m * g * e3``. It is held until set
again; ``reset()`` clears it.

Conventions (see :mod:`autopilot.model.frames`): NED world, FRD body, ZYX Euler angles (roll right wing down,
pitch nose up, yaw clockwise from above), SI units. The paper writes its vertical axis up; each
controller converts it once, where it reads the state (commented there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from autopilot.model.frames import Vec3
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.types import NO_SATURATION, Saturation, TrajectoryPoint, VehicleState, Wrench
from autopilot.model.vehicle import Airframe

PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("NOM_MASS", 0.18, 0.005, 20.0, "kg", "Nominal vehicle mass the controllers assume (paper VI.A: 0.18)"),
    ParamSpec("NOM_IXX", 0.00025, 1e-6, 1.0, "kg m^2", "Nominal roll moment of inertia (paper VI.A: I_roll 0.00025)"),
    ParamSpec("NOM_IYY", 0.00025, 1e-6, 1.0, "kg m^2", "Nominal pitch moment of inertia (paper VI.A: I_pitch 0.00025)"),
    ParamSpec("NOM_IZZ", 0.00037, 1e-6, 1.0, "kg m^2", "Nominal yaw moment of inertia (paper VI.A: I_yaw 0.00037)"),
    ParamSpec("NOM_MR", 0.0, -0.5, 0.5, "kg m",
              "Nominal m*r, mass times the offset r of the centre of mass from the rotor plane (paper alpha5)"),
    ParamSpec("NOM_DRAG_XY", 0.0212, 0.0, 10.0, "N s/m",
              "Nominal linear horizontal drag (rotor drag k_d * sum of hover speeds), fed forward on v_des"),
)
"""The nominal model. Defaults equal ``quad_x_paper.toml`` (whose centre of mass is in the rotor plane;
NOM_DRAG_XY = 3e-6 N s/(rad m) x 4 rotors x 1769 rad/s hover speed). NOM_DRAG_XY is beyond the paper
(its model has no drag): set it to 0 for the paper's drag-free model."""


class ControllerError(ValueError):
    """Invalid input to a controller (a non-positive ``dt_s``, a non-finite state); names field and value."""


@dataclass(frozen=True, slots=True)
class NominalModel:
    """The rigid-body model a controller inverts (paper II, eq. 7's alpha = [m, I_roll, I_pitch, I_yaw, m r])."""

    mass_kg: float
    inertia_kg_m2: Vec3
    """Principal moments (I_roll, I_pitch, I_yaw) about FRD x, y, z."""
    mass_offset_kg_m: float = 0.0
    """m * r (paper alpha5): r is the distance of the centre of mass from the rotor plane; the paper's
    potential P = m g r (cos phi + cos theta) gives the pendulum torques -m g r sin(angle) of eq. 4."""
    linear_drag_n_s_m: float = 0.0
    """Horizontal drag force per unit air-relative speed (N s/m); the controllers feed forward
    ``-linear_drag * v_des`` (horizontal) as a known disturbance force. Not in the paper's model."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0.0):
            raise ControllerError(f"NominalModel.mass_kg must be > 0, got {self.mass_kg!r}")
        for axis, value in zip("xyz", self.inertia_kg_m2, strict=True):
            if not (math.isfinite(value) and value > 0.0):
                raise ControllerError(f"NominalModel.inertia_kg_m2[{axis}] must be > 0, got {value!r}")
        if not math.isfinite(self.mass_offset_kg_m):
            raise ControllerError(f"NominalModel.mass_offset_kg_m must be finite, got {self.mass_offset_kg_m!r}")
        if not (math.isfinite(self.linear_drag_n_s_m) and self.linear_drag_n_s_m >= 0.0):
            raise ControllerError(f"NominalModel.linear_drag_n_s_m must be >= 0, got {self.linear_drag_n_s_m!r}")

    @property
    def alpha(self) -> tuple[float, float, float, float, float]:
        """The paper's parameter vector (eq. 7): [m, I_roll, I_pitch, I_yaw, m r]."""
        ixx, iyy, izz = self.inertia_kg_m2
        return (self.mass_kg, ixx, iyy, izz, self.mass_offset_kg_m)

    @classmethod
    def from_alpha(cls, alpha: tuple[float, float, float, float, float], linear_drag_n_s_m: float = 0.0,
                   ) -> NominalModel:
        return cls(mass_kg=alpha[0], inertia_kg_m2=(alpha[1], alpha[2], alpha[3]), mass_offset_kg_m=alpha[4],
                   linear_drag_n_s_m=linear_drag_n_s_m)

    @classmethod
    def from_airframe(cls, airframe: Airframe) -> NominalModel:
        """The airframe's true mass, principal inertias and hover rotor drag (centre of mass in the rotor plane)."""
        drag = airframe.rotor_drag_coefficient_n_s_per_rad_m * len(airframe.motors) * airframe.hover_speed_rad_s
        return cls(mass_kg=airframe.mass_kg, inertia_kg_m2=airframe.inertia_kg_m2, mass_offset_kg_m=0.0,
                   linear_drag_n_s_m=drag)

    @classmethod
    def from_params(cls, params: ParamStore) -> NominalModel:
        """From NOM_MASS, NOM_IXX, NOM_IYY, NOM_IZZ, NOM_MR, NOM_DRAG_XY."""
        return cls(mass_kg=params.get("NOM_MASS"),
                   inertia_kg_m2=(params.get("NOM_IXX"), params.get("NOM_IYY"), params.get("NOM_IZZ")),
                   mass_offset_kg_m=params.get("NOM_MR"), linear_drag_n_s_m=params.get("NOM_DRAG_XY"))


@runtime_checkable
class Controller(Protocol):
    """A position-and-yaw tracking controller: state + setpoint -> thrust and body torques.

    ``update`` is called once per control period (500 Hz) with the mixer's saturation report from the
    previous period. Pure: no clocks; the time step is passed in.
    """

    name: str

    def reset(self) -> None:
        """Forget all internal state (filters, adaptation back to the nominal model, disturbance force)."""
        ...

    def update(self, state: VehicleState, setpoint: TrajectoryPoint, dt_s: float,
               saturation: Saturation = NO_SATURATION) -> Wrench:
        """The wrench to apply now. Raises :class:`ControllerError` for ``dt_s <= 0``."""
        ...

    def set_disturbance_force_ned(self, force_ned_n: Vec3) -> None:
        """An external force (N, NED, acting on the vehicle) to cancel from now on; (0, 0, 0) to stop."""
        ...


def check_dt(dt_s: float) -> float:
    """Validate a control period."""
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        raise ControllerError(f"dt_s must be a finite positive time step, got {dt_s!r}")
    return dt_s


def check_force(force_ned_n: Vec3) -> Vec3:
    if len(force_ned_n) != 3 or not all(math.isfinite(f) for f in force_ned_n):
        raise ControllerError(f"force_ned_n must be 3 finite numbers (N, NED), got {force_ned_n!r}")
    return (float(force_ned_n[0]), float(force_ned_n[1]), float(force_ned_n[2]))
