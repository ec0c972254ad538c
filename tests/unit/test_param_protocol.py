"""The parameter protocol and the MAVLink FTP refusal, driven with real pymavlink messages (no sockets)."""

from __future__ import annotations

import struct
from collections.abc import Hashable
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from autopilot.model.params import ParamSpec, ParamStore
from autopilot.shell.param_protocol import (
    BROADCAST,
    FTP_ERR_FILE_NOT_FOUND,
    FTP_ERR_UNKNOWN_COMMAND,
    FTP_OP_NAK,
    FTP_OP_OPEN_FILE_RO,
    MAV_PARAM_TYPE_REAL32,
    ParamProtocol,
    decode_param_id,
    decode_param_value,
)

SYSID = 2
GCS = mavlink2.MAVLink(None, srcSystem=255, srcComponent=190)
VEHICLE = mavlink2.MAVLink(None, srcSystem=SYSID, srcComponent=1)
PEER = ("udp", "127.0.0.1", 14550)

SPECS = [
    ParamSpec("MPC_XY_VEL_MAX", 5.0, 0.0, 20.0, "m/s", "max horizontal speed"),
    ParamSpec("MIS_TAKEOFF_ALT", 2.5, 0.5, 100.0, "m", "takeoff altitude"),
    ParamSpec("EXACTLY_16_CHARS", 0.125, -1.0, 1.0, "", "a name of exactly 16 characters"),
    ParamSpec("COM_DISARM_LAND", 2.0, 0.0, 20.0, "s", "auto-disarm delay"),
] + [ParamSpec(f"GAIN_{i:02d}", float(i), 0.0, 100.0, "", "filler") for i in range(60)]


def wire(msg: mavlink2.MAVLink_message, packer: mavlink2.MAVLink = GCS) -> Any:
    decoded = mavlink2.MAVLink(None).decode(bytearray(msg.pack(packer)))
    assert decoded is not None
    return decoded


def parsed(out: list[tuple[Hashable, mavlink2.MAVLink_message]]) -> list[tuple[Hashable, Any]]:
    return [(peer, wire(msg, VEHICLE)) for peer, msg in out]


class Recorder:
    def __init__(self) -> None:
        self.changed: list[str] = []

    def __call__(self, name: str) -> None:
        self.changed.append(name)


@pytest.fixture
def store() -> ParamStore:
    return ParamStore(SPECS)


@pytest.fixture
def changed() -> Recorder:
    return Recorder()


@pytest.fixture
def proto(store: ParamStore, changed: Recorder) -> ParamProtocol:
    return ParamProtocol(store, changed, sysid=SYSID, compid=1, params_per_s=100.0, burst=10)


def test_request_list_streams_every_parameter_paced(proto: ParamProtocol, store: ParamStore) -> None:
    msgs = parsed(proto.handle(wire(GCS.param_request_list_encode(SYSID, 1)), PEER, 0.0))
    assert len(msgs) == 10  # the first burst at once
    assert proto.poll(0.0) == []  # no tokens left
    t = 0.0
    while proto.streaming:
        t += 0.01
        batch = parsed(proto.poll(t))
        assert len(batch) <= 10
        msgs += batch
    assert t == pytest.approx(0.54, abs=0.02)  # 64 params at 100/s after a burst of 10 (the test's clock)
    assert {p for p, _ in msgs} == {PEER}
    assert [m.param_index for _, m in msgs] == list(range(len(store)))
    assert {m.param_count for _, m in msgs} == {len(store)}
    assert {m.param_type for _, m in msgs} == {MAV_PARAM_TYPE_REAL32}
    for _, m in msgs:
        name = store.name_at(m.param_index)
        assert m.param_id == name and m.param_value == pytest.approx(store.get(name), rel=1e-7)


def test_two_peers_stream_side_by_side_and_a_repeat_restarts(proto: ParamProtocol, store: ParamStore) -> None:
    other = ("udp", "127.0.0.1", 14540)
    proto.handle(wire(GCS.param_request_list_encode(SYSID, 1)), PEER, 0.0)
    proto.handle(wire(GCS.param_request_list_encode(SYSID, 0)), other, 0.0)
    seen: dict[Hashable, list[int]] = {PEER: list(range(10)), other: []}
    t = 0.0
    restarted = False
    while proto.streaming:
        t += 0.05
        out = proto.poll(t)
        if not restarted and t > 0.2:
            seen[other] = []
            out = [o for o in out if o[0] != other]
            out += proto.handle(wire(GCS.param_request_list_encode(SYSID, 1)), other, t)
            restarted = True
        for peer, m in parsed(out):
            seen[peer].append(m.param_index)
    assert sorted(seen[PEER]) == list(range(len(store)))
    assert seen[other] == list(range(len(store)))


