"""The serial endpoint (``--serial DEVICE[:BAUD]``) over a pseudo-terminal pair, pymavlink on the other end."""

from __future__ import annotations

import os
import select
import time
import tty
from pathlib import Path
from typing import Any

from pymavlink.dialects.v20 import common as m2
from stack import Stack


class PtyGcs:
    """A pymavlink ground station on the master side of a pty."""

    def __init__(self, master_fd: int) -> None:
        self.fd = master_fd
        self.mav = m2.MAVLink(self, srcSystem=255, srcComponent=190)
        self.mav.robust_parsing = True
        self.pending: list[Any] = []

    def write(self, data: bytes) -> None:  # the MAVLink object's "file"
        os.write(self.fd, data)

    def recv(self, mtype: str, timeout_s: float = 5.0, cond: Any = None) -> Any:
        deadline = time.monotonic() + timeout_s
        while True:
            while self.pending:
                msg = self.pending.pop(0)
                if msg.get_type() == mtype and msg.get_srcSystem() == 1 and (cond is None or cond(msg)):
                    return msg
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            ready, _, _ = select.select([self.fd], [], [], min(left, 0.2))
            if ready:
                self.pending.extend(self.mav.parse_buffer(os.read(self.fd, 4096)) or [])


def test_serial_endpoint_heartbeat_and_command_ack(tmp_path: Path) -> None:
    master, slave = os.openpty()
    tty.setraw(slave)
    device = os.ttyname(slave)
    try:
        with Stack(tmp_path, speed="5", autopilot_args=["--serial", f"{device}:115200"]) as st:
            gcs = PtyGcs(master)
            hb = gcs.recv("HEARTBEAT", 10.0)
            assert hb is not None, f"no heartbeat on {device}:\n{st.log_text()[-2000:]}"
            assert hb.type == m2.MAV_TYPE_QUADROTOR and hb.get_srcComponent() == 1
            gcs.mav.heartbeat_send(m2.MAV_TYPE_GCS, m2.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            gcs.mav.command_long_send(1, 1, m2.MAV_CMD_REQUEST_MESSAGE, 0, m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
                                      0, 0, 0, 0, 0, 0)
            ack = gcs.recv("COMMAND_ACK", 5.0, cond=lambda m: m.command == m2.MAV_CMD_REQUEST_MESSAGE)
            assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
            assert (ack.target_system, ack.target_component) == (255, 190)
            assert gcs.recv("AUTOPILOT_VERSION", 5.0) is not None
            assert gcs.recv("GLOBAL_POSITION_INT", 5.0) is not None
    finally:
        os.close(master)
        os.close(slave)
