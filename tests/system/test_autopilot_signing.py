"""MAVLink 2 message signing over real UDP (MAVLINK_REQUIREMENTS.md section 6, autopilot/shell/signing.py).

The stack runs with a key; pymavlink ground stations with the same key, with none and with another key
talk to the autopilot's UDP server. Without a key nothing changes (test_autopilot_mavlink.py and
test_autopilot_commands.py run unsigned). SETUP_SIGNING on a link marked secure sets the key and saves it.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as m2
from stack import GcsClient, Stack

KEY = bytes.fromhex("6b1f0c2e9d8a7b6c5d4e3f201f2e3d4c5b6a79880716253443526170819fa0b1")
OTHER_KEY = bytes(reversed(KEY))
NO_ACK_WAIT_S = 2.0


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    with Stack(tmp_path_factory.mktemp("signing"), speed="5", autopilot_args=["--signing-key", KEY.hex()]) as st:
        yield st


def client(stack: Stack, key: bytes | None, source_system: int) -> GcsClient:
    """A pymavlink ground station on the UDP server port, signing with ``key`` (and verifying what it gets)."""
    conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{stack.gcs_port}", source_system=source_system,
                                      source_component=190, dialect="common")
    if key is not None:
        conn.setup_signing(key, sign_outgoing=True)
    return GcsClient("", stack.sysid, conn=conn)


def request_version(c: GcsClient) -> bytes:
    """COMMAND_LONG REQUEST_MESSAGE(AUTOPILOT_VERSION) as sent (the frame's bytes, for replaying)."""
    msg = c.mav.command_long_encode(c.target_system, 1, m2.MAV_CMD_REQUEST_MESSAGE, 0,
                                    m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0)
    frame = bytes(msg.pack(c.mav))
    c.mav.seq = (c.mav.seq + 1) & 0xFF
    c.conn.write(frame)
    return frame


def ack_for(c: GcsClient, command: int, timeout_s: float) -> object:
    return c.recv("COMMAND_ACK", timeout_s, cond=lambda m: m.command == command)


def test_signed_client_gets_signed_heartbeats_and_acks(stack: Stack) -> None:
    with client(stack, KEY, 250) as c:
        hb = c.wait_heartbeat()
        assert hb is not None, "no HEARTBEAT verified with the key"
        assert hb.get_signed(), "HEARTBEAT not signed"
        assert c.mav.signing.badsig_count == 0
        request_version(c)
        ack = ack_for(c, m2.MAV_CMD_REQUEST_MESSAGE, 5.0)
        assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED
        assert (ack.target_system, ack.target_component) == (250, 190) and ack.get_signed()
        ver = c.recv("AUTOPILOT_VERSION")
        assert ver is not None and ver.get_signed()
        ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [1])
        assert ack is not None and ack.get_signed()
        if ack.result == m2.MAV_RESULT_ACCEPTED:
            ack = c.command(m2.MAV_CMD_COMPONENT_ARM_DISARM, [0])
            assert ack is not None and ack.result == m2.MAV_RESULT_ACCEPTED


def test_replayed_signed_command_ignored(stack: Stack) -> None:
    """A repeated command is normally ACKed again (idempotent duplicates); the same signed frame is not,
    neither from the same peer nor from another address."""
    with client(stack, KEY, 249) as c, client(stack, None, 248) as other:
        assert c.wait_heartbeat() is not None
        frame = request_version(c)
        assert ack_for(c, m2.MAV_CMD_REQUEST_MESSAGE, 5.0) is not None
        c.conn.write(frame)
        assert ack_for(c, m2.MAV_CMD_REQUEST_MESSAGE, NO_ACK_WAIT_S) is None, "replayed frame was acted on"
        other.conn.write(frame)
        assert ack_for(other, m2.MAV_CMD_REQUEST_MESSAGE, NO_ACK_WAIT_S) is None, "replay from another port"
        request_version(c)  # a fresh signed frame still works
        assert ack_for(c, m2.MAV_CMD_REQUEST_MESSAGE, 5.0) is not None


@pytest.mark.parametrize("key", [None, OTHER_KEY], ids=["unsigned", "wrong-key"])
def test_unsigned_or_wrong_key_client_ignored(stack: Stack, key: bytes | None) -> None:
    with client(stack, key, 247) as c:
        c.command_long(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION])
        assert ack_for(c, m2.MAV_CMD_REQUEST_MESSAGE, NO_ACK_WAIT_S) is None, "command from a keyless client ACKed"
        if key is None:  # it still hears the (signed) heartbeats, which it cannot verify
            hb = c.wait_heartbeat()
            assert hb is not None and hb.get_msgbuf()[2] & m2.MAVLINK_IFLAG_SIGNED
    reason = "unsigned" if key is None else "bad signature"
    with client(stack, KEY, 246) as c:  # the drops show in SYS_STATUS errors_comm, as bad frames do
        st = c.recv("SYS_STATUS", 5.0)
        assert st is not None and st.errors_comm > 0
    text = stack.log_text()
    assert any("signing: dropped" in line and "from sysid 247 compid 190" in line and line.endswith(
        f": {reason} (further drops counted)") for line in text.splitlines()), "rejection not logged"
    assert KEY.hex() not in text.lower()


def test_setup_signing_on_a_secure_link_sets_and_saves_the_key(make_stack: Callable[..., Stack],
                                                              tmp_path: Path) -> None:
    key_file = tmp_path / "signing.key"
    st = make_stack(speed="5", autopilot_args=["--signing-key-file", str(key_file),
                                               "--signing-secure-links", "udp-server"])
    with client(st, None, 246) as c:
        request_version(c)
        assert ack_for(c, m2.MAV_CMD_REQUEST_MESSAGE, 5.0) is not None, "no key yet: unsigned must work"
        c.mav.setup_signing_send(st.sysid, 1, list(KEY), 0)
        c.conn.setup_signing(KEY, sign_outgoing=True)
        hb = c.recv("HEARTBEAT", 5.0, cond=lambda m: m.get_signed())
        assert hb is not None, "no signed HEARTBEAT after SETUP_SIGNING"
        request_version(c)
        assert ack_for(c, m2.MAV_CMD_REQUEST_MESSAGE, 5.0) is not None
    with client(st, None, 245) as plain:
        plain.command_long(m2.MAV_CMD_REQUEST_MESSAGE, [m2.MAVLINK_MSG_ID_AUTOPILOT_VERSION])
        assert ack_for(plain, m2.MAV_CMD_REQUEST_MESSAGE, NO_ACK_WAIT_S) is None
    st.stop()
    assert key_file.read_text().strip() == KEY.hex()
    assert stat.S_IMODE(os.stat(key_file).st_mode) == 0o600
    stamp = int((tmp_path / "signing.key.timestamp").read_text())
    assert stamp > (1_700_000_000 - 1_420_070_400) * 100_000
    text = st.log_text()
    assert "message signing key set by SETUP_SIGNING" in text and KEY.hex() not in text.lower()