def test_read_by_name_and_by_index_return_the_real_index(proto: ParamProtocol, store: ParamStore) -> None:
    peer, m = parsed(proto.handle(wire(GCS.param_request_read_encode(SYSID, 1, b"MIS_TAKEOFF_ALT", -1)), PEER, 0.0))[0]
    assert (peer, m.param_id, m.param_index, m.param_value, m.param_count) == (
        PEER, "MIS_TAKEOFF_ALT", 1, 2.5, len(store)
    )
    out = parsed(proto.handle(wire(GCS.param_request_read_encode(SYSID, 1, b"", 2)), PEER, 0.0))
    assert [(m.param_id, m.param_index, m.param_value) for _, m in out] == [("EXACTLY_16_CHARS", 2, 0.125)]
    out = parsed(proto.handle(wire(GCS.param_request_read_encode(SYSID, 1, b"EXACTLY_16_CHARS", -1)), PEER, 0.0))
    assert [m.param_index for _, m in out] == [2]


def test_unknown_name_or_index_gets_statustext_not_param_value(proto: ParamProtocol) -> None:
    out = parsed(proto.handle(wire(GCS.param_request_read_encode(SYSID, 1, b"NO_SUCH_PARAM", -1)), PEER, 0.0))
    assert [m.get_type() for _, m in out] == ["STATUSTEXT"]
    assert "NO_SUCH_PARAM" in out[0][1].text
    out = parsed(proto.handle(wire(GCS.param_request_read_encode(SYSID, 1, b"", 999)), PEER, 0.0))
    assert [m.get_type() for _, m in out] == ["STATUSTEXT"]


def test_set_stores_and_broadcasts_the_stored_value(
    proto: ParamProtocol, store: ParamStore, changed: Recorder
) -> None:
    out = parsed(proto.handle(wire(GCS.param_set_encode(SYSID, 1, b"MPC_XY_VEL_MAX", 7.25, 9)), PEER, 0.0))
    assert len(out) == 1
    peer, m = out[0]
    assert peer is BROADCAST
    assert (m.get_type(), m.param_id, m.param_value, m.param_type, m.param_index) == (
        "PARAM_VALUE", "MPC_XY_VEL_MAX", 7.25, MAV_PARAM_TYPE_REAL32, 0
    )
    assert store.get("MPC_XY_VEL_MAX") == 7.25
    assert changed.changed == ["MPC_XY_VEL_MAX"]


def test_set_out_of_range_echoes_the_unchanged_value_and_says_why(
    proto: ParamProtocol, store: ParamStore, changed: Recorder
) -> None:
    out = parsed(proto.handle(wire(GCS.param_set_encode(SYSID, 1, b"MPC_XY_VEL_MAX", 1000.0, 9)), PEER, 0.0))
    by_type = {m.get_type(): (p, m) for p, m in out}
    assert set(by_type) == {"PARAM_VALUE", "STATUSTEXT"}
    assert by_type["PARAM_VALUE"][0] is BROADCAST and by_type["PARAM_VALUE"][1].param_value == 5.0
    assert "MPC_XY_VEL_MAX" in by_type["STATUSTEXT"][1].text and "20" in by_type["STATUSTEXT"][1].text
    assert store.get("MPC_XY_VEL_MAX") == 5.0 and changed.changed == []


def test_set_nan_is_refused(proto: ParamProtocol, store: ParamStore) -> None:
    out = parsed(proto.handle(wire(GCS.param_set_encode(SYSID, 1, b"COM_DISARM_LAND", float("nan"), 9)), PEER, 0.0))
    assert {m.get_type() for _, m in out} == {"PARAM_VALUE", "STATUSTEXT"}
    assert store.get("COM_DISARM_LAND") == 2.0


def test_set_unknown_name_creates_nothing(proto: ParamProtocol, store: ParamStore, changed: Recorder) -> None:
    n = len(store)
    out = parsed(proto.handle(wire(GCS.param_set_encode(SYSID, 1, b"NEW_PARAM", 1.0, 9)), PEER, 0.0))
    assert [m.get_type() for _, m in out] == ["STATUSTEXT"]
    assert len(store) == n and "NEW_PARAM" not in store and changed.changed == []


def test_set_sixteen_character_name_and_lower_case(proto: ParamProtocol, store: ParamStore) -> None:
    out = parsed(proto.handle(wire(GCS.param_set_encode(SYSID, 1, b"EXACTLY_16_CHARS", -0.5, 9)), PEER, 0.0))
    assert out[0][1].param_id == "EXACTLY_16_CHARS" and store.get("EXACTLY_16_CHARS") == -0.5
    proto.handle(wire(GCS.param_set_encode(SYSID, 1, b"mis_takeoff_alt", 4.0, 9)), PEER, 0.0)
    assert store.get("MIS_TAKEOFF_ALT") == 4.0


