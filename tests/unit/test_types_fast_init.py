"""autopilot.model.types.fast_init: the faster __init__ of the per-frame records keeps them frozen dataclasses."""

from __future__ import annotations

import dataclasses
import inspect
import pickle

import pytest

from autopilot.hil.records import HilActuatorControls, HilSensor
from autopilot.model.types import TrajectoryPoint, VehicleState, fast_init


def test_records_behave_as_the_dataclass_init_made_them() -> None:
    # GIVEN a record built positionally with defaults, and the same one built by keyword
    a = VehicleState(1.5, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3))
    b = VehicleState(time_s=1.5, pos_ned_m=(1.0, 2.0, 3.0), vel_ned_m_s=(0.1, 0.2, 0.3))
    # THEN fields, defaults, equality, hash, repr, replace and pickling are the dataclass ones
    assert a == b and hash(a) == hash(b)
    assert a.q_ned_frd == (1.0, 0.0, 0.0, 0.0) and a.rate_frd_rad_s == (0.0, 0.0, 0.0)
    assert repr(a).startswith("VehicleState(time_s=1.5, pos_ned_m=(1.0, 2.0, 3.0)")
    assert dataclasses.replace(a, time_s=2.0).time_s == 2.0
    assert pickle.loads(pickle.dumps(a)) == a
    assert [f.name for f in dataclasses.fields(HilSensor)][:2] == ["time_usec", "xacc"]
    assert list(inspect.signature(TrajectoryPoint).parameters)[0] == "pos_ned_m"


def test_records_stay_frozen() -> None:
    m = HilActuatorControls(10, (0.0,) * 16, 129, 1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.mode = 0  # type: ignore[misc]


def test_missing_and_unknown_arguments_raise_like_the_dataclass_init() -> None:
    with pytest.raises(TypeError, match="vel_ned_m_s"):
        VehicleState(0.0, (0.0, 0.0, 0.0))  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="speed"):
        VehicleState(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), speed=1.0)  # type: ignore[call-arg]


def test_only_plain_frozen_slots_records_are_accepted() -> None:
    @dataclasses.dataclass(frozen=True)
    class NoSlots:
        x: float

    @dataclasses.dataclass(slots=True)
    class NotFrozen:
        x: float

    @dataclasses.dataclass(frozen=True, slots=True)
    class Validated:
        x: float

        def __post_init__(self) -> None:
            pass

    @dataclasses.dataclass(frozen=True, slots=True)
    class Factory:
        x: list[float] = dataclasses.field(default_factory=list)

    for cls in (NoSlots, NotFrozen, Validated, Factory):
        with pytest.raises(TypeError):
            fast_init(cls)
