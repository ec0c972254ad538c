"""Lossy links (issue 15, item 2), bounded: through the seeded lossy proxy (25 % loss each way, 5 % duplicated, 5 %
reordered), a 100-item mission uploads and downloads identical and the parameter list is complete, for 2 seeds;
the CLI says how many retries it needed. No timing assertion: ``benchmarks/bench_lossy_link.py`` measures speed.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from lossy_proxy import LossyProxy
from stack import Stack
from test_reliability_storage import mission

from groundstation.client import VehicleClient
from groundstation.missionfile import HomePosition, Mission, format_wpl, parse_mission, same_items

pytestmark = pytest.mark.system
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    with Stack(tmp_path_factory.mktemp("lossy"), speed="5") as s:
        yield s


@pytest.mark.parametrize("seed", [1, 2])
def test_100_items_up_and_down_and_all_params_through_25_percent_loss(stack: Stack, seed: int) -> None:
    items = mission(100)
    with LossyProxy(("127.0.0.1", stack.gcs_port), loss=0.25, duplicate=0.05, reorder=0.05, seed=seed) as proxy, \
            VehicleClient(proxy.url, sysid=stack.sysid) as c:
        c.connect(20.0)
        c.upload_mission(items)
        up = c.last_transfer
        got = c.download_mission()
        down = c.last_transfer
        params = c.param_list()
        assert same_items(got, items) == []
        assert up is not None and down is not None and up.retries > 0 and down.retries > 0  # losses were recovered
        assert [p.index for p in params] == list(range(len(params))) and len(params) > 10  # complete
    assert proxy.stats.up.dropped > 0 and proxy.stats.down.dropped > 0
    assert proxy.stats.down.duplicated > 0 and proxy.stats.down.reordered > 0


def test_the_cli_says_how_many_retries_it_needed(stack: Stack, tmp_path: Path) -> None:
    path = tmp_path / "m.waypoints"
    path.write_text(format_wpl(Mission(items=tuple(mission(30)), home=HomePosition(47.397742, 8.545594, 488.0))))
    with LossyProxy(("127.0.0.1", stack.gcs_port), loss=0.25, duplicate=0.05, reorder=0.05, seed=3) as proxy:
        def cli(*argv: str) -> str:
            r = subprocess.run([sys.executable, "-m", "groundstation", "--connect", proxy.url, *argv],
                               capture_output=True, text=True, timeout=120, cwd=ROOT)
            assert r.returncode == 0, r.stderr
            return r.stdout
        up = cli("mission", "upload", str(path))
        down = cli("mission", "download", str(tmp_path / "back.waypoints"))
    pattern = r"\((\d+) retr(y|ies), RTT ([0-9.]+ ms|not measured), [0-9.]+ s\)"
    assert re.search(pattern, up) and re.search(pattern, down), (up, down)
    assert "RTT not measured" not in down, down  # a download times its requests (an upload maybe not: lost)
    back = parse_mission((tmp_path / "back.waypoints").read_text(), "wpl", "back")
    assert same_items(back.items, mission(30)) == []
