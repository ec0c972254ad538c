"""Lockstep frames per second: the real server against a minimal echo peer over UDP (goal >= 20,000/s pinned).

The server (:class:`sitl.lockstep.LockstepServer`, as ``python -m sitl --speed max`` runs it) lives in this
process; the peer is a second process that answers every frame with a HIL_ACTUATOR_CONTROLS echoing the
frame's time (encoded with the fast codec, fixed commands). Variants: both processes pinned to one CPU
(``os.sched_setaffinity``; on this VM cross-core wake-ups cost ~25 us, see PERFORMANCE_ANCHORS.md) or left
to the scheduler; with the real plant (hovering 10 m up: 2 RK4 substeps, sensors with noise, frame building) or a
no-physics plant that only advances time (the link's own cost). Also prints the per-frame compute
breakdown and the codec against pymavlink.

    python benchmarks/bench_lockstep.py [--frames N] [--reps R] [--pin-cpu K]
"""

from __future__ import annotations

import argparse
import functools
import os
import socket
import statistics
import subprocess
import sys
import time
import timeit
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from autopilot.hil.codec import (  # noqa: E402
    HilMessage,
    decode,
    encode,
    encode_hil_actuator_controls,
    encode_hil_sensor_values,
    encode_hil_state_quaternion_values,
    frame_time_usec,
)
from autopilot.hil.records import HilActuatorControls  # noqa: E402
from autopilot.model.frames import DEFAULT_HOME  # noqa: E402
from autopilot.model.vehicle import load_airframe  # noqa: E402
from sitl.hil_frames import build_frame, gps_message, sensor_values, state_values  # noqa: E402
from sitl.lockstep import LockstepConfig, LockstepServer  # noqa: E402
from sitl.physics.plant import Plant, PlantConfig, PlantState  # noqa: E402
from sitl.physics.sensors import SensorReadings  # noqa: E402

AIRFRAME = load_airframe()
CONTROLS = (AIRFRAME.hover_command,) * 4 + (0.0,) * 12
"""What the echo peer answers: the hover command on every motor (the plant hovers, in the air, so every physics
step runs the full RK4; a vehicle resting on the ground skips the integration)."""
DONE = b"done"
"""The benchmark tells its peer to exit."""


# ---- the echo peer (second process) -----------------------------------------------------------------------

def run_peer(port: int, cpu: int | None) -> None:
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(2.0)
    sim = ("127.0.0.1", port)
    sock.sendto(b"\x00", sim)  # any datagram: the server learns our address
    seq = 0
    while True:
        try:
            data = sock.recv(65535)
        except TimeoutError:
            return  # the server finished
        if data == DONE:
            return
        t = frame_time_usec(data)
        if t is None:
            continue
        sock.sendto(encode_hil_actuator_controls(HilActuatorControls(t, CONTROLS, 129, 1), seq, 1, 1), sim)
        seq = (seq + 1) & 0xFF


# ---- plants -----------------------------------------------------------------------------------------------

class NoPhysicsPlant:
    """Fixed state and readings; ``step`` only advances time. Measures the link without the physics."""

    def __init__(self, plant: Plant) -> None:
        self._state = plant.state
        self._readings = plant.sensors()
        self._time_usec = 0

    @property
    def time_usec(self) -> int:
        return self._time_usec

    @property
    def state(self) -> PlantState:
        return self._state

    def sensors(self) -> SensorReadings:
        r = self._readings
        return SensorReadings(self._time_usec, r.accel_frd_m_s2, r.gyro_frd_rad_s, r.mag_frd_gauss, r.pressure_hpa,
                              r.pressure_alt_m, r.temperature_c, None)

    def step(self, commands: Sequence[float], armed: bool, duration_usec: int) -> None:
        self._time_usec += duration_usec

    def reset(self) -> None:
        self._time_usec = 0


