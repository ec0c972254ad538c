"""Characterisation: the golden flights (tests/golden) give byte-identical frame logs.

A refactor must not change a single flight. A deliberate behaviour change regenerates ``digests.json`` with
``python -m tests.golden.flights --write`` in its own commit, with the reason in the message.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from autopilot.model.vehicle import Airframe  # noqa: E402
from tests.golden.flights import DIGESTS, FLIGHTS, digest  # noqa: E402


@pytest.mark.parametrize("name", sorted(FLIGHTS))
def test_golden_flight_log_is_byte_identical(name: str, airframe: Airframe, tmp_path: Path) -> None:
    expected = json.loads(DIGESTS.read_text(encoding="utf-8"))[name]
    log = FLIGHTS[name](airframe, tmp_path)
    assert digest(log) == expected, f"golden flight {name} changed (frame log kept at {log})"
