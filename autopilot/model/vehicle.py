"""The airframe description: the single source of vehicle truth.

An airframe is a TOML file (``autopilot/model/airframes/*.toml``); :func:`load_airframe` reads and
validates it into a frozen :class:`Airframe`. The plant (``sitl``) simulates it; the autopilot takes
its *nominal* model from it (which the paper's experiments deliberately perturb).

Motor order and spin directions are stated once, in the airframe file, and interpreted once, here:
``Motor.index`` is the motor's position in ``HIL_ACTUATOR_CONTROLS.controls[]``; ``Motor.yaw_sign``
is +1 for a rotor spinning counter-clockwise seen from above, whose drag reaction turns the body
clockwise (positive yaw torque about +z FRD).

A motor command ``u`` in [0, 1] maps linearly to the commanded rotor speed ``w = u * speed_max``;
thrust is ``k_f w^2`` and drag torque ``k_m w^2``. Both sides use :meth:`Airframe.command_to_speed_rad_s`
and :meth:`Airframe.speed_to_command`, so the mapping is defined in one place.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from autopilot.model.frames import GRAVITY_M_S2, Vec3

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

AIRFRAME_DIR = Path(__file__).parent / "airframes"
DEFAULT_AIRFRAME_PATH = AIRFRAME_DIR / "quad_x_paper.toml"


class AirframeError(ValueError):
    """An airframe file is missing a key, or a value has the wrong type or range.

    The message names the file, the key (dotted path) and the offending value.
    """


@dataclass(frozen=True, slots=True)
class Motor:
    index: int
    """Position in ``HIL_ACTUATOR_CONTROLS.controls[]`` (0-based)."""
    position_frd_m: Vec3
    spin: str
    """``"ccw"`` or ``"cw"`` seen from above."""

    @property
    def yaw_sign(self) -> float:
        """+1 if this rotor's drag reaction torque is along +z FRD (a CCW rotor), else -1."""
        return 1.0 if self.spin == "ccw" else -1.0


@dataclass(frozen=True, slots=True)
class SensorSpec:
    gyro_noise_density_rad_s_sqrt_hz: float
    gyro_bias_random_walk_rad_s2_sqrt_hz: float
    accel_noise_density_m_s2_sqrt_hz: float
    accel_bias_random_walk_m_s3_sqrt_hz: float
    mag_noise_gauss: float
    baro_noise_hpa: float
    gps_rate_hz: float
    gps_latency_s: float
    gps_horizontal_noise_m: float
    gps_vertical_noise_m: float
    gps_velocity_noise_m_s: float
    gyro_turn_on_bias_rad_s: float = 0.0
    """Standard deviation per axis of the gyro bias drawn at power-on (each reset)."""
    accel_turn_on_bias_m_s2: float = 0.0
    baro_drift_hpa_sqrt_s: float = 0.0
    """Random walk of the barometer's pressure offset (hPa per sqrt(s))."""
    gps_horizontal_correlated_m: float = 0.0
    """Standard deviation per axis of the GPS position error's time-correlated (first-order Gauss-Markov) part."""
    gps_vertical_correlated_m: float = 0.0
    gps_correlation_time_s: float = 1.0
    """Time constant of the Gauss-Markov GPS position error."""


AERO_EFFECTS: tuple[str, ...] = ("ground_effect", "inflow", "flapping")
"""The switchable rotor aerodynamic effects of the plant (:class:`RotorAero`), by name."""


