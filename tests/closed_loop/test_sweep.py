"""Sweeps of in-process flights: serial, on a Dask LocalCluster of 1 and 2 worker processes; failed and diverged
runs recorded; resuming from a partial results.csv (the real interruption: tests/system/test_sweep_dask.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from rich.console import Console

from sitl.experiments.sweep.driver import run_sweep, summarize
from sitl.experiments.sweep.expand import expand
from sitl.experiments.sweep.results import RESULTS_NAME, ResultsFile, read_rows
from sitl.experiments.sweep.run import run_one
from sitl.experiments.sweep.spec import parse_spec

pytestmark = pytest.mark.slow

SPEC = """
[sweep]
name = "small"
duration_s = 2.5
samples = 3
sample_seed = 11

[grid]
controller = ["fl", "adaptive"]

[base]
nominal = "paper"

[random]
wind_speed_m_s = {uniform = [0.0, 2.0]}
wind_from_deg = {uniform = [0.0, 360.0]}
turbulence_m_s = {uniform = [0.2, 0.5]}
noise_scale = {choice = [0.0, 1.0]}
"""

FAILING = """
[sweep]
name = "failing"
duration_s = 3.0
diverge_m = 1.0

[grid]
motor_tau_s = [0.03, 0.6]
mass_scale = [1.0, 200.0]
"""


def sorted_rows(out: Path) -> list[str]:
    return sorted((out / RESULTS_NAME).read_text(encoding="utf-8").splitlines()[1:])


def quiet() -> Console:
    return Console(stderr=True, quiet=True)


def test_rows_are_the_same_serially_and_on_one_and_two_local_workers(tmp_path: Path) -> None:
    spec = parse_spec(SPEC, "small.toml")
    outcomes = {}
    for workers in (0, 1, 2):
        outcomes[workers] = run_sweep(spec, tmp_path / f"w{workers}", workers=workers, console=quiet(), quiet=True)
    assert all(o.flown == 6 and o.failed == 0 and o.skipped == 0 for o in outcomes.values())
    serial = sorted_rows(tmp_path / "w0")
    assert len(serial) == 6 and len({r.split(",")[0] for r in serial}) == 6
    assert sorted_rows(tmp_path / "w1") == serial
    assert sorted_rows(tmp_path / "w2") == serial
    # the flights differ (wind, seeds, controllers): the equality above is not between constants
    assert len({r.split(",")[-7] for r in serial}) == 6


def test_failed_and_diverged_runs_are_rows_and_the_sweep_goes_on(tmp_path: Path) -> None:
    spec = parse_spec(FAILING, "failing.toml")
    outcome = run_sweep(spec, tmp_path, workers=2, console=quiet(), quiet=True)
    assert outcome.flown == 4 and outcome.failed == 3
    rows = {(r["motor_tau_s"], r["mass_scale"]): r for r in read_rows(tmp_path / RESULTS_NAME)}
    assert rows[("0.03", "1.0")]["status"] == "ok" and rows[("0.03", "1.0")]["error"] == ""
    assert float(rows[("0.03", "1.0")]["max_pos_m"]) < 1.0
    diverged = rows[("0.6", "1.0")]
    assert diverged["status"] == "diverged" and "> diverge_m 1 m" in diverged["error"]
    assert float(diverged["max_pos_m"]) > 1.0
    for tau in ("0.03", "0.6"):
        failed = rows[(tau, "200.0")]
        assert failed["status"] == "failed" and "NOM_MASS = 36.0 is out of range" in failed["error"]
        assert failed["rms_pos_m"] == ""
    records = summarize(spec, tmp_path, quiet())
    assert len(records) == 4 and (tmp_path / "figures" / "metrics_by_group.png").stat().st_size > 0


def test_a_partial_results_csv_is_resumed_without_flying_its_runs_again(tmp_path: Path) -> None:
    spec = parse_spec(SPEC, "small.toml")
    full = tmp_path / "full"
    run_sweep(spec, full, workers=0, console=quiet(), quiet=True)
    part = tmp_path / "part"
    configs = expand(spec)
    with ResultsFile(part / RESULTS_NAME, spec.metrics) as f:  # two runs done before the "interruption"
        f.append(run_one(configs[4]))
        f.append(run_one(configs[1]))
    outcome = run_sweep(spec, part, workers=0, console=quiet(), quiet=True)
    assert (outcome.skipped, outcome.flown) == (2, 4)
    assert sorted_rows(part) == sorted_rows(full)
    again = run_sweep(spec, part, workers=2, console=quiet(), quiet=True)
    assert (again.skipped, again.flown) == (6, 0)
    assert sorted_rows(part) == sorted_rows(full)
