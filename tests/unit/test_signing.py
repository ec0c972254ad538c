"""MAVLink 2 message signing (autopilot/shell/signing.py, MAVLINK_REQUIREMENTS.md section 6).

The signature is checked byte for byte against pymavlink's signer; the acceptance rules (replay, wrong key,
stale timestamp, unsigned policy) on LinkSigning with a fake wall clock; SETUP_SIGNING and the receive path
through GcsHub with an in-memory endpoint (no sockets).
"""

from __future__ import annotations

import logging
import os
import stat
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as m2

from autopilot.shell.gcs import GcsHub
from autopilot.shell.signing import (
    MAX_LAG_TICKS,
    PERSIST_INTERVAL_S,
    TICKS_PER_S,
    LinkSigning,
    Rejection,
    SigningKeyError,
    SigningManager,
    SigningOptions,
    frame_signature,
    is_signed,
    load_key_file,
    parse_key,
    save_key_file,
    signature_block,
    timestamp_at,
)

KEY = bytes(range(1, 33))
OTHER_KEY = bytes(range(101, 133))
T0_UNIX_S = 1_700_000_000.0
T0 = timestamp_at(T0_UNIX_S)


class FakeClock:
    def __init__(self, unix_s: float = T0_UNIX_S) -> None:
        self.unix_s = unix_s

    def __call__(self) -> float:
        return self.unix_s

    def ticks(self) -> int:
        return timestamp_at(self.unix_s)


def signer(key: bytes | None, timestamp: int = T0, link_id: int = 0, sysid: int = 255, compid: int = 190
           ) -> m2.MAVLink:
    """A pymavlink sender that signs with ``key`` (unsigned for None)."""
    mav = m2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.link_id = link_id
        mav.signing.timestamp = timestamp
        mav.signing.sign_outgoing = True
    return mav


def arm(mav: m2.MAVLink, target_system: int = 1) -> bytes:
    return bytes(mav.command_long_encode(target_system, 1, m2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0
                                         ).pack(mav))


def link_signing(clock: FakeClock, allow_unsigned: bool = False, key: bytes = KEY) -> LinkSigning:
    return LinkSigning(key, 7, clock.ticks(), allow_unsigned, clock.ticks, m2.MAVLink(None, 1, 1).signing)


def check(ls: LinkSigning, frame: bytes) -> Rejection | None:
    msg = m2.MAVLink(None).decode(bytearray(frame))
    return ls.check(msg.get_msgbuf(), msg.get_msgId(), msg.get_srcSystem(), msg.get_srcComponent())


# ---- the signature --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("link_id", [0, 1, 200, 255])
@pytest.mark.parametrize("timestamp", [0, 1, T0, 2**48 - 5])
def test_signature_is_byte_identical_to_pymavlink(link_id: int, timestamp: int) -> None:
    mav = signer(KEY, timestamp, link_id)
    frames = [arm(mav), bytes(mav.heartbeat_encode(6, 8, 0, 0, 4).pack(mav)),
              bytes(mav.statustext_encode(6, b"x" * 50).pack(mav)),
              bytes(mav.param_request_list_encode(1, 1).pack(mav))]
    for i, frame in enumerate(frames):
        assert is_signed(frame)
        assert frame[2] == m2.MAVLINK_IFLAG_SIGNED
        assert signature_block(frame)[:2] == (link_id, timestamp + i)
        assert frame_signature(KEY, frame[:-6]) == frame[-6:]
        assert frame_signature(OTHER_KEY, frame[:-6]) != frame[-6:]


def test_unsigned_and_mavlink1_frames_are_not_signed() -> None:
    assert not is_signed(arm(signer(None)))
    mav1 = signer(None)
    assert not is_signed(bytes(mav1.heartbeat_encode(6, 8, 0, 0, 4).pack(mav1, force_mavlink1=True)))


def test_timestamp_epoch_and_units() -> None:
    assert timestamp_at(1_420_070_400.0) == 0
    assert timestamp_at(1_420_070_401.5) == 150_000  # 10 us ticks
    assert timestamp_at(0.0) == 0


def test_outgoing_frames_verify_in_pymavlink_and_follow_the_wall_clock() -> None:
    clock = FakeClock()
    tx = m2.MAVLink(None, srcSystem=1, srcComponent=1)
    ls = LinkSigning(KEY, 7, 0, False, clock.ticks, tx.signing)
    rx = m2.MAVLink(None)
    rx.signing.secret_key = KEY
    stamps = []
    for step_s in (0.0, 0.0, 0.0, 2.0, -30.0, 0.0):  # the wall clock may even go backwards
        clock.unix_s += step_s
        ls.before_send()
        frame = bytes(tx.heartbeat_encode(2, 12, 0, 0, 3).pack(tx))
        msg = rx.decode(bytearray(frame))
        assert msg.get_signed() and msg.get_link_id() == 7
        stamps.append(signature_block(frame)[1])
    assert stamps[0] == T0 and stamps[1:3] == [T0 + 1, T0 + 2]
    assert stamps[3] == T0 + 2 * TICKS_PER_S
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False)), stamps