@dataclass(frozen=True, slots=True)
class RotorAero:
    """The rotor aerodynamic effects beyond ``k_f w^2`` thrust and the H-force, each with its switch.

    The airframe file's ``[aero_effects]`` table (optional: without it every effect is off and
    unavailable). Per rotor ``i`` with hub air velocity ``v_i = v_air + w x r_i`` (FRD), axial inflow
    ``v_ax = -v_i,z`` (up through the disc, climbing positive) and in-plane part ``v_perp``:

    - ground effect (Cheeseman & Bennett 1955, ARC R&M 3021): thrust times ``1 / (1 - (R / 4 z)^2)``
      with ``z`` the hub's height above the ground plane, held at ``ground_effect_ratio_max`` for
      ``z`` nearer than the height where the formula reaches it (the formula diverges at ``z = R/4``);
    - inflow (blade-element momentum theory, linearised about hover; the form of RotorPy, Folk et al.
      2023, ``k_z`` and ``k_h``): thrust ``- k_z w v_ax`` (less thrust climbing, more descending) and
      translational lift ``+ k_h |v_perp|^2``;
    - blade flapping (Hoffmann et al. 2007, AIAA GNC 2007-6461; Mahony, Kumar & Corke 2012, IEEE RAM
      19(3)): the disc tilts away from ``v_perp`` by ``a_flap mu`` (``mu = |v_perp| / (w R)``), so the
      thrust ``T`` gets an in-plane part ``-T a_flap v_perp / (w R)`` at the hub, and the stiff hub adds the
      moment ``k_flap w (z_FRD x v_perp)`` (nose up flying forward; RotorPy's ``k_flap``). The airframe's
      rotor drag ``k_d`` is the identified, lumped in-plane drag (Martin & Salaun 2010; Mahony et al. 2012
      lump induced drag and flapping the same way), so with flapping on ``k_f a_flap / R`` of it is the
      tilted disc's (following the thrust) and the rest the H-force: ``k_f a_flap / R <= k_d``.
    """

    rotor_radius_m: float
    ground_effect: bool
    rotor_height_landed_m: float
    """Height of the rotor hubs above the ground plane when the vehicle rests on it (down = 0), level."""
    ground_effect_ratio_max: float
    """Upper limit of T / T_inf (a guard, not data: the formula diverges at z = R / 4)."""
    inflow: bool
    inflow_coefficient_n_s_per_rad_m: float
    """k_z: thrust lost per (rad/s of rotor speed x m/s of axial climb through the disc)."""
    translational_lift_coefficient_n_s2_per_m2: float
    """k_h: thrust gained per (m/s of in-plane hub airspeed)^2."""
    flapping: bool
    flapping_tilt_per_advance_ratio: float
    """a_flap: disc tilt (rad) per unit advance ratio mu."""
    flapping_moment_coefficient_nm_s_per_rad_m: float
    """k_flap: hub moment per (rad/s of rotor speed x m/s of in-plane hub airspeed)."""
    available: bool = True
    """False when the airframe file has no ``[aero_effects]`` table: no effect can be switched on."""

    @classmethod
    def unavailable(cls) -> RotorAero:
        """No ``[aero_effects]`` table: every effect off, no parameters."""
        return cls(0.0, False, 0.0, 1.0, False, 0.0, 0.0, False, 0.0, 0.0, available=False)

    @property
    def enabled(self) -> tuple[str, ...]:
        """The names of the effects switched on, in :data:`AERO_EFFECTS` order."""
        return tuple(n for n in AERO_EFFECTS if getattr(self, n))

    def with_effects(self, names: tuple[str, ...] | frozenset[str]) -> RotorAero:
        """The same parameters with exactly ``names`` switched on; ValueError for an unknown name, or
        any name when the airframe has no ``[aero_effects]`` table."""
        unknown = sorted(set(names) - set(AERO_EFFECTS))
        if unknown:
            raise ValueError(f"unknown aero effect(s) {', '.join(unknown)}; known: {', '.join(AERO_EFFECTS)}")
        if names and not self.available:
            raise ValueError(f"aero effect(s) {', '.join(sorted(names))} requested but the airframe file has "
                             f"no [aero_effects] table")
        return replace(self, ground_effect="ground_effect" in names, inflow="inflow" in names,
                       flapping="flapping" in names)


