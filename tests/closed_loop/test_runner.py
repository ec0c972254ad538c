"""The in-process runner: frames through the codec, the lockstep server's timing, determinism, the log."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.flight.follower import TrajectoryFollower
from autopilot.flight.param_table import make_param_store
from autopilot.guidance.trajectory import Hold
from autopilot.hil.records import FIELDS_RESET, HilActuatorControls, SimFrame
from autopilot.model.vehicle import Airframe
from sitl.framelog import COLUMNS, HEADER, read_framelog
from sitl.hil_frames import build_frame
from sitl.physics.plant import PlantConfig
from sitl.runner import FrameRecord, Runner, RunnerError, run_in_process

HOVER_AT = (0.0, 0.0, -2.0)


def hover_config(airframe: Airframe, noise: bool = True) -> PlantConfig:
    return PlantConfig(noise=noise, initial_pos_ned_m=HOVER_AT,
                       initial_motor_speeds_rad_s=(airframe.hover_speed_rad_s,) * 4)


def follower(airframe: Airframe, config: PlantConfig, controller: str = "fl") -> TrajectoryFollower:
    return TrajectoryFollower(airframe, make_param_store(), controller, Hold((0.5, 0.0, -2.0)), origin=config.home)


def fly_logged(airframe: Airframe, seed: int, path: Path, duration_s: float = 1.0, codec: bool = True) -> bytes:
    config = hover_config(airframe)
    with Runner(airframe, config, np.random.default_rng(seed), codec=codec, log_path=path) as runner:
        runner.run(follower(airframe, config), duration_s)
    return path.read_bytes()


def test_same_seed_same_log_bytes(airframe: Airframe, tmp_path: Path) -> None:
    # GIVEN noisy sensors  WHEN the same flight is flown twice with the same seed  THEN the logs are identical
    a = fly_logged(airframe, 11, tmp_path / "a.csv")
    b = fly_logged(airframe, 11, tmp_path / "b.csv")
    assert a == b
    # and another seed changes the sensor readings (the log really depends on the seed)
    c = fly_logged(airframe, 12, tmp_path / "c.csv")
    assert c != a
    assert a.startswith(HEADER.encode())
    assert a.count(b"\n") == 1 + 500


def test_log_rows_match_the_result(airframe: Airframe, tmp_path: Path) -> None:
    config = hover_config(airframe)
    with Runner(airframe, config, np.random.default_rng(3), log_path=tmp_path / "log.csv") as runner:
        result = runner.run(follower(airframe, config), 0.5)
    log = read_framelog(tmp_path / "log.csv")
    assert log.dtype.names == COLUMNS
    assert len(log) == result.frames == 250
    np.testing.assert_array_equal(log["time_usec"], np.arange(250) * 2000)
    np.testing.assert_array_equal(log["pos_d_m"], result.pos_ned_m[:, 2])
    np.testing.assert_array_equal(log["cmd2"], result.commands[:, 2])
    assert np.all(log["armed"] == 1) and np.all(log["reset"] == 0)
    # GPS at its rate with its latency: fixes measured at 0, 1/rate, ... s arrive on the frames a latency later
    gps_rows = log["gps"] == 1
    period_usec = round(1e6 / airframe.sensors.gps_rate_hz)
    latency_usec = round(airframe.sensors.gps_latency_s * 1e6)
    delivered = [k * period_usec + latency_usec for k in range(50) if k * period_usec + latency_usec < 500_000]
    assert len(delivered) >= 2
    np.testing.assert_array_equal(log["time_usec"][gps_rows], delivered)
    np.testing.assert_array_equal(log["gps_time_usec"][gps_rows], [t - latency_usec for t in delivered])


def test_frames_go_through_the_codec(airframe: Airframe) -> None:
    config = hover_config(airframe)
    runner = Runner(airframe, config, np.random.default_rng(5))
    seen: list[FrameRecord] = []
    result = runner.run(follower(airframe, config), 0.2, on_frame=seen.append)
    # every frame: HIL_SENSOR + HIL_STATE_QUATERNION (+ HIL_GPS) out and HIL_ACTUATOR_CONTROLS back, decoded
    gps = sum(1 for r in seen if r.frame.gps is not None)
    assert runner.decode_stats.frames == 3 * result.frames + gps
    assert runner.decode_stats.skipped == 0
    for rec in seen:
        # the decoded frame is exactly the frame built from the plant state (build_frame rounds like the wire)
        assert rec.frame == build_frame(rec.state, rec.readings, config.home, False)
        # the reply came back through the wire: float32 controls, lockstep flag, the frame's time
        assert all(float(np.float32(c)) == c for c in rec.reply.controls)
        assert rec.reply.time_usec == rec.time_usec and rec.reply.flags & 1
    # without the codec the commands are the follower's float64 values
    runner2 = Runner(airframe, config, np.random.default_rng(5), codec=False)
    result2 = runner2.run(follower(airframe, config), 0.2)
    assert runner2.decode_stats.frames == 0
    assert any(float(np.float32(c)) != c for c in result2.commands.ravel())
    np.testing.assert_allclose(result2.commands, result.commands, atol=1e-6)


def test_duration_follows_max_time_semantics(airframe: Airframe) -> None:
    config = hover_config(airframe, noise=False)
    runner = Runner(airframe, config, np.random.default_rng(0))
    fl = follower(airframe, config)
    r1 = runner.run(fl, 0.01)
    assert (r1.frames, r1.final_time_usec) == (5, 10_000)
    # a duration that is not a whole number of frames: the frame that reaches it is the last one stepped
    r2 = runner.run(fl, 0.003)
    assert (r2.frames, r2.final_time_usec) == (2, 14_000)
    assert r2.time_s[0] == pytest.approx(0.010)


def test_stop_ends_the_run_after_that_frame(airframe: Airframe) -> None:
    config = hover_config(airframe, noise=False)
    runner = Runner(airframe, config, np.random.default_rng(0))
    result = runner.run(follower(airframe, config), 1.0, stop=lambda rec: rec.time_usec >= 20_000)
    assert result.stopped
    assert result.frames == 11
    assert result.final_time_usec == 22_000


class _Recorder:
    """An autopilot that answers a fixed command and remembers the frames it got."""

    def __init__(self, command: float, armed: bool = True) -> None:
        self.command = command
        self.armed = armed
        self.frames: list[SimFrame] = []

    def step(self, frame: SimFrame) -> HilActuatorControls:
        self.frames.append(frame)
        return HilActuatorControls(frame.time_usec + 7, (self.command,) * 4 + (0.0,) * 12,
                                   128 if self.armed else 0, 0)


def test_reply_time_and_nan_commands_are_handled_like_the_server(airframe: Airframe) -> None:
    config = hover_config(airframe, noise=False)
    runner = Runner(airframe, config, np.random.default_rng(0))
    # a reply with the wrong time is re-stamped (as the sim link does); NaN commands stop the motors
    result = runner.run(_Recorder(math.nan), 0.1)
    assert result.frames == 50
    assert np.all(np.isnan(result.commands))
    assert result.final_state.motor_speeds_rad_s[0] < 0.2 * airframe.hover_speed_rad_s


def test_disarmed_vehicle_stays_on_the_ground(airframe: Airframe) -> None:
    runner = Runner(airframe, PlantConfig(noise=False), np.random.default_rng(0))
    ap = _Recorder(0.9, armed=False)
    result = runner.run(ap, 0.2)
    assert np.all(result.landed) and not np.any(result.armed)
    assert result.final_state.pos_ned_m == (0.0, 0.0, 0.0)


def test_reset_flags_the_next_frame(airframe: Airframe) -> None:
    runner = Runner(airframe, PlantConfig(noise=False), np.random.default_rng(0))
    ap = _Recorder(0.0, armed=False)
    runner.run(ap, 0.01)
    runner.reset_plant()
    runner.run(ap, 0.01)
    flags = [bool(f.sensor.fields_updated & FIELDS_RESET) for f in ap.frames]
    assert flags == [False] * 5 + [True] + [False] * 4
    assert ap.frames[5].time_usec == 0


@pytest.mark.parametrize(("rate", "physics"), [(300.0, 1000.0), (1500.0, 1000.0), (0.0, 1000.0), (400.0, 1000.0)])
def test_bad_frame_rates_are_refused(airframe: Airframe, rate: float, physics: float) -> None:
    config = PlantConfig(physics_rate_hz=physics)
    with pytest.raises(RunnerError, match="frame_rate_hz"):
        Runner(airframe, config, np.random.default_rng(0), frame_rate_hz=rate)


def test_bad_duration_is_refused(airframe: Airframe) -> None:
    runner = Runner(airframe, PlantConfig(), np.random.default_rng(0))
    with pytest.raises(RunnerError, match="duration_s"):
        runner.run(_Recorder(0.0), 0.0)


SCRIPT = """
[[command]]
at_s = 11.0
action = "arm"
retry_s = 2.0

[[command]]
at_s = 11.5
action = "takeoff"
alt_m = 2.0
"""


def test_run_in_process_flies_a_scripted_takeoff_deterministically(airframe: Airframe, tmp_path: Path) -> None:
    script = tmp_path / "takeoff.toml"
    script.write_text(SCRIPT, encoding="utf-8")
    # GIVEN a script that arms at 11 s (the EKF's GPS checks have held 10 s) and takes off to 2 m at 11.5 s
    a = run_in_process(airframe, PlantConfig(), 21, "fl", 16.5, script_file=script, log_path=tmp_path / "a.csv")
    # THEN the vehicle is armed from about 11 s and climbs to about 2 m
    assert not a.armed[0] and a.armed[-1]
    assert 11.0 <= a.time_s[np.argmax(a.armed)] <= 11.1
    assert -a.final_state.pos_ned_m[2] == pytest.approx(2.0, abs=0.2)
    assert a.has_setpoint[-1] and not a.has_setpoint[0]
    # and the same seed flies the same log, bit for bit
    run_in_process(airframe, PlantConfig(), 21, "fl", 16.5, script_file=script, log_path=tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