class TimedPlant:
    """Wraps a plant and notes the wall and CPU time of its first step (the peer's start-up is not measured)."""

    def __init__(self, inner: Plant | NoPhysicsPlant) -> None:
        self.inner = inner
        self.first_step_s: float | None = None
        self.first_step_cpu_s = 0.0

    @property
    def time_usec(self) -> int:
        return self.inner.time_usec

    @property
    def state(self) -> PlantState:
        return self.inner.state

    def sensors(self) -> SensorReadings:
        return self.inner.sensors()

    def step(self, commands: Sequence[float], armed: bool, duration_usec: int) -> None:
        if self.first_step_s is None:
            self.first_step_s = time.perf_counter()
            self.first_step_cpu_s = time.process_time()
        self.inner.step(commands, armed, duration_usec)

    def reset(self) -> None:
        self.inner.reset()


def hover_plant(seed: int) -> Plant:
    """The plant 10 m up at hover speed, sensor noise on (with CONTROLS it hovers: the full physics runs)."""
    config = PlantConfig(initial_pos_ned_m=(0.0, 0.0, -10.0),
                         initial_motor_speeds_rad_s=(AIRFRAME.hover_speed_rad_s,) * 4)
    return Plant(AIRFRAME, config, np.random.default_rng(seed))


def make_plant(physics: bool) -> Plant | NoPhysicsPlant:
    plant = hover_plant(1)
    return plant if physics else NoPhysicsPlant(plant)


# ---- one measured run -----------------------------------------------------------------------------------

def lockstep_rate(frames: int, physics: bool, cpu: int | None) -> tuple[float, float, int]:
    """Frames per second over ``frames`` frames (from the first step to the last), the server's CPU time
    per frame (us: its own work and syscalls, whatever else the machine is doing) and the resends.

    ``cpu``: pin both processes to it; None: leave them to the scheduler.
    """
    saved = os.sched_getaffinity(0)
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    plant = TimedPlant(make_plant(physics))
    config = LockstepConfig(port=0, speed=None, max_time_usec=(frames + 1) * 2000, timeout_s=0.5)
    server = LockstepServer(plant, DEFAULT_HOME, config)
    port = server.address[1]
    peer = subprocess.Popen([sys.executable, __file__, "--peer", str(port)] + ([] if cpu is None else
                                                                              ["--cpu", str(cpu)]))
    try:
        server.run()
        end = time.perf_counter()
        end_cpu = time.process_time()
        if server.peer is not None:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.sendto(DONE, server.peer)
    finally:
        server.close()
        try:
            peer.wait(30)
        except subprocess.TimeoutExpired:
            peer.kill()
            peer.wait(5)
        os.sched_setaffinity(0, saved)
    assert plant.first_step_s is not None
    return (frames / (end - plant.first_step_s), (end_cpu - plant.first_step_cpu_s) / frames * 1e6,
            server.stats.resends)


# ---- in-process breakdown -----------------------------------------------------------------------------------

def _best_us(fn: Callable[[], object], n: int, repeat: int = 5) -> float:
    """Best of ``repeat`` timings of ``n`` calls, us per call (the best filters out other load)."""
    return min(timeit.repeat(fn, number=n, repeat=repeat)) / n * 1e6


def per_frame_breakdown(n: int = 2000) -> dict[str, float]:
    plant = hover_plant(2)
    reply = encode_hil_actuator_controls(HilActuatorControls(0, CONTROLS, 129, 1), 0, 1, 1)

    def frame() -> bytes:  # what LockstepServer._build_frame does, then the step
        r = plant.sensors()
        state = plant.state
        data = (encode_hil_sensor_values(sensor_values(r, False), 0, 1, 200)
                + encode_hil_state_quaternion_values(state_values(state, r.time_usec, DEFAULT_HOME), 1, 1, 200))
        if r.gps is not None:
            data += encode(gps_message(r.gps), 2, 1, 200)
        plant.step(CONTROLS[:4], True, 2000)  # so that the state changes from frame to frame
        return data

    def step() -> None:
        plant.step(CONTROLS[:4], True, 2000)

    t_step = _best_us(step, n)
    t_frame_and_step = _best_us(frame, n)
    return {"sensors + frame values + encode": t_frame_and_step - t_step, "plant.step (2 x RK4 at 1 kHz)": t_step,
            "decode reply": _best_us(lambda: decode(reply), n)}


