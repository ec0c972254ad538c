"""Persistent vehicle storage (autopilot.shell.storage): exact round trip, atomic writes, damaged files."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from autopilot.mission.items import MissionItem, MissionType, validate_item
from autopilot.shell.storage import VehicleStorage, atomic_write, format_list, parse_list

LAT_E7 = 473977418
LON_E7 = 85455939


def _mission(n: int = 5) -> list[MissionItem]:
    items = [MissionItem(seq=0, frame=6, command=22, current=1, param1=0.0, x=LAT_E7, y=LON_E7, z=10.0)]
    for i in range(1, n):
        items.append(MissionItem(seq=i, frame=6, command=16, param1=0.1 * i, param2=1.5, param4=math.nan,
                                 x=LAT_E7 + 1000 * i, y=LON_E7 - 7 * i, z=10.0 + 1.0 / 3.0))
    return items


def _same(a: list[MissionItem] | tuple[MissionItem, ...], b: list[MissionItem]) -> bool:
    return len(a) == len(b) and all(
        all(x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
            for x, y in zip(i.int_fields().values(), j.int_fields().values(), strict=True))
        for i, j in zip(a, b, strict=True))


def test_a_saved_mission_loads_back_field_for_field(tmp_path: Path) -> None:
    storage = VehicleStorage(tmp_path / "v1")
    items = _mission(100)
    path = storage.save(MissionType.MISSION, items)
    assert path == tmp_path / "v1" / "mission.json"
    result = storage.load(MissionType.MISSION, validate_item)
    assert result.error is None
    assert _same(result.items, items)


def test_no_file_is_an_empty_list_without_error(tmp_path: Path) -> None:
    result = VehicleStorage(tmp_path).load(MissionType.MISSION)
    assert result.items == () and result.error is None


def test_each_list_type_has_its_own_file(tmp_path: Path) -> None:
    storage = VehicleStorage(tmp_path)
    names = {storage.path(t).name for t in (MissionType.MISSION, MissionType.FENCE, MissionType.RALLY)}
    assert names == {"mission.json", "fence.json", "rally.json"}
    with pytest.raises(ValueError, match="mission_type"):
        storage.path(MissionType.ALL)


def test_storage_beside_a_params_file_is_prefixed_with_its_stem(tmp_path: Path) -> None:
    storage = VehicleStorage.beside_params(tmp_path / "vehicle2.params")
    assert storage.path(MissionType.MISSION) == tmp_path / "vehicle2.mission.json"


@pytest.mark.parametrize("cut", [1, 10, 0.5, 0.9, -2])
def test_a_truncated_file_is_an_error_naming_the_file_and_an_empty_list(tmp_path: Path, cut: float) -> None:
    storage = VehicleStorage(tmp_path)
    path = storage.save(MissionType.MISSION, _mission(10))
    text = path.read_text()
    n = int(len(text) * cut) if isinstance(cut, float) else cut
    path.write_text(text[:n])
    result = storage.load(MissionType.MISSION, validate_item)
    assert result.items == ()
    assert result.error is not None and str(path) in result.error


def test_a_changed_value_fails_the_checksum(tmp_path: Path) -> None:
    storage = VehicleStorage(tmp_path)
    path = storage.save(MissionType.MISSION, _mission(3))
    doc = json.loads(path.read_text())
    doc["items"][1]["z"] = 99.0
    path.write_text(json.dumps(doc))
    result = storage.load(MissionType.MISSION)
    assert result.items == () and result.reason is not None and "checksum" in result.reason


def test_an_item_the_vehicle_cannot_fly_is_an_error(tmp_path: Path) -> None:
    bad = [MissionItem(seq=0, frame=6, command=9999, x=LAT_E7, y=LON_E7, z=10.0)]
    (tmp_path / "mission.json").write_text(format_list(MissionType.MISSION, bad))
    result = VehicleStorage(tmp_path).load(MissionType.MISSION, validate_item)
    assert result.items == () and result.reason is not None and "UNSUPPORTED" in result.reason


@pytest.mark.parametrize("text, words", [
    ("", "JSON"), ("[]", "not a quadpilot"), ("\x00\x01garbage", "JSON"),
    ('{"format": "quadpilot-mission-list", "version": 7}', "version"),
])
def test_garbage_is_an_error_never_an_exception(text: str, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        parse_list(text, MissionType.MISSION)


def test_an_undecodable_file_is_an_error(tmp_path: Path) -> None:
    (tmp_path / "mission.json").write_bytes(b"\xff\xfe\x00garbage")
    result = VehicleStorage(tmp_path).load(MissionType.MISSION)
    assert result.items == () and result.error is not None


def test_atomic_write_leaves_no_temporary_file_and_replaces_the_old_one(tmp_path: Path) -> None:
    target = tmp_path / "f.json"
    atomic_write(target, "old")
    atomic_write(target, "new")
    assert target.read_text() == "new"
    assert os.listdir(tmp_path) == ["f.json"]