@dataclass(frozen=True, slots=True)
class Airframe:
    name: str
    mass_kg: float
    inertia_kg_m2: Vec3
    """Principal moments (I_roll, I_pitch, I_yaw) about FRD x, y, z."""
    inertia_products_kg_m2: Vec3
    """(Ixy, Ixz, Iyz); the full tensor is :attr:`inertia_tensor_kg_m2`."""
    arm_length_m: float
    thrust_coefficient_n_per_rad2_s2: float
    torque_coefficient_nm_per_rad2_s2: float
    motor_speed_max_rad_s: float
    motor_time_constant_s: float
    rotor_inertia_kg_m2: float
    motors: tuple[Motor, ...]
    """Sorted by ``index``."""
    drag_area_frd_m2: Vec3
    rotor_drag_coefficient_n_s_per_rad_m: float
    sensors: SensorSpec
    rotor_aero: RotorAero = RotorAero.unavailable()
    """Ground effect, inflow and flapping (the ``[aero_effects]`` table), each with its switch."""

    # ---- derived facts -------------------------------------------------------------------------
    @property
    def inertia_tensor_kg_m2(self) -> tuple[Vec3, Vec3, Vec3]:
        ixx, iyy, izz = self.inertia_kg_m2
        ixy, ixz, iyz = self.inertia_products_kg_m2
        return ((ixx, -ixy, -ixz), (-ixy, iyy, -iyz), (-ixz, -iyz, izz))

    @property
    def motor_thrust_max_n(self) -> float:
        return self.thrust_coefficient_n_per_rad2_s2 * self.motor_speed_max_rad_s**2

    @property
    def weight_n(self) -> float:
        return self.mass_kg * GRAVITY_M_S2

    @property
    def thrust_to_weight(self) -> float:
        return len(self.motors) * self.motor_thrust_max_n / self.weight_n

    @property
    def hover_speed_rad_s(self) -> float:
        """Rotor speed at which the motors together carry the weight."""
        return math.sqrt(self.weight_n / (len(self.motors) * self.thrust_coefficient_n_per_rad2_s2))

    @property
    def hover_command(self) -> float:
        """Motor command (0..1) that holds a hover, all motors equal."""
        return self.speed_to_command(self.hover_speed_rad_s)

    def command_to_speed_rad_s(self, command: float) -> float:
        """Commanded rotor speed for a motor command; commands outside [0, 1] are clipped."""
        if command <= 0.0:
            return 0.0
        if command >= 1.0:
            return self.motor_speed_max_rad_s
        return command * self.motor_speed_max_rad_s

    def speed_to_command(self, speed_rad_s: float) -> float:
        return min(1.0, max(0.0, speed_rad_s / self.motor_speed_max_rad_s))

    def thrust_to_command(self, thrust_n: float) -> float:
        """Motor command that makes one rotor produce ``thrust_n`` in steady state (clipped to [0, 1])."""
        if thrust_n <= 0.0:
            return 0.0
        return self.speed_to_command(math.sqrt(thrust_n / self.thrust_coefficient_n_per_rad2_s2))


# ---- loading and validation ------------------------------------------------------------------------

def _get(table: dict[str, Any], key: str, path: str, source: str) -> Any:
    if key not in table:
        raise AirframeError(f"{source}: missing key '{path}{key}'")
    return table[key]


def _number(table: dict[str, Any], key: str, path: str, source: str, lo: float, hi: float,
            lo_open: bool = False) -> float:
    value = _get(table, key, path, source)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise AirframeError(f"{source}: '{path}{key}' must be a number, got {value!r}")
    v = float(value)
    bad_lo = v <= lo if lo_open else v < lo
    if not math.isfinite(v) or bad_lo or v > hi:
        bracket = "(" if lo_open else "["
        raise AirframeError(f"{source}: '{path}{key}' = {value!r} is out of range {bracket}{lo}, {hi}]")
    return v


