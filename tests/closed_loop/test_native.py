"""The compiled hot path (autopilot.native): it runs what it says it runs, and compiled equals pure, bit for bit.

The golden-flight test flies in whatever mode this process runs (compiled after ``make``, pure otherwise);
here the same flights are flown again in a child process with ``QUADPILOT_PURE=1`` and must give the same
digests, so the compiled and the pure build are both held to the one golden.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from autopilot import native

ROOT = Path(__file__).resolve().parents[2]


def test_status_says_what_runs() -> None:
    status = native.status()
    for mod in native.COMPILED_MODULES:
        path = importlib.import_module(mod).__file__ or ""
        is_ext = path.endswith(tuple(importlib.machinery.EXTENSION_SUFFIXES))
        assert is_ext == (mod in status.compiled), f"{mod} loaded from {path}; status: {status.describe()}"
    assert (status.pure_reason is None) == bool(status.compiled)


def _fly_child(env_pure: bool) -> dict[str, str]:
    env = dict(os.environ)
    env.pop(native.PURE_ENV, None)
    if env_pure:
        env[native.PURE_ENV] = "1"
    out = subprocess.run([sys.executable, "-m", "tests.golden.flights", "--only", "mission_wind",
                          "--only", "paper_adaptive_helix"], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600, check=True)
    return json.loads(out.stdout)


def test_pure_build_flies_the_golden_flights_bit_identical() -> None:
    golden = json.loads((ROOT / "tests" / "golden" / "digests.json").read_text(encoding="utf-8"))
    if not native.status().compiled:
        pytest.skip(f"nothing to compare: this build is {native.status().describe()}")
    pure = _fly_child(env_pure=True)
    assert pure == {k: golden[k] for k in pure}, "the pure-Python build flies differently from the golden"
