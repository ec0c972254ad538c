"""The sweep's pure parts: spec parsing and validation, expansion, run keys, metrics, results.csv resumption."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sitl.experiments.sweep import metrics as m
from sitl.experiments.sweep.expand import expand, run_key
from sitl.experiments.sweep.results import ResultsError, ResultsFile, columns, read_rows
from sitl.experiments.sweep.run import make_row, run_params, run_wind
from sitl.experiments.sweep.spec import AXES, METRICS, SweepSpecError, estimator_values, parse_spec

SPEC = """
[sweep]
name = "t"
duration_s = 2.0
samples = 3
sample_seed = 5

[base]
nominal = "paper"

[grid]
controller = ["fl", "adaptive"]
mass_scale = [1.0, 2.0]

[random]
wind_speed_m_s = {uniform = [0.0, 3.0]}
turbulence_m_s = {choice = [0.0, 0.5]}
"""


def spec_error(text: str, tmp_path: Path | None = None) -> str:
    with pytest.raises(SweepSpecError) as info:
        parse_spec(text, "s.toml", tmp_path)
    return str(info.value)


def test_grid_times_samples_with_common_random_numbers() -> None:
    configs = expand(parse_spec(SPEC, "s.toml"))
    assert len(configs) == 2 * 2 * 3
    assert len({c.key for c in configs}) == 12
    # every grid point flies the same three samples, and the plant's seed is the sample's index
    by_point: dict[tuple[str, float], list[tuple[float, float, int]]] = {}
    for c in configs:
        by_point.setdefault((c.controller, c.mass_scale), []).append((c.wind_speed_m_s, c.turbulence_m_s, c.seed))
    samples = list(by_point.values())
    assert all(s == samples[0] for s in samples)
    assert [s[2] for s in samples[0]] == [0, 1, 2]
    assert all(0.0 <= w <= 3.0 and t in (0.0, 0.5) for w, t, _ in samples[0])
    assert {c.nominal for c in configs} == {"paper"}


def test_run_keys_are_stable_and_follow_every_input() -> None:
    a = expand(parse_spec(SPEC, "s.toml"))
    reordered = SPEC.replace('controller = ["fl", "adaptive"]', 'controller = ["adaptive", "fl"]')
    b = expand(parse_spec(reordered, "other-name.toml"))
    assert {c.key for c in a} == {c.key for c in b}  # the key is the config's, not the file's or the order's
    assert a[0].key == run_key(a[0])
    longer = expand(parse_spec(SPEC.replace("duration_s = 2.0", "duration_s = 2.5"), "s.toml"))
    assert not {c.key for c in a} & {c.key for c in longer}
    reseeded = expand(parse_spec(SPEC.replace("sample_seed = 5", "sample_seed = 6"), "s.toml"))
    assert {c.key for c in a} != {c.key for c in reseeded}


@pytest.mark.parametrize("text,needle", [
    ("[sweep]\nduration_s = 1.0\n[grid]\ncontroller = ['fl', 'pid']", "s.toml: grid.controller[1]: must be one of"),
    ("[sweep]\nduration_s = 1.0\n[grid]\nwind = [1.0]", "grid.wind: unknown axis"),
    ("[sweep]\nduration_s = 1.0\n[base]\nseed = 1\n[grid]\nseed = [1, 2]", "grid.seed: axis already given in [base]"),
    ("[sweep]\nduration_s = 1.0\n[random]\nwind_speed_m_s = {gamma = [1, 2]}", "random.wind_speed_m_s.gamma"),
    ("[sweep]\nduration_s = 1.0\n[random]\nwind_speed_m_s = {uniform = [3, 1]}", "needs lo <= hi"),
    ("[sweep]\nduration_s = 1.0\n[random]\ncontroller = {uniform = [0, 1]}", "use choice"),
    ("[sweep]\nduration_s = 1.0\n[base]\nwind_speed_m_s = -1.0", "base.wind_speed_m_s: must be finite and >= 0"),
    ("[sweep]\nduration_s = 1.0\n[base]\ntrajectory = 'loop'", "base.trajectory: unknown trajectory 'loop'"),
    ("[sweep]\nduration_s = 1.0\n[base]\nestimator = 'kalman9'", "base.estimator: unknown estimator 'kalman9'"),
    ("[sweep]\nduration_s = 1.0\n[params]\nNOT_A_PARAM = 1", "params.NOT_A_PARAM: unknown parameter"),
    ("[sweep]\nduration_s = 1.0\n[params]\nMOT_IDLE = 0.9", "params.MOT_IDLE: parameter MOT_IDLE = 0.9 is out of"),
    ("[sweep]\nduration_s = 1.0\n[params]\nNOM_MASS = 0.1", "params.NOM_MASS: set by the axes"),
    ("[sweep]\nduration_s = 1.0\nmetrics = ['rms']", "sweep.metrics[0]: unknown metric 'rms'"),
    ("[sweep]\nsamples = 2", "sweep.duration_s: missing"),
    ("[sweep]\nduration_s = 1.0\nsamples = 0", "sweep.samples: out of range"),
    ("[sweep]\nduration_s = 1.0\n[trajectories.a]\nkind = 'spiral'", "trajectories.a.kind: must be one of"),
    ("[sweep]\nduration_s = 1.0\n[trajectories.a]\nkind = 'waypoints'\npoints_ned_m = [[0, 0, -1]]",
     "trajectories.a.points_ned_m: must be a list of at least 2"),
    ("[sweep]\nduration_s = 1.0\n[trajectories.a]\nkind = 'mission'\nfile = 'nope.waypoints'",
     "trajectories.a.file: cannot read 'nope.waypoints'"),
    ("[sweep]\nduration_s = 1.0\n[sweep.extra]", "sweep.extra: unknown key"),
    ("[sweep]\nduration_s = [1", "s.toml: not valid TOML"),
])
def test_errors_name_the_key(text: str, needle: str, tmp_path: Path) -> None:
    assert needle in spec_error(text, tmp_path)


def test_a_mission_file_is_read_validated_and_keyed_by_its_text(tmp_path: Path) -> None:
    src = Path(__file__).resolve().parents[2] / "examples" / "missions" / "square.waypoints"
    (tmp_path / "m.waypoints").write_text(src.read_text(encoding="utf-8"), encoding="utf-8")
    text = "[sweep]\nduration_s = 1.0\n[base]\ntrajectory = 'sq'\n[trajectories.sq]\nkind = 'mission'\n" \
           "file = 'm.waypoints'\n"
    (a,) = expand(parse_spec(text, "s.toml", tmp_path))
    assert a.trajectory_def.mission_text.startswith("QGC WPL 110")
    (tmp_path / "m.waypoints").write_text(src.read_text(encoding="utf-8").replace("\t5\t1", "\t6\t1"),
                                          encoding="utf-8")
    (b,) = expand(parse_spec(text, "s.toml", tmp_path))
    assert a.key != b.key
    (tmp_path / "m.waypoints").write_text("QGC WPL 110\n0\t1\t0\t16\n", encoding="utf-8")
    assert "trajectories.sq.file" in spec_error(text, tmp_path)


def test_estimator_truth_is_accepted_and_passed_on_when_the_table_has_est_source() -> None:
    (c,) = expand(parse_spec("[sweep]\nduration_s = 1.0\n[base]\nestimator = 'truth'\n", "s.toml"))
    names = estimator_values()
    assert ("EST_SOURCE" in dict(c.params)) == bool(names)
    if names:
        assert dict(c.params)["EST_SOURCE"] == names["truth"]


def test_nominal_model_wind_and_gust_of_a_config() -> None:
    text = ("[sweep]\nduration_s = 1.0\n[base]\nnominal = 'paper'\nmass_scale = 2.0\ninertia_scale = 0.5\n"
            "wind_speed_m_s = 3.0\nwind_from_deg = 180.0\ngust_peak_m_s = 1.5\nturbulence_m_s = 0.2\n"
            "[params]\nMPC_XY_CRUISE = 2.0\n")
    (c,) = expand(parse_spec(text, "s.toml"))
    from autopilot.model.vehicle import load_airframe

    p = run_params(c, load_airframe())
    assert p["NOM_MASS"] == pytest.approx(0.10) and p["NOM_IYY"] == pytest.approx(0.000075)
    assert p["MPC_XY_CRUISE"] == 2.0
    w = run_wind(c)
    assert w.mean_ned_m_s == pytest.approx((3.0, 0.0, 0.0), abs=1e-12)  # from the south: blows north
    assert w.gusts[0].peak_ned_m_s == pytest.approx((1.5, 0.0, 0.0), abs=1e-12)
    assert w.turbulence == "dryden" and w.turbulence_intensity_m_s == 0.2


def test_metrics_on_known_arrays() -> None:
    t = np.arange(0, 10.0, 0.5)
    sp = np.zeros((t.size, 3))
    pos = np.zeros((t.size, 3))
    pos[:, 2] = 0.1  # 0.1 m below the setpoint everywhere
    sp[0] = np.nan  # no setpoint on the first row
    out = m.tracking_metrics(t, pos, sp)
    assert out["rms_pos_m"] == pytest.approx(0.1) and out["max_pos_m"] == pytest.approx(0.1)
    assert out["z_ss_err_m"] == pytest.approx(0.1)
    cmds = np.array([[0.5, 0.5, 0.5, 0.5], [1.0, 0.5, 0.5, 0.5], [0.05, 0.5, 0.5, 0.5]])
    armed = np.array([True, True, False])
    assert m.time_saturated_s(cmds, armed, 0.002, idle=0.05) == pytest.approx(0.002)
    e = m.shaft_energy_j(cmds, armed, 0.002, 100.0, 1e-6)
    assert e == pytest.approx(1e-6 * (4 * 50.0**3 + 100.0**3 + 3 * 50.0**3) * 0.002)
    assert m.divergence(t, pos, sp, 50.0) is None
    pos[7, 0] = 60.0
    assert m.divergence(t, pos, sp, 50.0) == "position error 60.0 m > diverge_m 50 m at t = 3.500 s"
    pos[9, 1] = math.nan
    assert m.divergence(t, pos, sp, 50.0) == "non-finite position at t = 4.500 s"


def test_results_file_resumes_and_cuts_a_half_written_row(tmp_path: Path) -> None:
    configs = expand(parse_spec(SPEC, "s.toml"))
    metrics = list(METRICS)
    path = tmp_path / "results.csv"
    rows = [make_row(c, "ok", "", {"rms_pos_m": 0.1 * i}) for i, c in enumerate(configs[:3])]
    with ResultsFile(path, metrics) as f:
        for r in rows:
            f.append(r)
    with path.open("a", encoding="utf-8") as f:  # an interrupted write
        f.write(configs[3].key + ",fl,tru")
    with ResultsFile(path, metrics) as f:
        assert f.done == {r.key for r in rows}
        f.append(make_row(configs[3], "failed", "ValueError: one\ntwo", {}))
    recs = read_rows(path)
    assert [r["run_key"] for r in recs] == [c.key for c in configs[:4]]
    assert recs[1]["rms_pos_m"] == "0.1" and recs[0]["mission_complete"] == ""
    assert recs[3]["error"] == "ValueError: one | two" and list(recs[0]) == columns(metrics)
    assert [recs[0][a] for a in AXES][:1] == [configs[0].controller]
    with pytest.raises(ResultsError, match="use another --out"):
        ResultsFile(path, metrics[:2]).open()
