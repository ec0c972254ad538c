"""``python -m autopilot replay LOG``: the estimator re-run on a frame log gives byte-identical CSVs, a plot, and
clear errors for a log it cannot read."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from autopilot.__main__ import main
from autopilot.flight.follower import TrajectoryFollower
from autopilot.flight.param_table import make_param_store
from autopilot.guidance.trajectory import Hold
from autopilot.model.vehicle import Airframe
from sitl.physics.plant import PlantConfig
from sitl.runner import Runner


@pytest.fixture(scope="module")
def frame_log(airframe: Airframe, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("replay") / "log.csv"
    config = PlantConfig(noise=True, initial_pos_ned_m=(0.0, 0.0, -2.0),
                         initial_motor_speeds_rad_s=(airframe.hover_speed_rad_s,) * 4)
    follower = TrajectoryFollower(airframe, make_param_store(), "fl", Hold((0.0, 0.0, -2.0)), origin=config.home)
    with Runner(airframe, config, np.random.default_rng(4), log_path=path) as runner:
        runner.run(follower, 14.0)
    return path


def test_replay_is_byte_identical_and_tracks_the_truth(frame_log: Path, tmp_path: Path) -> None:
    a, b, png = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "replay.png"
    assert main(["replay", str(frame_log), "--out", str(a), "--plot", str(png)]) == 0
    assert main(["replay", str(frame_log), "--out", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()
    assert png.stat().st_size > 10_000
    with a.open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 7000
    last = rows[-1]
    # the log started hovering 2 m up: the estimate is in the log's frame (around home), GPS in use at the end
    assert float(last["est_pos_d_m"]) == pytest.approx(-2.0, abs=0.5)
    assert last["gps_fused"] == "1" and last["pos_horiz_valid"] == "1"
    # a parameter changes the result
    c = tmp_path / "c.csv"
    assert main(["replay", str(frame_log), "--out", str(c), "--set", "EKF2_GPS_P_NOISE=0.5"]) == 0
    assert c.read_bytes() != a.read_bytes()


def test_a_bad_log_or_parameter_is_a_clear_error(frame_log: Path, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("time_usec,foo\n1,2\n", encoding="utf-8")
    assert main(["replay", str(bad), "--out", str(tmp_path / "x.csv")]) == 2
    assert "not a sitl frame log" in capsys.readouterr().err
    lines = frame_log.read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    row = lines[5].split(",")
    row[header.index("accel_x_m_s2")] = "oops"
    broken = tmp_path / "broken.csv"
    broken.write_text("\n".join(lines[:5] + [",".join(row)]) + "\n", encoding="utf-8")
    assert main(["replay", str(broken), "--out", str(tmp_path / "y.csv")]) == 2
    assert ":6: column 'accel_x_m_s2' is 'oops'" in capsys.readouterr().err
    assert main(["replay", str(frame_log), "--out", str(tmp_path / "z.csv"), "--set", "EKF2_GPS_P_NOISE=99"]) == 2
    assert "EKF2_GPS_P_NOISE" in capsys.readouterr().err
