"""Controller and mixer step cost (microseconds per call), printed per controller.

    python benchmarks/bench_controllers.py [--calls N] [--repeat R] [--json]

Each controller is updated on a moving helix-like state/setpoint sequence (precomputed, so only the
update is timed); the mixer mixes the wrenches the FL controller produced (all within the motor limits:
the exact-inverse path) and the same demands pushed into saturation (the desaturation path). The wind
estimators are updated on the same states. The figure is the best of R repeats of N calls; a
``reference`` row times frames.cross on two 3-tuples, to compare figures taken on differently loaded hosts.
"""

from __future__ import annotations

import argparse
import json
import math
import timeit

from autopilot.control import CONTROLLER_NAMES, PARAMS, WIND_ESTIMATOR_NAMES, make_controller, make_wind_estimator
from autopilot.control.mixer import PARAMS as MIXER_PARAMS
from autopilot.control.mixer import Mixer
from autopilot.model.frames import cross, quat_from_euler
from autopilot.model.params import ParamStore
from autopilot.model.types import TrajectoryPoint, VehicleState, Wrench
from autopilot.model.vehicle import load_airframe


def inputs(n: int) -> list[tuple[VehicleState, TrajectoryPoint]]:
    out = []
    for k in range(n):
        t = 0.002 * k
        c, s = math.cos(0.5 * t), math.sin(0.5 * t)
        st = VehicleState(time_s=t, pos_ned_m=(c + 0.01, s - 0.02, -10.0 - 0.1 * t),
                          vel_ned_m_s=(-0.5 * s, 0.5 * c, -0.1),
                          q_ned_frd=quat_from_euler(0.02 * s, -0.03 * c, 0.3 * t),
                          rate_frd_rad_s=(0.05 * c, -0.04 * s, 0.3), specific_force_frd_m_s2=(0.1, -0.05, -9.81))
        sp = TrajectoryPoint(pos_ned_m=(c, s, -10.0 - 0.1 * t), vel_ned_m_s=(-0.5 * s, 0.5 * c, -0.1),
                             acc_ned_m_s2=(-0.25 * c, -0.25 * s, 0.0), jerk_ned_m_s3=(0.125 * s, -0.125 * c, 0.0),
                             snap_ned_m_s4=(0.0625 * c, 0.0625 * s, 0.0), yaw_rad=0.3 * t, yaw_rate_rad_s=0.3)
        out.append((st, sp))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    args = ap.parse_args()
    airframe = load_airframe()
    data = inputs(args.calls)
    results: dict[str, float] = {}
    wrenches: list[Wrench] = []
    for name in CONTROLLER_NAMES:
        ctrl = make_controller(name, ParamStore(PARAMS), airframe)

        def run(ctrl=ctrl) -> None:
            for st, sp in data:
                ctrl.update(st, sp, 0.002)

        best = min(timeit.repeat(run, number=1, repeat=args.repeat))
        results[f"controller.{name}"] = best / args.calls * 1e6
        if name == "fl":
            wrenches = [ctrl.update(st, sp, 0.002) for st, sp in data]
    mixer = Mixer(airframe, ParamStore(MIXER_PARAMS))
    # unsaturated demands (the exact inverse), and the same pushed past the motor limits (desaturation)
    saturated = [Wrench(w.thrust_n * 3.0, (w.torque_frd_nm[0], w.torque_frd_nm[1], w.torque_frd_nm[2] + 0.02))
                 for w in wrenches]
    assert not any(mixer.mix(w).saturation.any for w in wrenches)
    assert all(mixer.mix(w).saturation.any for w in saturated)
    for label, batch in (("mixer.mix", wrenches), ("mixer.mix (saturated)", saturated)):
        def mix(batch=batch) -> None:
            for w in batch:
                mixer.mix(w)

        results[label] = min(timeit.repeat(mix, number=1, repeat=args.repeat)) / args.calls * 1e6
    for name in WIND_ESTIMATOR_NAMES:
        est = make_wind_estimator(name, ParamStore(PARAMS), airframe)

        def estimate(est=est) -> None:
            for (st, _), w in zip(data, wrenches, strict=True):
                est.update(st, w, 0.002)

        best = min(timeit.repeat(estimate, number=1, repeat=args.repeat))
        results[f"wind_estimator.{name}"] = best / args.calls * 1e6
    va, vb = (0.1, 0.2, 0.3), (0.4, 0.5, 0.6)

    def reference() -> None:
        for _ in range(args.calls):
            cross(va, vb)

    results["reference: frames.cross"] = min(timeit.repeat(reference, number=1, repeat=args.repeat)) / args.calls * 1e6
    if args.json:
        print(json.dumps({k: round(v, 2) for k, v in results.items()}))
        return
    print(f"{'step':<26}{'us/call':>10}   (best of {args.repeat} x {args.calls} calls; budget at 500 Hz: 2000 us)")
    for k, v in results.items():
        print(f"{k:<26}{v:>10.2f}")


if __name__ == "__main__":
    main()
