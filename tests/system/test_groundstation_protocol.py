"""The ground station's side of the MAVLink protocols, against a scripted vehicle on real loopback UDP.

The scripted vehicle (a pymavlink peer in a thread) answers like a MAVLink autopilot and can lose, refuse or
delay on purpose, so these tests pin the client's retries, timeouts and exit codes without the real stack:
mission upload with a lost request and a refused item, download, clear, commands with resends (confirmation
incremented) and MAV_RESULT names, parameters, and bad files refused with nothing sent (a plain UDP listener
records every datagram the CLI sends).
"""

from __future__ import annotations

import math
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink2

from groundstation.client import ProtocolTimeoutError, RefusedError, VehicleClient
from groundstation.missionfile import MissionItem, parse_wpl, same_items

pytestmark = pytest.mark.system
ROOT = Path(__file__).resolve().parents[2]
M = mavlink2


class ScriptedVehicle:
    """A minimal MAVLink vehicle (sysid 1, compid 1) on 127.0.0.1:<port>; it answers the peer that spoke last."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.01)
        self.port = self.sock.getsockname()[1]
        self.mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
        self.parser = M.MAVLink(None)
        self.peer: tuple[str, int] | None = None
        self.received: list[Any] = []
        self.command_results: dict[int, int] = {}
        self.ignore_commands: dict[int, int] = {}  # command -> number of sends to ignore
        self.drop_requests: set[int] = set()  # upload seqs whose first request is "lost"
        self.refuse_item: tuple[int, int] | None = None  # (seq, MAV_MISSION_RESULT)
        self.silent_mission = False
        self.mission: list[Any] = []
        self.staged: list[Any] = []
        self.upload_count: int | None = None
        self.params: dict[str, float] = {"NOM_MASS": 0.18, "MPC_XY_VEL_MAX": 3.0}
        self.param_limits: dict[str, float] = {"MPC_XY_VEL_MAX": 5.0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._last_hb = 0.0

    @property
    def url(self) -> str:
        return f"udpout:127.0.0.1:{self.port}"

    def __enter__(self) -> ScriptedVehicle:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.sock.close()

    def send(self, msg: Any) -> None:
        if self.peer is not None:
            self.sock.sendto(msg.pack(self.mav), self.peer)

    def _run(self) -> None:
        while not self._stop.is_set():
            now = time.monotonic()
            if self.peer is not None and now - self._last_hb > 0.2:
                self._last_hb = now
                self.send(self.mav.heartbeat_encode(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_GENERIC, 1,
                                                    4 << 16 | 1 << 24, M.MAV_STATE_STANDBY))
                self.send(self.mav.extended_sys_state_encode(0, 1))
                self.send(self.mav.global_position_int_encode(int(now * 1000) % 2**32, 473977420, 85455940,
                                                              488000, 0, 0, 0, 0, 65535))
            try:
                data, addr = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            except OSError:
                return
            self.peer = addr
            for msg in self.parser.parse_buffer(data) or []:
                self.received.append(msg)
                self._handle(msg)

    def _handle(self, m: Any) -> None:
        kind = m.get_type()
        sender = (m.get_srcSystem(), m.get_srcComponent())
        if kind == "COMMAND_LONG":
            left = self.ignore_commands.get(m.command, 0)
            if left > 0:
                self.ignore_commands[m.command] = left - 1
                return
            self.send(self.mav.command_ack_encode(m.command, self.command_results.get(m.command, 0), 0, 0, *sender))
        elif kind == "COMMAND_INT":
            self.send(self.mav.command_ack_encode(m.command, self.command_results.get(m.command, 0), 0, 0, *sender))
        elif kind == "MISSION_COUNT":
            if self.silent_mission:
                return
            self.upload_count = m.count
            self.staged = []
            if m.count == 0:
                self.mission = []
                self.send(self.mav.mission_ack_encode(*sender, M.MAV_MISSION_ACCEPTED, 0))
            else:
                self._request(0, sender)
        elif kind == "MISSION_ITEM_INT":
            if self.upload_count is None:
                return
            if m.seq != len(self.staged):  # duplicate or out of order: dropped, the expected seq re-requested
                self._request(len(self.staged), sender)
                return
            if self.refuse_item is not None and m.seq == self.refuse_item[0]:
                self.upload_count = None
                self.send(self.mav.mission_ack_encode(*sender, self.refuse_item[1], 0))
                return
            self.staged.append(m)
            if len(self.staged) == self.upload_count:
                self.mission = self.staged
                self.upload_count = None
                self.send(self.mav.mission_ack_encode(*sender, M.MAV_MISSION_ACCEPTED, 0))
            else:
                self._request(len(self.staged), sender)
        elif kind == "MISSION_REQUEST_LIST":
            self.send(self.mav.mission_count_encode(*sender, len(self.mission), 0))
        elif kind == "MISSION_REQUEST_INT":
            if m.seq >= len(self.mission):
                self.send(self.mav.mission_ack_encode(*sender, M.MAV_MISSION_INVALID_SEQUENCE, 0))
                return
            i = self.mission[m.seq]
            self.send(self.mav.mission_item_int_encode(*sender, i.seq, i.frame, i.command, i.current, i.autocontinue,
                                                       i.param1, i.param2, i.param3, i.param4, i.x, i.y, i.z, 0))
        elif kind == "MISSION_CLEAR_ALL":
            self.mission = []
            self.send(self.mav.mission_ack_encode(*sender, M.MAV_MISSION_ACCEPTED, 0))
        elif kind == "PARAM_REQUEST_READ":
            name = m.param_id
            if m.param_index >= 0:
                name = sorted(self.params)[m.param_index]
            if name in self.params:
                self._param_value(name)
        elif kind == "PARAM_REQUEST_LIST":
            for name in sorted(self.params):
                self._param_value(name)
        elif kind == "PARAM_SET":
            name = m.param_id
            if name in self.params:
                if m.param_value <= self.param_limits.get(name, math.inf):
                    self.params[name] = m.param_value
                self._param_value(name)

    def _request(self, seq: int, sender: tuple[int, int]) -> None:
        if seq in self.drop_requests:
            self.drop_requests.discard(seq)
            return
        self.send(self.mav.mission_request_int_encode(*sender, seq, 0))

    def _param_value(self, name: str) -> None:
        names = sorted(self.params)
        self.send(self.mav.param_value_encode(name.encode(), self.params[name], 9, len(names), names.index(name)))

    def sent_of(self, kind: str) -> list[Any]:
        return [m for m in list(self.received) if m.get_type() == kind]


@pytest.fixture
def vehicle() -> Iterator[ScriptedVehicle]:
    with ScriptedVehicle() as v:
        yield v


def cli(*argv: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "groundstation", *argv], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


SQUARE = parse_wpl((ROOT / "examples/missions/square.waypoints").read_text())


def test_upload_survives_a_lost_request_and_downloads_identical(vehicle: ScriptedVehicle) -> None:
    # GIVEN a vehicle that "loses" its request for item 2 (the client must resend item 1 after 1.5 s)
    vehicle.drop_requests = {2}
    with VehicleClient(vehicle.url) as client:
        client.connect(5.0)
        client.upload_mission(SQUARE.items)
        # THEN every item arrived once in order, and a download returns the same mission
        assert [m.seq for m in vehicle.mission] == list(range(len(SQUARE.items)))
        assert same_items(client.download_mission(), SQUARE.items) == []
    assert [m.seq for m in vehicle.sent_of("MISSION_ITEM_INT")].count(1) == 2


def test_upload_refused_item_reports_the_mission_result(vehicle: ScriptedVehicle) -> None:
    vehicle.refuse_item = (3, M.MAV_MISSION_UNSUPPORTED)
    with VehicleClient(vehicle.url) as client:
        client.connect(5.0)
        with pytest.raises(RefusedError, match="MAV_MISSION_UNSUPPORTED") as info:
            client.upload_mission(SQUARE.items)
    assert info.value.seq == 3


def test_upload_to_a_silent_vehicle_gives_up_after_the_retries(vehicle: ScriptedVehicle) -> None:
    vehicle.silent_mission = True
    with VehicleClient(vehicle.url) as client:
        client.connect(5.0)
        with pytest.raises(ProtocolTimeoutError, match="no MISSION_COUNT answer after .*old mission"):
            client.upload_mission(SQUARE.items)
    assert len(vehicle.sent_of("MISSION_COUNT")) >= 6  # the first and at least 5 retries (backed off, within 8 s)
    deadline = time.monotonic() + 5.0
    while not vehicle.sent_of("MISSION_ACK") and time.monotonic() < deadline:
        time.sleep(0.01)  # the cancel is the client's last datagram: let the vehicle's thread read it
    assert vehicle.sent_of("MISSION_ACK")[-1].type == M.MAV_MISSION_OPERATION_CANCELLED


def test_command_is_resent_with_confirmation_incremented(vehicle: ScriptedVehicle) -> None:
    vehicle.ignore_commands = {400: 2}
    with VehicleClient(vehicle.url) as client:
        client.connect(5.0)
        assert client.arm().accepted
    sends = [m for m in vehicle.sent_of("COMMAND_LONG") if m.command == 400]
    assert [m.confirmation for m in sends] == [0, 1, 2]
    assert sends[0].param1 == 1.0 and math.isnan(sends[0].param2)  # unused params are NaN for a GENERIC vehicle


def test_mode_and_goto_wire_format(vehicle: ScriptedVehicle) -> None:
    with VehicleClient(vehicle.url) as client:
        client.connect(5.0)
        client.set_mode("RTL")
        client.goto(47.3979, 8.5457, 5.0, relative=True)
    mode = [m for m in vehicle.sent_of("COMMAND_LONG") if m.command == 176][-1]
    assert (mode.param1, mode.param2, mode.param3) == (1.0, 4.0, 5.0)
    goto = vehicle.sent_of("COMMAND_INT")[-1]
    assert (goto.command, goto.frame, goto.x, goto.y, goto.z) == (192, 6, 473979000, 85457000, 5.0)


def test_params_get_set_refused_and_unknown(vehicle: ScriptedVehicle) -> None:
    with VehicleClient(vehicle.url) as client:
        client.connect(5.0)
        assert client.param_get("NOM_MASS").value == pytest.approx(0.18)
        assert client.param_set("NOM_MASS", 0.2).value == pytest.approx(0.2)
        with pytest.raises(RefusedError, match="kept 3"):
            client.param_set("MPC_XY_VEL_MAX", 9.0)
        assert [p.name for p in client.param_list()] == ["MPC_XY_VEL_MAX", "NOM_MASS"]


def test_cli_refused_command_exits_1_with_the_result_name(vehicle: ScriptedVehicle) -> None:
    vehicle.command_results[400] = M.MAV_RESULT_DENIED
    r = cli("--connect", vehicle.url, "arm")
    assert r.returncode == 1
    assert "MAV_RESULT_DENIED" in r.stderr


def test_cli_status_json(vehicle: ScriptedVehicle) -> None:
    import json

    r = cli("--connect", vehicle.url, "status", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["mode"] == "READY" and data["armed"] is False and data["landed_state"] == "ON_GROUND"
    assert data["position"]["lat_deg"] == pytest.approx(47.397742)


def test_cli_wait_times_out_with_exit_1(vehicle: ScriptedVehicle) -> None:
    r = cli("--connect", vehicle.url, "wait", "mission-complete", "--timeout", "1")
    assert r.returncode == 1 and "timed out after 1 s" in r.stderr


def test_cli_no_vehicle_exits_1() -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as quiet:
        quiet.bind(("127.0.0.1", 0))
        r = cli("--connect", f"udpout:127.0.0.1:{quiet.getsockname()[1]}", "--timeout", "0.5", "status")
    assert r.returncode == 1 and "no heartbeat" in r.stderr


BAD_FILES = {
    "wrong_header.waypoints": ("QGC WPL 100\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n", "line 1"),
    "missing_column.waypoints": ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n"
                                 "1\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t5\n", "line 3"),
    "latitude_123.waypoints": ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n"
                               "1\t0\t3\t16\t0\t0\t0\t0\t47.39\t8.54\t5\t1\n"
                               "2\t0\t3\t16\t0\t0\t0\t0\t123\t8.54\t5\t1\n", "line 4"),
    "unknown_command.waypoints": ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39\t8.54\t488\t1\n"
                                  "1\t0\t3\t31337\t0\t0\t0\t0\t47.39\t8.54\t5\t1\n", "line 3"),
    "complex.plan": ('{"fileType": "Plan", "mission": {"items": [{"type": "ComplexItem", "complexItemType": '
                     '"survey"}], "plannedHomePosition": [47.39, 8.54, 488]}}', "mission.items[0]"),
}


@pytest.mark.parametrize("name", sorted(BAD_FILES))
def test_bad_file_is_refused_and_nothing_is_sent(name: str, tmp_path: Path) -> None:
    text, where = BAD_FILES[name]
    path = tmp_path / name
    path.write_text(text)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as listener:
        listener.bind(("127.0.0.1", 0))
        listener.settimeout(0.3)
        r = cli("--connect", f"udpout:127.0.0.1:{listener.getsockname()[1]}", "mission", "upload", str(path))
        datagrams = []
        try:
            while True:
                datagrams.append(listener.recvfrom(65535)[0])
        except TimeoutError:
            pass
    assert r.returncode == 2, r.stderr
    assert where in r.stderr and "refused before sending anything" in r.stderr
    assert datagrams == [], "nothing may reach the vehicle"


def test_the_listener_does_see_a_good_upload_attempt(tmp_path: Path) -> None:
    # The control for the test above: the same listener receives the CLI's traffic for a good file.
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as listener:
        listener.bind(("127.0.0.1", 0))
        listener.settimeout(2.0)
        r = cli("--connect", f"udpout:127.0.0.1:{listener.getsockname()[1]}", "--timeout", "0.5", "mission",
                "upload", str(ROOT / "examples/missions/square.waypoints"))
        first = listener.recvfrom(65535)[0]
    assert r.returncode == 1 and first[0] == 0xFD  # a MAVLink 2 frame (our heartbeat) was sent


def test_mission_item_records_keep_nan() -> None:
    item = MissionItem(command=16, frame=3, x=47.0, y=8.0, z=5.0, param4=math.nan)
    assert math.isnan(item.param4)
