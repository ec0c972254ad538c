"""Shared fixtures: the default airframe and seeded random generators."""

from __future__ import annotations

import numpy as np
import pytest

from autopilot.model.vehicle import Airframe, load_airframe


@pytest.fixture(scope="session")
def airframe() -> Airframe:
    return load_airframe()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)
