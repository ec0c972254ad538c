"""Scripted commands at simulated times: parsing, when they are due, how they are applied before a step."""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import pytest

from autopilot.flight.commands import Arm, Command, CommandSource, SetMode, SetParam, Takeoff
from autopilot.flight.core import AutopilotCore
from autopilot.flight.modes import CommandReason, CommandResult, FlightMode
from autopilot.flight.param_table import make_param_store
from autopilot.flight.script import ScriptedStart, ScriptError, apply, load_script, parse_script
from autopilot.hil.records import FIELDS_RESET, HilSensor, HilStateQuaternion, SimFrame
from autopilot.mission.items import MavCmd, MavFrame, MissionItem

SCRIPT = """
[[command]]
at_s = 0.5
action = "arm"
retry_s = 1.0

[[command]]
at_s = 1.0
action = "takeoff"
alt_m = 3

[[command]]
at_s = 1.0
action = "mode"
name = "mission"

[[command]]
at_s = 2.0
action = "param"
name = "MPC_XY_CRUISE"
value = 3.5
"""


class FakeCore:
    """Records the calls a script makes; arming is refused ``refuse_arms`` times first."""

    def __init__(self, refuse_arms: int = 0) -> None:
        self.calls: list[tuple[Any, ...]] = []
        self.refuse_arms = refuse_arms
        self.params = make_param_store()

    def apply(self, cmd: Command, t_s: float | None = None) -> CommandResult:
        assert cmd.source is CommandSource.SCRIPT
        if isinstance(cmd, Arm):
            self.calls.append(("arm",))
            if self.refuse_arms > 0:
                self.refuse_arms -= 1
                return CommandResult.rejected(CommandReason.NO_GPS, "no GPS")
        elif isinstance(cmd, Takeoff):
            self.calls.append(("takeoff", cmd.alt_rel_m))
        elif isinstance(cmd, SetMode):
            self.calls.append(("mode", cmd.mode))
        elif isinstance(cmd, SetParam):
            self.params.set(cmd.name, cmd.value)
        else:
            self.calls.append((type(cmd).__name__,))
        return CommandResult.ok()

    def set_mission(self, items: list[MissionItem]) -> None:
        self.calls.append(("mission", len(items)))


def frame(t_s: float, reset: bool = False) -> SimFrame:
    t = int(round(t_s * 1e6))
    sensor = HilSensor(t, 0, 0, -9.8, 0, 0, 0, 0.2, 0, 0.4, 1013.0, 0, 0, 20, FIELDS_RESET if reset else 0)
    state = HilStateQuaternion(t, (1.0, 0.0, 0.0, 0.0), 0, 0, 0, 473977420, 85455940, 488000, 0, 0, 0, 0, 0, 0, 0,
                               1000)
    return SimFrame(sensor, state)


def test_parse_and_due_in_file_order() -> None:
    script = parse_script(SCRIPT, "s.toml")
    assert len(script) == 4
    assert [c.action for c in script.due(0.4)] == []
    assert [c.action for c in script.due(1.0)] == ["arm", "takeoff", "mode"]
    assert script.commands[1].arg("alt_m") == 3.0
    assert script.commands[2].arg("name") == "mission"
    script.done(script.commands[0])
    assert [c.action for c in script.due(5.0)] == ["takeoff", "mode", "param"]


@pytest.mark.parametrize(("text", "match"), [
    ("[[command]]\naction = 'arm'\n", "missing key 'at_s'"),
    ("[[command]]\nat_s = 1\naction = 'fly'\n", "'action' must be one of"),
    ("[[command]]\nat_s = -1\naction = 'arm'\n", "'at_s' must be >= 0"),
    ("[[command]]\nat_s = 1\naction = 'mode'\n", "needs key 'name'"),
    ("[[command]]\nat_s = 1\naction = 'mode'\nname = 'posctl'\n", "unknown flight mode"),
    ("[[command]]\nat_s = 1\naction = 'arm'\nalt_m = 3\n", "unknown key 'alt_m'"),
    ("[[command]]\nat_s = 1\naction = 'takeoff'\nalt_m = 'high'\n", "'alt_m' must be a finite number"),
    ("[[command]]\nat_s = 1\naction = 'set_current'\nseq = 1.5\n", "'seq' must be an integer"),
    ("[[command]]\nat_s = 1\naction = 'disarm'\nforce = 1\n", "'force' must be true or false"),
    ("speed = 3\n", "unknown top-level key"),
    ("[[command]\n", "not valid TOML"),
])
def test_invalid_scripts_name_command_and_key(text: str, match: str) -> None:
    with pytest.raises(ScriptError, match=match):
        parse_script(text, "bad.toml")