def codec_vs_pymavlink(n: int = 5000) -> list[tuple[str, float, float, float, float]]:
    from pymavlink.dialects.v20 import common as mavlink2

    plant = Plant(load_airframe(), PlantConfig(), np.random.default_rng(3))
    while True:
        f = build_frame(plant.state, plant.sensors(), DEFAULT_HOME, False)
        if f.gps is not None:
            break
        plant.step((0.6,) * 4, True, 2000)
    assert f.gps is not None
    records: list[HilMessage] = [f.sensor, f.state, f.gps, HilActuatorControls(123456, CONTROLS, 129, 1)]
    mav = mavlink2.MAVLink(None, 1, 1)
    parser = mavlink2.MAVLink(None)
    rows = []
    for rec in records:
        data = encode(rec, 0, 1, 1)
        msgcls = mavlink2.mavlink_map[data[7] | (data[8] << 8)]
        kwargs = {k: list(v) if isinstance(v, tuple) else v for k, v in
                  ((k, getattr(rec, k)) for k in msgcls.fieldnames)}
        rows.append((type(rec).__name__,
                     _best_us(functools.partial(encode, rec, 0, 1, 1), n),
                     _best_us(functools.partial(_pymavlink_encode, msgcls, kwargs, mav), n),
                     _best_us(functools.partial(decode, data), n),
                     _best_us(functools.partial(_pymavlink_decode, parser, data), n)))
    return rows


def _pymavlink_encode(msgcls: Any, kwargs: dict[str, Any], mav: Any) -> bytes:
    return bytes(msgcls(**kwargs).pack(mav))


def _pymavlink_decode(parser: Any, data: bytes) -> Any:
    return parser.decode(bytearray(data))


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--pin-cpu", type=int, default=0, metavar="K", help="the CPU of the pinned runs (default 0)")
    ap.add_argument("--peer", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--cpu", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.peer is not None:
        run_peer(args.peer, args.cpu)
        return 0

    print(f"python {sys.version.split()[0]}, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}; "
          f"{args.frames} frames per run, median and best of {args.reps}")
    print("\nlockstep over UDP 127.0.0.1 (server in-process, echo peer in a second process); frames/s median and "
          "best; cpu us = the server's own CPU time per frame (best run)")
    print(f"{'variant':<34} {'frames/s':>10} {'best':>10} {'us/frame':>9} {'cpu us':>9} {'resends':>8}")
    for physics in (True, False):
        for pinned in (True, False):
            runs = [lockstep_rate(args.frames, physics, args.pin_cpu if pinned else None) for _ in range(args.reps)]
            rate = statistics.median(r for r, _, _ in runs)
            best = max(r for r, _, _ in runs)
            cpu_us = min(c for _, c, _ in runs)
            where = f"pinned to CPU {args.pin_cpu}" if pinned else "unpinned"
            label = f"{'plant (hover)' if physics else 'no physics'}, {where}"
            print(f"{label:<34} {rate:10,.0f} {best:10,.0f} {1e6 / rate:9.1f} {cpu_us:9.1f} "
                  f"{sum(r for _, _, r in runs):8d}")
    print("\nper-frame compute in the server (in-process, us, best of 5)")
    for name, us in per_frame_breakdown().items():
        print(f"  {name:<34} {us:7.2f}")
    print("\ncodec vs pymavlink (us per message, best of 5)")
    print(f"  {'message':<22} {'encode':>7} {'pymavlink':>10} {'decode':>7} {'pymavlink':>10}")
    for name, oe, re_, od, rd in codec_vs_pymavlink():
        print(f"  {name:<22} {oe:7.2f} {re_:10.2f} {od:7.2f} {rd:10.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
