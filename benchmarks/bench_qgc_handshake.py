"""What QGroundControl's PX4 plugin waits for, timed (wall clock, ms): the connect sequence, SET_MODE to HEARTBEAT.

A stack (``python -m sitl --speed 1`` + ``python -m autopilot``, default ``px4`` personality) and the ground
station of ``tests/system/qgc_client.py``, which does what QGC does:

- REQUEST_MESSAGE(AUTOPILOT_VERSION) to the message (QGC: the connect sequence's first state);
- the whole initial connect sequence (AUTOPILOT_VERSION, AVAILABLE_MODES one by one, component information,
  every parameter, mission, fence and rally by capability);
- SET_MODE to the first HEARTBEAT that shows the mode (QGC waits 1.3 s per try), alternating Hold / Ready;
- ARM to the first HEARTBEAT that shows it armed (QGC waits 1.5 s), then disarm (1.6 s apart: an identical
  command within 1.5 s would be taken for a retransmission).

    python benchmarks/bench_qgc_handshake.py [--n N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "system"))

from pymavlink.dialects.v20 import development as dev  # noqa: E402
from qgc_client import InitialConnect, QgcClient  # noqa: E402
from stack import Stack  # noqa: E402


def _ms(t0: float) -> float:
    return 1e3 * (time.perf_counter() - t0)


def _row(name: str, times: list[float]) -> str:
    times = sorted(times)
    p95 = times[min(len(times) - 1, int(0.95 * len(times)))]
    return f"{name:<44}{len(times):>5}{statistics.median(times):>10.1f}{p95:>9.1f}{times[-1]:>9.1f}"


def measure(n: int, workdir: Path) -> list[tuple[str, list[float]]]:
    rows: dict[str, list[float]] = {"connect sequence (whole)": [], "AUTOPILOT_VERSION request -> message": [],
                                    "SET_MODE -> HEARTBEAT shows the mode": [], "ARM -> HEARTBEAT shows armed": []}
    with Stack(workdir, speed="1") as st:
        for _ in range(max(1, n // 10)):
            q = QgcClient(f"udpout:127.0.0.1:{st.gcs_port}", st.sysid)
            t0 = time.perf_counter()
            InitialConnect(q).run()
            rows["connect sequence (whole)"].append(_ms(t0))
            q.close()
        q = QgcClient(f"udpout:127.0.0.1:{st.gcs_port}", st.sysid)
        InitialConnect(q).run()
        assert q.wait_for(lambda: q.ready_to_fly is True, 30.0)
        for k in range(n):
            t0 = time.perf_counter()
            result, ver = q.request_message(dev.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            assert ver is not None
            rows["AUTOPILOT_VERSION request -> message"].append(_ms(t0))
            name = "Hold" if k % 2 == 0 else "Ready"
            custom = next(c for c, m in q.modes.items() if m == name)
            t0 = time.perf_counter()
            q.mav.set_mode_send(q.target_system, dev.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom)
            assert q.wait_for(lambda name=name: q.flight_mode == name, 3.0)  # type: ignore[misc]
            rows["SET_MODE -> HEARTBEAT shows the mode"].append(_ms(t0))
        for _ in range(max(1, n // 10)):
            t0 = time.perf_counter()
            q.mav.command_long_send(q.target_system, 1, dev.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            if not q.wait_for(lambda: q.armed, 3.0):
                raise RuntimeError(f"not armed; vehicle log:\n{st.log_text()[-1500:]}")
            rows["ARM -> HEARTBEAT shows armed"].append(_ms(t0))
            q.command_ack(dev.MAV_CMD_COMPONENT_ARM_DISARM, [0.0])
            assert q.wait_for(lambda: not q.armed, 3.0)
            time.sleep(1.6)  # an identical ARM within 1.5 s is a retransmission (commands.DUPLICATE_WINDOW_S)
        q.close()
    return list(rows.items())


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=40, help="mode changes and version requests (default 40)")
    args = p.parse_args()
    print(f"python {sys.version.split()[0]}; simulator --speed 1; over UDP 127.0.0.1")
    print(f"{'what (wall clock)':<44}{'n':>5}{'median ms':>10}{'p95 ms':>9}{'max ms':>9}")
    with tempfile.TemporaryDirectory() as tmp:
        for name, times in measure(args.n, Path(tmp)):
            print(_row(name, times))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