def _vec3(table: dict[str, Any], key: str, path: str, source: str, lo: float, hi: float,
          lo_open: bool = False) -> Vec3:
    value = _get(table, key, path, source)
    if not isinstance(value, list) or len(value) != 3:
        raise AirframeError(f"{source}: '{path}{key}' must be a list of 3 numbers, got {value!r}")
    items = {str(i): v for i, v in enumerate(value)}
    x, y, z = (_number(items, str(i), f"{path}{key}[", source, lo, hi, lo_open) for i in range(3))
    return (x, y, z)


def _table(doc: dict[str, Any], key: str, source: str) -> dict[str, Any]:
    value = _get(doc, key, "", source)
    if not isinstance(value, dict):
        raise AirframeError(f"{source}: '{key}' must be a table, got {value!r}")
    return value


def _motors(doc: dict[str, Any], source: str) -> list[Motor]:
    """The ``[[motor]]`` tables: four, indices 0..3 once each, two spinning each way; in index order."""
    motors_raw = _get(doc, "motor", "", source)
    if not isinstance(motors_raw, list) or len(motors_raw) != 4:
        raise AirframeError(f"{source}: 'motor' must be an array of 4 tables (a quadrotor), got {motors_raw!r}")
    motors = []
    for i, m in enumerate(motors_raw):
        path = f"motor[{i}]."
        if not isinstance(m, dict):
            raise AirframeError(f"{source}: 'motor[{i}]' must be a table, got {m!r}")
        index = _get(m, "index", path, source)
        if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index <= 3:
            raise AirframeError(f"{source}: '{path}index' must be an integer 0..3, got {index!r}")
        spin = _get(m, "spin", path, source)
        if spin not in ("ccw", "cw"):
            raise AirframeError(f"{source}: '{path}spin' must be \"ccw\" or \"cw\", got {spin!r}")
        pos = _vec3(m, "position_frd_m", path, source, -2.0, 2.0)
        motors.append(Motor(index=index, position_frd_m=pos, spin=spin))
    if sorted(m.index for m in motors) != [0, 1, 2, 3]:
        raise AirframeError(f"{source}: motor indices must be 0, 1, 2, 3 once each, got "
                            f"{[m.index for m in motors]!r}")
    if sum(m.yaw_sign for m in motors) != 0.0:
        raise AirframeError(f"{source}: two motors must spin 'ccw' and two 'cw', got {[m.spin for m in motors]!r}")
    motors.sort(key=lambda m: m.index)
    return motors


def _sensor_spec(sens: dict[str, Any], source: str) -> SensorSpec:
    """The ``[sensors]`` table."""
    def n(t: dict[str, Any], k: str, p: str, lo: float, hi: float, lo_open: bool = False) -> float:
        return _number(t, k, p, source, lo, hi, lo_open)

    return SensorSpec(
        gyro_noise_density_rad_s_sqrt_hz=n(sens, "gyro_noise_density_rad_s_sqrt_hz", "sensors.", 0.0, 1.0),
        gyro_bias_random_walk_rad_s2_sqrt_hz=n(sens, "gyro_bias_random_walk_rad_s2_sqrt_hz", "sensors.", 0.0, 1.0),
        accel_noise_density_m_s2_sqrt_hz=n(sens, "accel_noise_density_m_s2_sqrt_hz", "sensors.", 0.0, 10.0),
        accel_bias_random_walk_m_s3_sqrt_hz=n(sens, "accel_bias_random_walk_m_s3_sqrt_hz", "sensors.", 0.0, 10.0),
        mag_noise_gauss=n(sens, "mag_noise_gauss", "sensors.", 0.0, 1.0),
        baro_noise_hpa=n(sens, "baro_noise_hpa", "sensors.", 0.0, 10.0),
        gps_rate_hz=n(sens, "gps_rate_hz", "sensors.", 0.0, 100.0, lo_open=True),
        gps_latency_s=n(sens, "gps_latency_s", "sensors.", 0.0, 2.0),
        gps_horizontal_noise_m=n(sens, "gps_horizontal_noise_m", "sensors.", 0.0, 100.0),
        gps_vertical_noise_m=n(sens, "gps_vertical_noise_m", "sensors.", 0.0, 100.0),
        gps_velocity_noise_m_s=n(sens, "gps_velocity_noise_m_s", "sensors.", 0.0, 10.0),
        gyro_turn_on_bias_rad_s=n(sens, "gyro_turn_on_bias_rad_s", "sensors.", 0.0, 1.0),
        accel_turn_on_bias_m_s2=n(sens, "accel_turn_on_bias_m_s2", "sensors.", 0.0, 5.0),
        baro_drift_hpa_sqrt_s=n(sens, "baro_drift_hpa_sqrt_s", "sensors.", 0.0, 1.0),
        gps_horizontal_correlated_m=n(sens, "gps_horizontal_correlated_m", "sensors.", 0.0, 100.0),
        gps_vertical_correlated_m=n(sens, "gps_vertical_correlated_m", "sensors.", 0.0, 100.0),
        gps_correlation_time_s=n(sens, "gps_correlation_time_s", "sensors.", 0.0, 3600.0, lo_open=True),
    )


