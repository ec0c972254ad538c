"""Soak, bounded (issue 15, item 4): ``benchmarks/soak.py`` for two minutes of simulated time at ``--speed max``:
every mission completes, the polling ground station sees no error, the simulator resends no storm of frames.
The hour-long run and its memory figures: ``python benchmarks/soak.py`` (README.md, Reliability).
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.system
ROOT = Path(__file__).resolve().parents[2]


def test_missions_back_to_back_at_max_speed_with_a_polling_ground_station() -> None:
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "soak.py"), "--sim-hours", "0.035", "--warmup", "30"],
                       capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    done = re.search(r"missions: (\d+)/(\d+) completed", r.stdout)
    assert done is not None and done.group(1) == done.group(2) and int(done.group(2)) >= 2, r.stdout
    assert "poller errors 0" in r.stdout, r.stdout
    resends = re.search(r"simulator frame resends (\d+)", r.stdout)
    assert resends is not None and int(resends.group(1)) < 20, r.stdout  # a storm would be thousands