# ---- acceptance rules ----------------------------------------------------------------------------------------------
def test_good_frame_accepted_and_replay_rejected() -> None:
    clock = FakeClock()
    ls = link_signing(clock)
    mav = signer(KEY)
    first, second = arm(mav), arm(mav)
    assert check(ls, first) is None
    assert check(ls, first) is Rejection.REPLAY
    assert check(ls, second) is None
    assert check(ls, first) is Rejection.REPLAY
    assert (ls.stats.signed, ls.stats.replay, ls.stats.rejected) == (2, 2, 2)


def test_same_timestamp_from_another_stream_is_accepted() -> None:
    """Streams are (sysid, compid, link_id): the same timestamp on another link_id is no replay."""
    clock = FakeClock()
    ls = link_signing(clock)
    assert check(ls, arm(signer(KEY, T0, link_id=0))) is None
    assert check(ls, arm(signer(KEY, T0, link_id=1))) is None
    assert check(ls, arm(signer(KEY, T0, link_id=0, compid=191))) is None
    assert check(ls, arm(signer(KEY, T0, link_id=0))) is Rejection.REPLAY


def test_wrong_key_and_tampered_signature_rejected() -> None:
    clock = FakeClock()
    ls = link_signing(clock)
    assert check(ls, arm(signer(OTHER_KEY))) is Rejection.BAD_SIGNATURE
    frame = bytearray(arm(signer(KEY)))
    frame[-1] ^= 0x01
    assert check(ls, bytes(frame)) is Rejection.BAD_SIGNATURE
    frame = bytearray(arm(signer(KEY)))
    frame[-13] ^= 0x01  # the link_id is covered by the signature
    assert check(ls, bytes(frame)) is Rejection.BAD_SIGNATURE
    assert ls.stats.bad_signature == 3 and ls.stats.signed == 0


def test_forged_frame_does_not_block_the_stream() -> None:
    """A bad signature must not record its timestamp (pymavlink's own check does, before verifying)."""
    clock = FakeClock()
    ls = link_signing(clock)
    assert check(ls, arm(signer(OTHER_KEY, T0 + 1000 * TICKS_PER_S))) is Rejection.BAD_SIGNATURE
    assert check(ls, arm(signer(KEY, T0))) is None


def test_timestamp_more_than_a_minute_old_rejected() -> None:
    clock = FakeClock()
    ls = link_signing(clock)
    assert check(ls, arm(signer(KEY, T0 - MAX_LAG_TICKS - 1))) is Rejection.STALE
    assert check(ls, arm(signer(KEY, T0 - MAX_LAG_TICKS, link_id=1))) is None
    # an established stream whose timestamps fall behind our clock is rejected too
    mav = signer(KEY, T0, link_id=2)
    assert check(ls, arm(mav)) is None
    clock.unix_s += 61.0
    assert check(ls, arm(mav)) is Rejection.STALE
    assert ls.stats.stale == 2


def test_newer_frame_raises_our_timestamp() -> None:
    clock = FakeClock()
    ls = link_signing(clock)
    ahead = T0 + 500 * TICKS_PER_S
    assert check(ls, arm(signer(KEY, ahead))) is None
    assert ls.timestamp == ahead
    # now a frame at the wall clock is more than a minute behind us
    assert check(ls, arm(signer(KEY, T0, link_id=3))) is Rejection.STALE


def test_unsigned_rejected_unless_allowed_radio_status_always_allowed() -> None:
    clock = FakeClock()
    strict, lenient = link_signing(clock), link_signing(clock, allow_unsigned=True)
    plain = signer(None)
    radio = bytes(plain.radio_status_encode(200, 190, 100, 80, 70, 0, 0).pack(plain))
    assert check(strict, arm(plain)) is Rejection.UNSIGNED
    assert check(strict, radio) is None
    assert check(lenient, arm(plain)) is None
    # allowing unsigned frames does not let bad signed ones through
    assert check(lenient, arm(signer(OTHER_KEY))) is Rejection.BAD_SIGNATURE
    assert check(lenient, arm(signer(KEY))) is None
    assert (strict.stats.unsigned, strict.stats.unsigned_allowed) == (1, 1)
    assert (lenient.stats.unsigned_allowed, lenient.stats.signed) == (1, 1)


