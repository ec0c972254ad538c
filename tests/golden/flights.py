"""The golden flights (see the package docstring): each flies in-process and writes its frame log.

1. ``mission_wind``: a four-item mission (two waypoints, a loiter, RTL) with mean wind, Dryden turbulence and
   sensor noise, started by a script (arm, mission start, a cruise-speed parameter change).
2. ``takeoff_hold_rtl_land``: arm, take off to 4 m, reposition 6 m north, hold, return to launch, land and
   auto-disarm, with sensor noise and a light wind; the adaptive controller.
3. ``paper_adaptive_helix``: the paper's helix flown by the adaptive controller with the paper's erroneous
   parameters (sec. VI, experiment (c)), shortened.

Flights 1 and 2 fly on the EKF (EST_SOURCE = 1, the default): their scripts retry arming until its GPS checks have
held (about 10.4 s) and start the rest at 12 s.

``python -m tests.golden.flights [--write]`` prints (or writes to ``digests.json``) each flight's digest.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from autopilot.flight.follower import TrajectoryFollower
from autopilot.flight.param_table import make_param_store
from autopilot.model.frames import DEFAULT_HOME, geodetic_from_ned
from autopilot.model.vehicle import Airframe, load_airframe
from sitl.experiments.flight import FRAME_RATE_HZ, start_config
from sitl.experiments.paper import WRONG_PARAMS, PaperSetup
from sitl.physics.plant import PlantConfig
from sitl.physics.wind import WindConfig
from sitl.runner import Runner, run_in_process

DIGESTS = Path(__file__).with_name("digests.json")

MISSION_SCRIPT = """
[[command]]
at_s = 0.2
action = "arm"
retry_s = 15.0

[[command]]
at_s = 12.0
action = "mission_start"

[[command]]
at_s = 12.0
action = "param"
name = "MPC_XY_CRUISE"
value = 3.0
"""

RTL_SCRIPT = """
[[command]]
at_s = 0.2
action = "arm"
retry_s = 15.0

[[command]]
at_s = 12.5
action = "takeoff"
alt_m = 4.0

[[command]]
at_s = 18.0
action = "reposition"
lat_deg = {lat:.9f}
lon_deg = {lon:.9f}

[[command]]
at_s = 24.0
action = "hold"

[[command]]
at_s = 27.0
action = "rtl"
"""


def _wpl(home_alt_m: float) -> str:
    def line(i: int, frame: int, cmd: int, north: float, east: float, z: float, p1: float = 0.0) -> str:
        lat, lon, _ = geodetic_from_ned(DEFAULT_HOME, (north, east, 0.0))
        if cmd == 20:
            lat = lon = 0.0
        return f"{i}\t{int(i == 0)}\t{frame}\t{cmd}\t{p1}\t0\t0\t0\t{lat:.7f}\t{lon:.7f}\t{z}\t1"
    return "\n".join(["QGC WPL 110", line(0, 0, 16, 0, 0, home_alt_m), line(1, 3, 16, 6, 0, 4),
                      line(2, 3, 16, 6, 6, 5, p1=0.5), line(3, 3, 19, 0, 6, 4, p1=2.0),
                      line(4, 3, 20, 0, 0, 0)]) + "\n"


def fly_mission_wind(airframe: Airframe, out: Path) -> Path:
    mission = out / "mission_wind.waypoints"
    mission.write_text(_wpl(DEFAULT_HOME.alt_m), encoding="utf-8")
    script = out / "mission_wind.toml"
    script.write_text(MISSION_SCRIPT, encoding="utf-8")
    wind = WindConfig(mean_ned_m_s=(1.5, -0.5, 0.0), turbulence="dryden", turbulence_intensity_m_s=0.6)
    log = out / "mission_wind.csv"
    run_in_process(airframe, PlantConfig(noise=True, wind=wind), seed=7, controller="fl", duration_s=52.0,
                   mission_file=mission, script_file=script, log_path=log)
    return log


def fly_takeoff_hold_rtl_land(airframe: Airframe, out: Path) -> Path:
    lat, lon, _ = geodetic_from_ned(DEFAULT_HOME, (6.0, 0.0, 0.0))
    script = out / "rtl.toml"
    script.write_text(RTL_SCRIPT.format(lat=lat, lon=lon), encoding="utf-8")
    log = out / "takeoff_hold_rtl_land.csv"
    run_in_process(airframe, PlantConfig(noise=True, wind=WindConfig(mean_ned_m_s=(0.5, 0.5, 0.0))), seed=3,
                   controller="adaptive", duration_s=47.0, script_file=script, log_path=log)
    return log


def fly_paper_adaptive_helix(airframe: Airframe, out: Path) -> Path:
    setup = PaperSetup.quick()
    helix = setup.helix()
    params = make_param_store()
    params.update({**WRONG_PARAMS, **dict(setup.adaptive_params)})
    config = start_config(airframe, helix, WindConfig(), noise=False)
    follower = TrajectoryFollower(airframe, params, "adaptive", helix, origin=config.home, start_time_s=0.0)
    log = out / "paper_adaptive_helix.csv"
    with Runner(airframe, config, np.random.default_rng(setup.seed), FRAME_RATE_HZ, log_path=log) as runner:
        runner.run(follower, setup.helix_duration_s)
    return log


FLIGHTS: dict[str, Callable[[Airframe, Path], Path]] = {
    "mission_wind": fly_mission_wind,
    "takeoff_hold_rtl_land": fly_takeoff_hold_rtl_land,
    "paper_adaptive_helix": fly_paper_adaptive_helix,
}


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def fly_all(out: Path, only: list[str] | None = None) -> dict[str, str]:
    airframe = load_airframe()
    return {name: digest(fly(airframe, out)) for name, fly in FLIGHTS.items() if only is None or name in only}


def main() -> None:
    import tempfile
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true", help="write digests.json")
    parser.add_argument("--keep", type=Path, help="keep the frame logs in this folder")
    parser.add_argument("--only", action="append", choices=sorted(FLIGHTS), help="fly only this flight (repeatable)")
    args = parser.parse_args()
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
        digests = fly_all(args.keep, args.only)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            digests = fly_all(Path(tmp), args.only)
    print(json.dumps(digests, indent=2))
    if args.write:
        if args.only:
            parser.error("--write needs every flight (no --only)")
        DIGESTS.write_text(json.dumps(digests, indent=2, sort_keys=True) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
