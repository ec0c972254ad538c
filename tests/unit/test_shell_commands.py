"""COMMAND_LONG decoding into the command vocabulary, on a real flight core (no sockets needed)."""

from __future__ import annotations

import math
from typing import Any, cast

import pytest

from autopilot.flight.core import AutopilotCore
from autopilot.flight.modes import CommandReason
from autopilot.flight.param_table import make_param_store
from autopilot.shell.commands import Command, CommandHandler

DO_CHANGE_SPEED = 178


def _handler(core: AutopilotCore) -> CommandHandler:
    # factory and snapshot are only used by replies this test does not provoke (refusals, mode decoding)
    return CommandHandler(core, cast(Any, None), cast(Any, None), lambda: True)


@pytest.mark.parametrize(("speed_type", "kind"), [(0.0, "horizontal"), (1.0, "horizontal"), (math.nan, "horizontal"),
                                                  (2.0, "climb"), (3.0, "descent")])
def test_do_change_speed_honours_the_speed_type(airframe: object, speed_type: float, kind: str) -> None:
    core = AutopilotCore(cast(Any, airframe), make_param_store())
    cmd = Command(DO_CHANGE_SPEED, (speed_type, 0.7, -1.0, 0.0, 0.0, 0.0, 0.0), None, 255, 190)
    reply = _handler(core).handle(cmd, "link", cast(Any, None), 0.0)
    assert reply.result.accepted and reply.result.text == f"{kind} speed 0.70 m/s"


def test_do_change_speed_minus_one_changes_nothing(airframe: object) -> None:
    core = AutopilotCore(cast(Any, airframe), make_param_store())
    cmd = Command(DO_CHANGE_SPEED, (1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0), None, 255, 190)
    reply = _handler(core).handle(cmd, "link", cast(Any, None), 0.0)
    assert reply.result.accepted and reply.result.reason is CommandReason.SPEED_UNCHANGED