# ---- keys and persistence -----------------------------------------------------------------------------------------
def test_parse_key_errors_never_echo_the_key() -> None:
    assert parse_key(KEY.hex().upper() + "\n", "x") == KEY
    bad = "zz" + KEY.hex()[2:]
    for text in (KEY.hex()[:-1], bad, "00" * 32):
        with pytest.raises(SigningKeyError) as err:
            parse_key(text, "--signing-key")
        assert "--signing-key" in str(err.value)
        assert text not in str(err.value) and KEY.hex()[4:] not in str(err.value)


def test_key_file_roundtrip_mode_0600_and_removal(tmp_path: Path) -> None:
    path = tmp_path / "signing.key"
    assert load_key_file(path) is None
    save_key_file(path, KEY)
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o600
    assert load_key_file(path) == KEY
    save_key_file(path, None)
    assert not path.exists()
    path.write_text("not a key\n")
    with pytest.raises(SigningKeyError, match="signing.key"):
        load_key_file(path)


def test_timestamp_persisted_once_a_minute_and_restored_ahead(tmp_path: Path) -> None:
    clock = FakeClock()
    ts_file = tmp_path / "signing.key.timestamp"
    options = SigningOptions(key=KEY, timestamp_file=ts_file)
    manager = SigningManager(options, wall_clock=clock)
    ls = manager.for_link("udp-server", "udp-server:127.0.0.1:5760", m2.MAVLink(None, 1, 1).signing)
    assert ls is not None and ls.timestamp == T0
    manager.poll(100.0, [ls])
    assert not ts_file.exists()
    manager.poll(100.0 + PERSIST_INTERVAL_S - 1.0, [ls])
    assert not ts_file.exists()
    clock.unix_s += 60.0
    manager.poll(100.0 + PERSIST_INTERVAL_S, [ls])
    assert int(ts_file.read_text()) == T0 + 60 * TICKS_PER_S
    # a restart with the wall clock set back by an hour still starts after everything sent before
    earlier = FakeClock(T0_UNIX_S - 3600.0)
    again = SigningManager(options, wall_clock=earlier)
    ls2 = again.for_link("serial", "serial:/dev/ttyS0", m2.MAVLink(None, 1, 1).signing)
    assert ls2 is not None
    assert ls2.timestamp == T0 + 60 * TICKS_PER_S + int(PERSIST_INTERVAL_S * TICKS_PER_S)


def test_manager_selects_links_and_hides_the_key() -> None:
    manager = SigningManager(SigningOptions(key=KEY, signed_links=("udp-server", "udp-out:127.0.0.1:14550")))
    st = m2.MAVLink(None, 1, 1).signing
    assert manager.for_link("udp-server", "udp-server:127.0.0.1:5760", st) is not None
    assert manager.for_link("udp-out", "udp-out:127.0.0.1:14550", st) is not None
    assert manager.for_link("udp-out", "udp-out:127.0.0.1:14540", st) is None
    assert manager.for_link("serial", "serial:/dev/ttyS0", st) is None
    assert SigningManager(SigningOptions()).for_link("serial", "serial:/dev/ttyS0", st) is None
    for text in (repr(manager), repr(manager.options), str(manager.options)):
        assert KEY.hex() not in text and repr(KEY) not in text


# ---- the receive path and SETUP_SIGNING through GcsHub (in-memory endpoints) -----------------------------------------
class MemoryEndpoint:
    """An endpoint without a socket: ``inbox`` is what peers sent, ``sent`` what we sent."""

    def __init__(self, kind: str, name: str) -> None:
        self.kind = kind
        self.name = name
        self.inbox: list[tuple[Any, bytes]] = []
        self.sent: list[tuple[Any, bytes]] = []

    def fixed_addresses(self) -> tuple[Any, ...]:
        return ()

    def receive(self, max_datagrams: int) -> list[tuple[Any, bytes]]:
        out, self.inbox = self.inbox[:max_datagrams], self.inbox[max_datagrams:]
        return out

    def send(self, address: Any, data: bytes) -> bool:
        self.sent.append((address, data))
        return True


PEER = ("127.0.0.1", 40000)


def received(hub: GcsHub, ep: MemoryEndpoint, *frames: bytes) -> list[str]:
    ep.inbox.extend((PEER, f) for f in frames)
    return [msg.get_type() for _link, msg in hub.receive(ep, 1.0)]  # type: ignore[arg-type]


def setup_signing(mav: m2.MAVLink, key: bytes, target: tuple[int, int] = (1, 1), timestamp: int = T0) -> bytes:
    return bytes(mav.setup_signing_encode(target[0], target[1], list(key), timestamp).pack(mav))


