"""Typed records passed between the stages of the flight stack (PX4's ``msg/``, as frozen dataclasses).

Frames and units are in the field names (see :mod:`autopilot.model.frames`): NED world, FRD body,
scalar-first quaternions rotating FRD into NED, SI units.

The records built every frame carry :func:`fast_init` on top of ``@dataclass(frozen=True, slots=True)``:
the same frozen dataclass (``dataclasses.fields``, ``replace``, ``==``, ``hash``, ``repr`` unchanged,
assignment still raises ``FrozenInstanceError``), with an ``__init__`` about twice as fast.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import Enum
from typing import Any, TypeVar

from autopilot.model.frames import QUAT_IDENTITY, Quat, Vec3

ZERO3: Vec3 = (0.0, 0.0, 0.0)

_R = TypeVar("_R")


def fast_init(cls: type[_R]) -> type[_R]:
    """Give a frozen slots dataclass a faster ``__init__`` with the same signature and the same result.

    Why: a frozen dataclass's generated ``__init__`` stores each field with ``object.__setattr__(self, name,
    value)`` (the class's own ``__setattr__`` raises), a generic attribute store that looks the name up on
    the type every time: about 0.1 us per field, so a 16-field frame record costs 1.6 us to build, and the
    in-process loop builds a dozen records per frame. A slots class already holds, per field, the member
    descriptor that stores into that slot; calling its ``__set__`` directly skips the lookup and halves the
    cost. (A non-frozen dataclass, ``self.x = x``, is faster still, but would let any stage mutate a record
    another stage holds: not worth the last microseconds.)

    Use it on top of ``@dataclass(frozen=True, slots=True)`` (the order matters: slots make a new class)::

        @fast_init
        @dataclass(frozen=True, slots=True)
        class Wrench: ...

    Only for plain records: every field in ``__init__``, defaults but no ``default_factory``, no
    ``__post_init__`` (validated configs keep the dataclass ``__init__``); TypeError otherwise.
    """
    params = getattr(cls, "__dataclass_params__", None)
    if params is None or not params.frozen or "__slots__" not in cls.__dict__:
        raise TypeError(f"fast_init needs a @dataclass(frozen=True, slots=True) class, got {cls.__name__}")
    if hasattr(cls, "__post_init__"):
        raise TypeError(f"fast_init: {cls.__name__} has __post_init__; keep the dataclass __init__")
    flds = dataclasses.fields(cls)  # type: ignore[arg-type]
    if len(flds) != len(cls.__dataclass_fields__):  # type: ignore[attr-defined]
        raise TypeError(f"fast_init: {cls.__name__} has pseudo-fields (ClassVar/InitVar)")
    namespace: dict[str, Any] = {}
    args: list[str] = []
    body: list[str] = []
    for f in flds:
        if not f.init or f.kw_only or f.default_factory is not dataclasses.MISSING:
            raise TypeError(f"fast_init: {cls.__name__}.{f.name} must be a plain positional field")
        if f.default is dataclasses.MISSING:
            args.append(f.name)
        else:
            namespace[f"_default_{f.name}"] = f.default
            args.append(f"{f.name}=_default_{f.name}")
        namespace[f"_set_{f.name}"] = cls.__dict__[f.name].__set__  # the slot's member descriptor
        body.append(f"    _set_{f.name}(self, {f.name})\n")
    source = f"def __init__(self, {', '.join(args)}):\n" + ("".join(body) or "    pass\n")
    exec(source, namespace)  # generated from the field names only, as dataclasses does
    init = namespace["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__module__ = cls.__module__
    init.__annotations__ = dict(getattr(cls, "__init__").__annotations__)  # noqa: B009 (mypy: no method access)
    init.__doc__ = f"Build a {cls.__name__} (frozen; see autopilot.model.types.fast_init)."
    setattr(cls, "__init__", init)  # noqa: B010 (mypy: no method assignment)
    return cls


@fast_init
@dataclass(frozen=True, slots=True)
class VehicleState:
    """The state estimate the controllers act on (in SITL: the simulator's ground truth)."""

    time_s: float
    pos_ned_m: Vec3
    vel_ned_m_s: Vec3
    q_ned_frd: Quat = QUAT_IDENTITY
    rate_frd_rad_s: Vec3 = ZERO3
    specific_force_frd_m_s2: Vec3 = ZERO3
    """What an accelerometer measures (acceleration minus gravity, in FRD); used by the wind estimator."""


@fast_init
@dataclass(frozen=True, slots=True)
class TrajectoryPoint:
    """A flat-output setpoint at one time: position and its derivatives in NED, and yaw."""

    pos_ned_m: Vec3
    vel_ned_m_s: Vec3 = ZERO3
    acc_ned_m_s2: Vec3 = ZERO3
    jerk_ned_m_s3: Vec3 = ZERO3
    snap_ned_m_s4: Vec3 = ZERO3
    yaw_rad: float = 0.0
    yaw_rate_rad_s: float = 0.0
    yaw_acc_rad_s2: float = 0.0


@fast_init
@dataclass(frozen=True, slots=True)
class Wrench:
    """Collective thrust (along -z FRD, i.e. up for a level vehicle, >= 0) and body torques."""

    thrust_n: float
    torque_frd_nm: Vec3


@fast_init
@dataclass(frozen=True, slots=True)
class Saturation:
    """What the mixer could not deliver, fed back to the controllers (PX4 ``setSaturationStatus``).

    Each flag says the achieved value of that channel differs from the demand; ``*_high``/``*_low``
    tell the direction for the collective thrust.
    """

    thrust_high: bool = False
    thrust_low: bool = False
    roll: bool = False
    pitch: bool = False
    yaw: bool = False

    @property
    def any(self) -> bool:
        return self.thrust_high or self.thrust_low or self.roll or self.pitch or self.yaw


NO_SATURATION = Saturation()


@fast_init
@dataclass(frozen=True, slots=True)
class MixerOutput:
    """Motor commands (0..1, in motor index order) and what they achieve."""

    commands: tuple[float, float, float, float]
    thrusts_n: tuple[float, float, float, float]
    achieved: Wrench
    saturation: Saturation


class SpeedKind(Enum):
    """Which speed a DO_CHANGE_SPEED sets (guidance's override); the value is the name for messages."""

    HORIZONTAL = "horizontal"
    CLIMB = "climb"
    DESCENT = "descent"


def speed_kind_from_mav(speed_type: float) -> SpeedKind:
    """MAV_CMD_DO_CHANGE_SPEED param1 (SPEED_TYPE: 0 airspeed, 1 ground speed, 2 climb, 3 descent; NaN: 1) as a
    :class:`SpeedKind`. The one decoder, for the mission item and COMMAND_LONG/INT alike."""
    code = int(speed_type) if math.isfinite(speed_type) else 1
    return {2: SpeedKind.CLIMB, 3: SpeedKind.DESCENT}.get(code, SpeedKind.HORIZONTAL)