def airframe_from_dict(doc: dict[str, Any], source: str = "<airframe>") -> Airframe:
    """Validate a parsed airframe document; raises :class:`AirframeError` naming key and value."""
    name = _get(doc, "name", "", source)
    if not isinstance(name, str) or not name:
        raise AirframeError(f"{source}: 'name' must be a non-empty string, got {name!r}")
    body = _table(doc, "body", source)
    rotor = _table(doc, "rotor", source)
    aero = _table(doc, "aero", source)
    sens = _table(doc, "sensors", source)
    motors = _motors(doc, source)

    def n(t: dict[str, Any], k: str, p: str, lo: float, hi: float, lo_open: bool = False) -> float:
        return _number(t, k, p, source, lo, hi, lo_open)

    sensors = _sensor_spec(sens, source)
    products = body.get("inertia_products_kg_m2", [0.0, 0.0, 0.0])
    af = Airframe(
        name=name,
        mass_kg=n(body, "mass_kg", "body.", 0.0, 1000.0, lo_open=True),
        inertia_kg_m2=_vec3(body, "inertia_kg_m2", "body.", source, 0.0, 1000.0, lo_open=True),
        inertia_products_kg_m2=_vec3({"p": products}, "p", "body.inertia_products_kg_m2", source, -1000.0, 1000.0),
        arm_length_m=n(body, "arm_length_m", "body.", 0.0, 5.0, lo_open=True),
        thrust_coefficient_n_per_rad2_s2=n(rotor, "thrust_coefficient_n_per_rad2_s2", "rotor.", 0.0, 1.0, True),
        torque_coefficient_nm_per_rad2_s2=n(rotor, "torque_coefficient_nm_per_rad2_s2", "rotor.", 0.0, 1.0, True),
        motor_speed_max_rad_s=n(rotor, "speed_max_rad_s", "rotor.", 0.0, 1e5, lo_open=True),
        motor_time_constant_s=n(rotor, "time_constant_s", "rotor.", 0.0, 10.0, lo_open=True),
        rotor_inertia_kg_m2=n(rotor, "rotor_inertia_kg_m2", "rotor.", 0.0, 1.0),
        motors=tuple(motors),
        drag_area_frd_m2=_vec3(aero, "drag_area_frd_m2", "aero.", source, 0.0, 100.0),
        rotor_drag_coefficient_n_s_per_rad_m=n(aero, "rotor_drag_coefficient_n_s_per_rad_m", "aero.", 0.0, 1.0),
        sensors=sensors,
        rotor_aero=_rotor_aero(doc, source),
    )
    ra = af.rotor_aero
    tilt_share = (af.thrust_coefficient_n_per_rad2_s2 * ra.flapping_tilt_per_advance_ratio / ra.rotor_radius_m
                  if ra.available else 0.0)
    if tilt_share > af.rotor_drag_coefficient_n_s_per_rad_m:
        raise AirframeError(f"{source}: the flapping tilt's share of the rotor drag, k_f a_flap / R = "
                            f"{tilt_share:.3g} N s/(rad m), exceeds aero.rotor_drag_coefficient_n_s_per_rad_m = "
                            f"{af.rotor_drag_coefficient_n_s_per_rad_m!r} (check "
                            f"aero_effects.flapping.tilt_per_advance_ratio)")
    if af.thrust_to_weight <= 1.0:
        raise AirframeError(f"{source}: the motors cannot lift the vehicle: thrust-to-weight "
                            f"{af.thrust_to_weight:.2f} <= 1 (check rotor.thrust_coefficient_n_per_rad2_s2, "
                            f"rotor.speed_max_rad_s, body.mass_kg)")
    return af


