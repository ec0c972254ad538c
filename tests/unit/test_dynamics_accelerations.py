"""QuadDynamics.accelerations, the plant's per-frame output: the translational part of derivative()."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.model.frames import quat_from_euler, rotate_ned_to_frd
from autopilot.model.vehicle import Airframe, load_airframe
from sitl.physics.dynamics import DynamicsParams, QuadDynamics


@pytest.fixture(scope="module")
def airframe() -> Airframe:
    return load_airframe()


def test_accelerations_are_the_derivative_and_the_specific_force_its_body_view(airframe: Airframe) -> None:
    # GIVEN random states, rotor speeds heading for random targets, and random wind
    dyn = QuadDynamics(DynamicsParams.from_airframe(airframe))
    g = dyn.params.gravity_m_s2
    rng = np.random.default_rng(11)
    for _ in range(50):
        q = quat_from_euler(*rng.uniform(-1.0, 1.0, 3).tolist())
        s = (*rng.normal(0, 5, 3).tolist(), *rng.normal(0, 5, 3).tolist(), *q, *rng.normal(0, 3, 3).tolist())
        loads = dyn.rotor_loads(tuple(rng.uniform(0, 2500, 4).tolist()),  # type: ignore[arg-type]
                                tuple(rng.uniform(0, 2500, 4).tolist()))  # type: ignore[arg-type]
        wn, we, wd = rng.normal(0, 4, 3).tolist()
        # WHEN both are evaluated
        an, ae, ad, fx, fy, fz = dyn.accelerations(s, loads, wn, we, wd)
        d = dyn.derivative(s, loads, wn, we, wd)
        # THEN the acceleration is derivative()'s, bit for bit, and the specific force is R^T (a - g e_down)
        assert (an, ae, ad) == (d[3], d[4], d[5])
        expected = rotate_ned_to_frd(q, (an, ae, ad - g))
        assert (fx, fy, fz) == pytest.approx(expected, rel=1e-12, abs=1e-12)
