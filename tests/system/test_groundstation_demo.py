"""``python -m groundstation demo`` (what ``make demo`` runs): flies the square, lands, writes the plot, a .tlog
that pymavlink's mavlogdump reads, and the summary."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.system, pytest.mark.slow]
ROOT = Path(__file__).resolve().parents[2]


def test_demo_flies_lands_and_writes_plot_tlog_summary(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    r = subprocess.run([sys.executable, "-m", "groundstation", "demo", "--out", str(out)], capture_output=True,
                       text=True, timeout=240, cwd=ROOT)
    assert r.returncode == 0, f"{r.stdout}\n{r.stderr}"
    for label in ("duration", "distance flown", "waypoints reached", "tracking error", "stack stopped"):
        assert label in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["landed"] is True and summary["waypoints_reached"] == summary["waypoints_total"] == 6
    assert 60.0 < summary["distance_m"] < 150.0  # a 20 m square at 5 m, with the climb and descent
    assert 4.5 < summary["max_alt_m"] < 6.0
    png = (out / "flight.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    dump = subprocess.run([sys.executable, "-m", "pymavlink.tools.mavlogdump", "--types", "MISSION_ITEM_REACHED",
                           str(out / "flight.tlog")], capture_output=True, text=True, timeout=60)
    reached = [line for line in dump.stdout.splitlines() if "MISSION_ITEM_REACHED" in line]
    assert dump.returncode == 0 and len(reached) >= 6, dump.stdout + dump.stderr