def make_hub(*endpoints: MemoryEndpoint, **options: Any) -> GcsHub:
    hub = GcsHub(1, 1, endpoints, 0.0)  # type: ignore[arg-type]
    hub.set_signing(SigningManager(SigningOptions(**options), wall_clock=FakeClock()))
    return hub


def test_hub_drops_and_counts_rejected_frames_and_signs_replies() -> None:
    ep = MemoryEndpoint("udp-server", "udp-server:127.0.0.1:5760")
    hub = make_hub(ep, key=KEY)
    good = signer(KEY)
    assert received(hub, ep, arm(good), arm(signer(None)), arm(signer(OTHER_KEY)), arm(good)) == ["COMMAND_LONG"] * 2
    link = next(iter(hub.links.values()))
    assert link.stats.signing_rejected == 2 and hub.totals().signing_rejected == 2
    assert hub.signing_totals().signed == 2
    link.send(link.tx.heartbeat_encode(2, 12, 0, 0, 3))
    rx = m2.MAVLink(None)
    rx.signing.secret_key = KEY
    assert rx.decode(bytearray(ep.sent[-1][1])).get_signed()


def test_replay_from_another_peer_rejected() -> None:
    """The stream table is shared: a frame captured on one link cannot be replayed from another address."""
    ep = MemoryEndpoint("udp-server", "udp-server:127.0.0.1:5760")
    hub = make_hub(ep, key=KEY)
    frame = arm(signer(KEY))
    assert received(hub, ep, frame) == ["COMMAND_LONG"]
    ep.inbox.append((("127.0.0.1", 40001), frame))
    assert hub.receive(ep, 1.0) == []  # type: ignore[arg-type]
    assert hub.signing_totals().replay == 1 and len(hub.links) == 2


def test_hub_without_key_accepts_everything_unsigned() -> None:
    ep = MemoryEndpoint("udp-server", "udp-server:127.0.0.1:5760")
    hub = make_hub(ep)
    assert received(hub, ep, arm(signer(None)), arm(signer(OTHER_KEY))) == ["COMMAND_LONG"] * 2
    link = next(iter(hub.links.values()))
    link.send(link.tx.heartbeat_encode(2, 12, 0, 0, 3))
    assert not is_signed(ep.sent[-1][1])


def test_setup_signing_only_on_a_secure_link_and_addressed_to_us(caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level(logging.DEBUG)
    udp = MemoryEndpoint("udp-server", "udp-server:127.0.0.1:5760")
    radio = MemoryEndpoint("serial", "serial:/dev/ttyUSB0")
    hub = make_hub(udp, radio)
    gcs = signer(None)

    def deliver(ep: MemoryEndpoint, frame: bytes) -> bool:
        ep.inbox.append((PEER, frame))
        [(link, msg)] = hub.receive(ep, 1.0)  # type: ignore[arg-type]
        return hub.setup_signing(link, msg)

    assert not deliver(udp, setup_signing(gcs, KEY))  # UDP is not secure by default
    assert not deliver(radio, setup_signing(gcs, KEY, target=(0, 0)))  # broadcast
    assert not deliver(radio, setup_signing(gcs, KEY, target=(1, 0)))
    assert hub.signing is not None and not hub.signing.active
    assert deliver(radio, setup_signing(gcs, KEY))
    assert hub.signing.active
    # every link signs and verifies now
    assert received(hub, udp, arm(signer(None))) == []
    assert received(hub, udp, arm(signer(KEY))) == ["COMMAND_LONG"]
    # on the secure link an unsigned SETUP_SIGNING may replace a lost key, or turn signing off
    assert deliver(radio, setup_signing(gcs, bytes(32), timestamp=0))
    assert not hub.signing.active
    assert received(hub, udp, arm(signer(None))) == ["COMMAND_LONG"]
    assert KEY.hex() not in caplog.text and str(list(KEY)) not in caplog.text


def test_setup_signing_key_saved_to_the_key_file(tmp_path: Path) -> None:
    path = tmp_path / "signing.key"
    radio = MemoryEndpoint("serial", "serial:/dev/ttyUSB0")
    hub = make_hub(radio, key_file=path, timestamp_file=tmp_path / "signing.key.timestamp")
    radio.inbox.append((PEER, setup_signing(signer(None), OTHER_KEY, timestamp=T0 + 5)))
    [(link, msg)] = hub.receive(radio, 1.0)  # type: ignore[arg-type]
    assert hub.setup_signing(link, msg)
    assert load_key_file(path) == OTHER_KEY
    assert link.signing is not None and link.signing.timestamp == T0 + 5
    hub.save_signing()
    assert int((tmp_path / "signing.key.timestamp").read_text()) == T0 + 5
