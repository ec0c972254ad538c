"""Parameters over MAVLink and their persistence to ``--params FILE`` (atomic rewrite on every PARAM_SET)."""

from __future__ import annotations

from pathlib import Path

from pymavlink.dialects.v20 import common as m2
from stack import GcsClient, Stack


def read_param(c: GcsClient, name: str) -> float | None:
    c.mav.param_request_read_send(c.target_system, 1, name.encode(), -1)
    msg = c.recv("PARAM_VALUE", 5.0, cond=lambda m: m.param_id == name)
    return None if msg is None else float(msg.param_value)


def test_param_list_set_persist_and_reload(tmp_path: Path) -> None:
    params = tmp_path / "vehicle.params"
    with Stack(tmp_path / "first", speed="5", autopilot_args=["--params", str(params)]) as st, st.client() as c:
        c.mav.param_request_list_send(c.target_system, 1)
        first = c.recv("PARAM_VALUE", 5.0)
        assert first is not None and first.param_type == m2.MAV_PARAM_TYPE_REAL32
        count = first.param_count
        indices = {first.param_index}
        for msg in c.messages(10.0, "PARAM_VALUE"):
            indices.add(msg.param_index)
            if len(indices) == count:
                break
        assert indices == set(range(count))
        old = read_param(c, "MPC_XY_VEL_MAX")
        assert old is not None
        new = 3.25 if old != 3.25 else 2.75
        c.mav.param_set_send(c.target_system, 1, b"MPC_XY_VEL_MAX", new, m2.MAV_PARAM_TYPE_REAL32)
        echo = c.recv("PARAM_VALUE", 5.0, cond=lambda m: m.param_id == "MPC_XY_VEL_MAX")
        assert echo is not None and echo.param_value == new
        c.mav.param_set_send(c.target_system, 1, b"NO_SUCH_PARAM", 1.0, m2.MAV_PARAM_TYPE_REAL32)
        assert c.recv("STATUSTEXT", 5.0, cond=lambda m: "NO_SUCH_PARAM" in m.text) is not None
        assert params.exists()
        text = params.read_text()
        assert "MPC_XY_VEL_MAX" in text and "NO_SUCH_PARAM" not in text
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []
    with Stack(tmp_path / "second", speed="5", autopilot_args=["--params", str(params)]) as st, st.client() as c:
        assert read_param(c, "MPC_XY_VEL_MAX") == new
        assert "values loaded from" in st.log_text()
