"""The autopilot's simulator link as seen from a ground station: stalls, restarts, simulated time.

A stalled or vanished simulator is reported (STATUSTEXT and stderr) while the ground stations keep being
served (heartbeats go on); frames coming back (or a restarted simulator) are picked up again. Every time
field the autopilot sends is simulated time (ARCHITECTURE.md, Time).
"""

from __future__ import annotations

import time
from pathlib import Path

from pymavlink.dialects.v20 import common as m2
from stack import GcsClient, Stack, armed


def sim_time_s(c: GcsClient) -> float:
    """The vehicle's time from the freshest ATTITUDE (what queued up in the socket is skipped)."""
    att = c.recv("ATTITUDE", 5.0)
    assert att is not None, "no ATTITUDE"
    while True:
        newer = c.conn.recv_match(type="ATTITUDE", blocking=False)
        if newer is None:
            return float(att.time_boot_ms) * 1e-3
        att = newer


def statustext(c: GcsClient, words: str, timeout_s: float) -> str | None:
    msg = c.recv("STATUSTEXT", timeout_s, cond=lambda m: words in m.text)
    return None if msg is None else str(msg.text)


def test_stalled_simulator_reported_heartbeats_go_on_and_recovery(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="5") as st, st.client() as c:
        assert c.wait_heartbeat() is not None
        t_before = sim_time_s(c)
        st.pause_sim()  # SIGSTOP: frames stop, the process stays
        try:
            text = statustext(c, "quiet for", 10.0)
            assert text is not None and "simulator 127.0.0.1:" in text, "no stall report"
            heartbeats = [m for m in c.messages(3.0, "HEARTBEAT") if m.get_srcComponent() == 1]
            assert len(heartbeats) >= 2, "heartbeats stopped while the simulator stalled"
            ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [1])
            assert ack is not None and ack.result == m2.MAV_RESULT_TEMPORARILY_REJECTED
            frozen = sim_time_s(c)
            assert sim_time_s(c) == frozen, "time advanced without frames"
        finally:
            st.resume_sim()
        assert statustext(c, "resumed", 10.0) is not None
        t_after = sim_time_s(c)
        time.sleep(1.0)
        assert sim_time_s(c) > t_after >= t_before
        log = st.log_text()
        assert "quiet for" in log and "resumed" in log


def test_restarted_simulator_resets_and_flies_on(tmp_path: Path) -> None:
    with Stack(tmp_path, speed="5") as st, st.client() as c:
        assert c.wait_heartbeat() is not None
        time.sleep(2.0)
        t_old = sim_time_s(c)
        assert t_old > 2.0
        port = st.sim_port
        st.kill_sim()
        assert statustext(c, "quiet for", 10.0) is not None
        assert c.wait_heartbeat() is not None
        st.start_sim(port=port)  # the same port: it learns the autopilot from its hello heartbeats
        assert statustext(c, "reset", 15.0) is not None, "no reset report after the restart"
        t_new = sim_time_s(c)
        assert t_new < t_old
        time.sleep(1.0)
        assert sim_time_s(c) > t_new
        hb = c.wait_heartbeat()
        assert hb is not None and not armed(hb)


def test_time_fields_are_simulated_time(tmp_path: Path) -> None:
    # At half speed the autopilot's clocks must run at half the wall clock (a wall-clock stamp would run at 1).
    with Stack(tmp_path, speed="0.5") as st, st.client() as c:
        assert c.wait_heartbeat() is not None
        first = c.recv("ATTITUDE", 5.0)
        assert first is not None
        w0 = time.monotonic()
        last = None
        for msg in c.messages(4.0, "ATTITUDE"):  # received as they come: no queueing delay
            last, w1 = msg, time.monotonic()
        assert last is not None
        ratio = (last.time_boot_ms - first.time_boot_ms) * 1e-3 / (w1 - w0)
        assert 0.3 < ratio < 0.7, ratio
        gp = c.recv("GLOBAL_POSITION_INT")
        gps = c.recv("GPS_RAW_INT")
        att = c.recv("ATTITUDE")
        assert gp is not None and gps is not None and att is not None
        # the same clock in every message (within the few frames between them)
        assert abs(gps.time_usec * 1e-3 - att.time_boot_ms) < 3000.0
        assert abs(gp.time_boot_ms - att.time_boot_ms) < 3000.0