def test_set_with_a_bytewise_integer_type(proto: ParamProtocol, store: ParamStore) -> None:
    as_float = struct.unpack("<f", struct.pack("<i", 42))[0]
    proto.handle(wire(GCS.param_set_encode(SYSID, 1, b"GAIN_07", as_float, 6)), PEER, 0.0)  # INT32
    assert store.get("GAIN_07") == 42.0


def test_messages_for_other_components_or_systems_are_ignored(proto: ParamProtocol) -> None:
    assert proto.handle(wire(GCS.param_request_read_encode(SYSID, 2, b"MIS_TAKEOFF_ALT", -1)), PEER, 0.0) == []
    assert proto.handle(wire(GCS.param_request_read_encode(SYSID + 1, 1, b"MIS_TAKEOFF_ALT", -1)), PEER, 0.0) == []
    assert proto.handle(wire(GCS.heartbeat_encode(6, 8, 0, 0, 4)), PEER, 0.0) == []
    assert len(proto.handle(wire(GCS.param_request_read_encode(0, 0, b"MIS_TAKEOFF_ALT", -1)), PEER, 0.0)) == 1


def test_param_id_decoding_handles_bytes_str_and_nuls() -> None:
    assert decode_param_id(b"MIS_TAKEOFF_ALT\x00") == "MIS_TAKEOFF_ALT"
    assert decode_param_id(bytearray(b"ABC\x00\x00\x00")) == "ABC"
    assert decode_param_id("EXACTLY_16_CHARS") == "EXACTLY_16_CHARS"
    assert decode_param_id("X\x00junk") == "X"


def test_param_value_decoding() -> None:
    assert decode_param_value(1.5, 9) == 1.5
    assert decode_param_value(struct.unpack("<f", struct.pack("<hxx", -3))[0], 4) == -3.0
    assert decode_param_value(struct.unpack("<f", struct.pack("<Bxxx", 200))[0], 1) == 200.0
    with pytest.raises(ValueError, match="param_type 8"):
        decode_param_value(0.0, 8)


# ---------------------------------------------------------------------------------------------- FTP


def ftp_request(opcode: int, seq: int = 7, session: int = 3, data: bytes = b"") -> Any:
    payload = struct.pack("<HBBBBBBI", seq, session, opcode, len(data), 0, 0, 0, 0) + data
    return wire(GCS.file_transfer_protocol_encode(0, SYSID, 1, list(payload.ljust(251, b"\x00"))))


def ftp_header(msg: Any) -> tuple[int, ...]:
    return struct.unpack_from("<HBBBBBBI", bytes(msg.payload))


def test_ftp_open_of_param_file_is_naked_file_not_found(proto: ParamProtocol) -> None:
    out = parsed(proto.handle(ftp_request(FTP_OP_OPEN_FILE_RO, data=b"@PARAM/param.pck"), PEER, 0.0))
    assert len(out) == 1
    peer, m = out[0]
    assert peer == PEER and m.get_type() == "FILE_TRANSFER_PROTOCOL"
    assert (m.target_network, m.target_system, m.target_component) == (0, 255, 190)
    seq, session, opcode, size, req_opcode, *_ = ftp_header(m)
    assert (seq, session, opcode, size, req_opcode) == (8, 3, FTP_OP_NAK, 1, FTP_OP_OPEN_FILE_RO)
    assert m.payload[12] == FTP_ERR_FILE_NOT_FOUND


def test_ftp_unknown_opcode_is_unknown_command_and_replies_get_no_answer(proto: ParamProtocol) -> None:
    _, m = parsed(proto.handle(ftp_request(77, seq=65535), PEER, 0.0))[0]
    assert ftp_header(m)[0] == 0 and ftp_header(m)[2] == FTP_OP_NAK and m.payload[12] == FTP_ERR_UNKNOWN_COMMAND
    assert proto.handle(ftp_request(FTP_OP_NAK), PEER, 0.0) == []
    assert proto.handle(ftp_request(128), PEER, 0.0) == []


def test_ftp_terminate_session_is_acked(proto: ParamProtocol) -> None:
    _, m = parsed(proto.handle(ftp_request(1), PEER, 0.0))[0]
    assert ftp_header(m)[2] == 128 and ftp_header(m)[4] == 1


def test_constructor_checks_its_settings(store: ParamStore, changed: Recorder) -> None:
    with pytest.raises(ValueError, match="params_per_s"):
        ParamProtocol(store, changed, params_per_s=0.0)
    with pytest.raises(ValueError, match="burst"):
        ParamProtocol(store, changed, burst=0)