def test_load_script(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text(SCRIPT, encoding="utf-8")
    assert len(load_script(p)) == 4
    with pytest.raises(ScriptError, match="cannot read"):
        load_script(tmp_path / "none.toml")


def test_scripted_start_applies_before_the_step_of_the_first_frame_at_or_after_at_s() -> None:
    fake = FakeCore(refuse_arms=2)
    mission = [MissionItem(seq=0, frame=MavFrame.MISSION, command=MavCmd.NAV_DELAY, param1=1.0)]
    hook = ScriptedStart(cast(AutopilotCore, fake), mission, parse_script(SCRIPT))
    hook(frame(0.0))
    assert fake.calls == [("mission", 1)]  # the mission first, on the first frame
    hook(frame(0.498))
    assert fake.calls == [("mission", 1)]
    hook(frame(0.5))
    hook(frame(0.502))
    hook(frame(0.504))  # refused twice (no GPS yet), retried each frame, accepted the third time
    assert fake.calls == [("mission", 1), ("arm",), ("arm",), ("arm",)]
    hook(frame(0.506))
    assert fake.calls[-1] == ("arm",) and len(fake.calls) == 4
    hook(frame(1.0))
    assert fake.calls[4:] == [("takeoff", 3.0), ("mode", FlightMode.MISSION)]
    hook(frame(2.0))
    assert fake.params.get("MPC_XY_CRUISE") == 3.5
    assert [a.final for a in hook.log] == [False, True, True, True, True]
    assert hook.script.finished
    # a simulator reset starts the script again (the mission is not installed twice)
    hook(frame(0.0, reset=True))
    hook(frame(0.6))
    assert fake.calls[-1] == ("arm",) and fake.calls.count(("mission", 1)) == 1


def test_a_refused_command_without_retry_is_applied_once() -> None:
    fake = FakeCore(refuse_arms=5)
    hook = ScriptedStart(cast(AutopilotCore, fake), None, parse_script("[[command]]\nat_s = 0\naction = 'arm'\n"))
    hook(frame(0.0))
    hook(frame(0.002))
    assert fake.calls == [("arm",)]
    assert not hook.log[0].result.accepted and hook.log[0].final


def test_apply_every_action_on_a_real_core(airframe: object) -> None:
    core = AutopilotCore(cast(Any, airframe), make_param_store())
    text = "\n".join(f"[[command]]\nat_s = 0\naction = '{a}'\n{extra}" for a, extra in [
        ("arm", ""), ("disarm", "force = true"), ("takeoff", "alt_m = 2"), ("land", ""), ("rtl", ""), ("hold", ""),
        ("mission_start", "seq = 0"), ("mode", "name = 'hold'"), ("set_current", "seq = 3"), ("speed", "speed_m_s = 3"),
        ("reposition", "lat_deg = 47.4\nlon_deg = 8.5"), ("param", "name = 'NAV_ACC_RAD'\nvalue = 2"),
    ])
    script = parse_script(text)
    results = [apply(core, c) for c in script.commands]
    # no frame yet: the core refuses what needs a state, says why, and never raises
    assert all(isinstance(r, CommandResult) for r in results)
    assert not results[0].accepted and results[0].reason is CommandReason.NO_FRAME
    assert "no simulator data" in results[0].text
    assert results[9].accepted  # a speed change needs no state
    assert core.params.get("NAV_ACC_RAD") == 2.0
    bad = parse_script("[[command]]\nat_s = 0\naction = 'param'\nname = 'NOPE'\nvalue = 1\n")
    assert not apply(core, bad.commands[0]).accepted
