"""Parameter files (QGC .params and MAVProxy) and PARAM_VALUE encodings (REAL32, bytewise and C-cast integers)."""

from __future__ import annotations

import struct

import pytest

from groundstation.paramfile import (
    ParamFileError,
    ParamValue,
    decode_value,
    encode_value,
    format_param_file,
    format_value,
    parse_param_file,
    values_equal,
)


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def test_qgc_file_round_trip_keeps_values_and_types() -> None:
    params = [ParamValue("MPC_XY_VEL_MAX", f32(3.2)), ParamValue("NOM_MASS", f32(0.18)), ParamValue("SYS_ID", 7, 6)]
    text = format_param_file(params, sysid=1)
    assert text.startswith("# Onboard parameters for Vehicle 1")
    assert "1\t1\tNOM_MASS\t0.18\t9" in text
    back = {p.name: p for p in parse_param_file(text)}
    assert back["MPC_XY_VEL_MAX"].value == pytest.approx(3.2) and back["SYS_ID"].param_type == 6
    assert all(values_equal(back[p.name].value, p.value, p.param_type) for p in params)


def test_mavproxy_format_is_read() -> None:
    params = parse_param_file("# comment\nNOM_MASS 0.2\nMPC_Z_VEL_MAX,1.5\n\n")
    assert [(p.name, p.value) for p in params] == [("NOM_MASS", 0.2), ("MPC_Z_VEL_MAX", 1.5)]


@pytest.mark.parametrize("text,field", [
    ("NOM_MASS heavy\n", "value (column 2)"),
    ("NOM_MASS 1 2\n", "columns"),
    ("A_NAME_LONGER_THAN_16 1\n", "name (column 1)"),
    ("1\t1\tNOM_MASS\t0.2\tx\n", "type (column 5)"),
    ("1\t1\tNOM_MASS\t0.2\t42\n", "type (column 5)"),
    ("NOM_MASS nan\n", "value (column 2)"),
])
def test_bad_param_files_name_line_and_field(text: str, field: str) -> None:
    with pytest.raises(ParamFileError) as info:
        parse_param_file("# header\n" + text, source="p.params")
    assert info.value.location == "line 2" and info.value.field == field
    assert str(info.value).startswith("p.params: line 2")


def test_duplicate_names_are_refused() -> None:
    with pytest.raises(ParamFileError, match="already set on line 1"):
        parse_param_file("A 1\nA 2\n")


def test_real32_is_the_value() -> None:
    assert decode_value(1.5, 9, bytewise=True) == 1.5 and encode_value(1.5, 9, bytewise=True) == 1.5


def test_bytewise_integers_round_trip() -> None:
    raw = encode_value(123456, 6, bytewise=True)
    assert struct.pack("<f", raw) == struct.pack("<i", 123456)
    assert decode_value(raw, 6, bytewise=True) == 123456
    assert decode_value(encode_value(-3, 2, bytewise=True), 2, bytewise=True) == -3


def test_ardupilot_integers_are_c_cast() -> None:
    assert encode_value(42, 6, bytewise=False) == 42.0 and decode_value(42.0, 6, bytewise=False) == 42


def test_integer_types_refuse_what_they_cannot_hold() -> None:
    with pytest.raises(ValueError, match="not an integer"):
        encode_value(1.5, 6, bytewise=True)
    with pytest.raises(ValueError, match="does not fit a UINT8"):
        encode_value(300, 1, bytewise=True)


def test_values_compare_as_stored() -> None:
    assert values_equal(0.1, f32(0.1), 9) and not values_equal(0.1, 0.2, 9)
    assert format_value(f32(0.1)) == "0.1" and format_value(7, 6) == "7"
