"""Failsafe and geofence figures of issue 10, measured on the real stack (sitl + autopilot processes, pymavlink).

    python benchmarks/bench_failsafe.py [--speed 10]

Prints, per scenario:
- GCS loss (COM_DL_LOSS_T 2 s wall, NAV_DLL_ACT RTL, COM_FAIL_ACT_T 5 s): simulated time from the
  "Hold 5 s, then RTL" text to the RTL heartbeat (PX4: the Hold delay, 5 s);
- polygon fence 50 m around home, a reposition 80 m beyond it at MPC_XY_CRUISE 4 m/s, GF_ACTION Hold, with
  GF_PREDICT 0 and 1: the FENCE_STATUS breach_time minus the crossing time (interpolated from
  LOCAL_POSITION_NED, the truth estimator's = the simulator's truth), and the largest overshoot beyond the fence;
- two rally points (40 m north, 150 m west) and RTL from 30 m north: the landing distance from the nearest.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "system"))

from failsafe_helpers import (  # noqa: E402
    SUB_RTL,
    arm_and_take_off,
    rally_point,
    reposition,
    set_param,
    square,
    upload,
)
from pymavlink.dialects.v20 import common as m2  # noqa: E402
from stack import GcsClient, Stack, armed, px4_sub_mode  # noqa: E402


def fast_position(c: GcsClient) -> None:
    c.command(m2.MAV_CMD_SET_MESSAGE_INTERVAL, [m2.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 10_000])


def gcs_loss(workdir: Path, speed: str) -> float:
    with Stack(workdir, speed=speed) as st, st.client() as c:
        set_param(c, "COM_DL_LOSS_T", 2.0)
        set_param(c, "NAV_DLL_ACT", 2.0)
        set_param(c, "COM_FAIL_ACT_T", 5.0)
        arm_and_take_off(c, 5.0)
        reposition(c, 60.0, 0.0, 5.0)
        fast_position(c)
        c.heartbeat = lambda: c.mav.heartbeat_send(m2.MAV_TYPE_ONBOARD_CONTROLLER,  # type: ignore[method-assign]
                                                   m2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        t_hold = t_rtl = None
        last = 0
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline and t_rtl is None:
            msg = c.recv(["LOCAL_POSITION_NED", "STATUSTEXT", "HEARTBEAT"], 1.0)
            if msg is None:
                continue
            if msg.get_type() == "LOCAL_POSITION_NED":
                last = msg.time_boot_ms
            elif msg.get_type() == "STATUSTEXT" and "then RTL" in msg.text:
                t_hold = last
            elif msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == 1 and px4_sub_mode(msg) == SUB_RTL:
                t_rtl = last
        assert t_hold is not None and t_rtl is not None
        return (t_rtl - t_hold) / 1000.0


def breach(workdir: Path, speed: str, predict: bool) -> tuple[float | None, float]:
    with Stack(workdir, speed=speed) as st, st.client() as c:
        upload(c, square(50.0), m2.MAV_MISSION_TYPE_FENCE)
        set_param(c, "GF_PREDICT", 1.0 if predict else 0.0)
        set_param(c, "MPC_XY_CRUISE", 4.0)
        arm_and_take_off(c, 5.0)
        fast_position(c)
        reposition(c, 130.0, 0.0, 5.0)
        pos: list[Any] = []
        fence_ms = None
        start = None
        deadline = time.monotonic() + 240.0
        while time.monotonic() < deadline:
            msg = c.recv(["LOCAL_POSITION_NED", "FENCE_STATUS"], 2.0)
            if msg is None:
                continue
            if msg.get_type() == "FENCE_STATUS":
                if msg.breach_status == 1 and fence_ms is None:
                    fence_ms = msg.breach_time
                continue
            pos.append(msg)
            start = msg.time_boot_ms if start is None else start
            if msg.time_boot_ms - start > 40_000:
                break
        crossed = None
        for a, b in zip(pos, pos[1:], strict=False):
            if a.x <= 50.0 < b.x:
                crossed = a.time_boot_ms + (50.0 - a.x) / (b.x - a.x) * (b.time_boot_ms - a.time_boot_ms)
                break
        overshoot = max(m.x for m in pos) - 50.0
        delay = None if crossed is None or fence_ms is None else (fence_ms - crossed) / 1000.0
        return delay, overshoot


def rally(workdir: Path, speed: str) -> float:
    with Stack(workdir, speed=speed) as st, st.client() as c:
        upload(c, [rally_point(40.0, 0.0, 8.0), rally_point(0.0, -150.0, 12.0)], m2.MAV_MISSION_TYPE_RALLY)
        arm_and_take_off(c, 5.0)
        reposition(c, 30.0, 0.0, 5.0)
        c.recv("LOCAL_POSITION_NED", 120.0, cond=lambda m: math.hypot(m.x - 30.0, m.y) < 1.0)
        c.command(m2.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        c.wait_heartbeat(lambda h: not armed(h), timeout_s=240.0)
        pos = c.recv("LOCAL_POSITION_NED", 5.0)
        return math.hypot(pos.x - 40.0, pos.y)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", default="10")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        print(f"GCS loss: Hold delay before RTL {gcs_loss(d / 'gcs', args.speed):.2f} s simulated (COM_FAIL_ACT_T 5 s)")
        for predict in (False, True):
            delay, overshoot = breach(d / f"fence{int(predict)}", args.speed, predict)
            when = "no breach (stopped before the fence)" if delay is None else f"breach reported {delay:.3f} s"
            print(f"fence 50 m, reposition to 130 m, GF_PREDICT {int(predict)}: {when} after the crossing; "
                  f"overshoot {overshoot:+.2f} m")
        print(f"rally: RTL landed {rally(d / 'rally', args.speed):.2f} m from the nearest rally point")
    return 0


if __name__ == "__main__":
    sys.exit(main())
