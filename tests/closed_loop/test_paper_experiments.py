"""The paper's experiments (sitl.experiments.paper) on shortened flights: targets (a)-(c) and metrics.json."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import pytest

from autopilot.model.vehicle import Airframe
from sitl.experiments.paper import (
    PINNED_KEYS,
    PaperSetup,
    add_arguments,
    alpha_settles,
    helix_metrics,
    main,
    run_experiments,
    run_paper,
)

HELIX_FLIGHTS = ["fl_nominal_helix", "fl_wrong_params_helix", "adaptive_wrong_params_helix"]


@pytest.fixture(scope="module")
def quick_helix(airframe: Airframe) -> dict[str, dict[str, Any]]:
    results = run_experiments(airframe, PaperSetup.quick(), only=HELIX_FLIGHTS)
    return {name: {**helix_metrics(f), "settles": alpha_settles(f), "flight": f}
            for name, f in results.flights.items()}


def test_a_feedback_linearization_follows_the_helix(quick_helix: dict[str, dict[str, Any]]) -> None:
    a = quick_helix["fl_nominal_helix"]
    assert a["rms_pos_m"] <= 0.01  # the paper: "the system exactly follows the trajectory"
    assert a["z_ss_err_m"] <= 0.005


def test_b_wrong_parameters_leave_a_steady_z_error(quick_helix: dict[str, dict[str, Any]]) -> None:
    b = quick_helix["fl_wrong_params_helix"]
    # m_hat = 0.05 for 0.18: the altitude loop must make up g (m / m_hat - 1): a sag of about 1 m at Kp_z = 25
    assert 0.8 <= b["z_ss_err_m"] <= 1.2
    assert b["flight"].z_ss_err_signed_m < 0.0  # below the setpoint


def test_c_adaptive_removes_the_z_error(quick_helix: dict[str, dict[str, Any]], airframe: Airframe) -> None:
    b, c = quick_helix["fl_wrong_params_helix"], quick_helix["adaptive_wrong_params_helix"]
    assert c["z_ss_err_m"] <= 0.1 * b["z_ss_err_m"]
    alpha = c["alpha_final"]
    assert len(alpha) == 5 and all(math.isfinite(x) for x in alpha)
    assert abs(alpha[0] - airframe.mass_kg) <= 0.1 * airframe.mass_kg
    history = c["flight"].alpha_hat
    assert (history[:, 0] > 0.0).all() and (history[:, 1:4] > 0.0).all()


def test_metrics_json_and_figures_of_a_short_run(airframe: Airframe, tmp_path: Path) -> None:
    tiny = PaperSetup(helix_duration_s=3.0, wind_duration_s=2.5, hold_after_s=0.2,
                      cubic_end_ned_m=(0.6, 0.4, -2.2), waypoints_ned_m=((0.0, 0.0, -2.0), (0.5, 0.0, -2.0),
                                                                       (0.5, 0.5, -2.0)))
    metrics = run_paper(tmp_path, airframe, tiny)
    doc = json.loads((tmp_path / "metrics.json").read_text(encoding="utf-8"))
    assert doc == json.loads(json.dumps(metrics))
    for block, keys in PINNED_KEYS.items():
        assert set(doc[block]) == set(keys), block
    for block in ("fl_nominal_helix", "fl_wrong_params_helix", "adaptive_wrong_params_helix", "cubic_two_points",
                  "waypoints"):
        assert all(math.isfinite(doc[block][k]) and doc[block][k] >= 0.0 for k in ("rms_pos_m", "max_pos_m"))
    assert len(doc["adaptive_wrong_params_helix"]["alpha_final"]) == 5
    w = doc["wind_estimator"]
    assert w["wind_true_m_s"] == [3.0, 0.0, 0.0] and len(w["wind_est_m_s"]) == 3
    assert "wind_estimator_paper" in doc or "wind_estimator_drag" in doc
    assert all(isinstance(v, bool) for v in doc["targets"].values())
    assert "helix" in doc["setup"] and doc["notes"]
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    for name in ("fl_nominal_helix_position.png", "fl_nominal_helix_velocity.png", "fl_nominal_helix_path3d.png",
                 "adaptive_alpha.png", "wind_estimates.png", "waypoints_path3d.png", "cubic_two_points_position.png"):
        assert name in pngs
    assert all((tmp_path / p).stat().st_size > 10_000 for p in pngs)


def test_cli_options_and_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(["--out", str(tmp_path), "--quick", "--no-figures"])
    assert args.quick and args.no_figures and args.out == tmp_path
    assert main(["--out", str(tmp_path), "--airframe", str(tmp_path / "missing.toml")]) == 2
    assert "--airframe" in capsys.readouterr().err
    assert not (tmp_path / "metrics.json").exists()