def _flag(table: dict[str, Any], key: str, path: str, source: str) -> bool:
    value = _get(table, key, path, source)
    if not isinstance(value, bool):
        raise AirframeError(f"{source}: '{path}{key}' must be true or false, got {value!r}")
    return value


def _rotor_aero(doc: dict[str, Any], source: str) -> RotorAero:
    """The optional ``[aero_effects]`` table and its three sub-tables (all keys required when present)."""
    if "aero_effects" not in doc:
        return RotorAero.unavailable()
    top = _table(doc, "aero_effects", source)
    sub = {name: _get(top, name, "aero_effects.", source) for name in AERO_EFFECTS}
    for name, value in sub.items():
        if not isinstance(value, dict):
            raise AirframeError(f"{source}: 'aero_effects.{name}' must be a table, got {value!r}")
    ge, inflow, flap = sub["ground_effect"], sub["inflow"], sub["flapping"]
    pg, pi, pf = "aero_effects.ground_effect.", "aero_effects.inflow.", "aero_effects.flapping."
    return RotorAero(
        rotor_radius_m=_number(top, "rotor_radius_m", "aero_effects.", source, 0.0, 5.0, lo_open=True),
        ground_effect=_flag(ge, "enabled", pg, source),
        rotor_height_landed_m=_number(ge, "rotor_height_landed_m", pg, source, 0.0, 10.0, lo_open=True),
        ground_effect_ratio_max=_number(ge, "ratio_max", pg, source, 1.0, 10.0, lo_open=True),
        inflow=_flag(inflow, "enabled", pi, source),
        inflow_coefficient_n_s_per_rad_m=_number(inflow, "inflow_coefficient_n_s_per_rad_m", pi, source, 0.0, 1.0),
        translational_lift_coefficient_n_s2_per_m2=_number(inflow, "translational_lift_coefficient_n_s2_per_m2", pi,
                                                           source, 0.0, 10.0),
        flapping=_flag(flap, "enabled", pf, source),
        flapping_tilt_per_advance_ratio=_number(flap, "tilt_per_advance_ratio", pf, source, 0.0, 10.0),
        flapping_moment_coefficient_nm_s_per_rad_m=_number(flap, "moment_coefficient_nm_s_per_rad_m", pf, source,
                                                           0.0, 1.0),
    )


def load_airframe(path: str | Path | None = None) -> Airframe:
    """Load and validate an airframe TOML file (default: the paper's vehicle)."""
    p = Path(path) if path is not None else DEFAULT_AIRFRAME_PATH
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise AirframeError(f"{p}: cannot read airframe file: {exc.strerror or exc}") from exc
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise AirframeError(f"{p}: not valid TOML: {exc}") from exc
    return airframe_from_dict(doc, source=str(p))
