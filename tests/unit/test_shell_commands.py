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


# ---- the PX4 personality's decoding (issue 11: what QGroundControl's PX4 plugin sends) --------------------------
NAN = math.nan
NAV_TAKEOFF, DO_REPOSITION, REQUEST_MESSAGE = 22, 192, 512
HOME_ALT_M = 488.0


def _px4_handler(core: AutopilotCore, personality: str = "px4") -> CommandHandler:
    from types import SimpleNamespace

    from autopilot.shell.personality import Personality
    from autopilot.shell.telemetry import MessageFactory

    snap = SimpleNamespace(status=SimpleNamespace(home=SimpleNamespace(alt_m=HOME_ALT_M), offboard_stream_live=False))
    return CommandHandler(core, MessageFactory(1, 1, Personality.from_name(personality)), lambda: cast(Any, snap),
                          lambda: True)


@pytest.mark.parametrize(("personality", "p7", "alt_rel_m"), [("px4", HOME_ALT_M + 6.0, 6.0), ("generic", 6.0, 6.0),
                                                              ("px4", NAN, None)])
def test_nav_takeoff_long_p7_is_amsl_on_px4(airframe: object, personality: str, p7: float,
                                            alt_rel_m: float | None) -> None:
    from autopilot.flight.commands import Takeoff

    h = _px4_handler(AutopilotCore(cast(Any, airframe), make_param_store()), personality)
    cmd = Command(NAV_TAKEOFF, (-1.0, 0.0, 0.0, NAN, NAN, NAN, p7), None, 255, 190)  # QGC guidedModeTakeoff
    decoded = h._decode(cmd)
    assert isinstance(decoded, Takeoff)
    assert decoded.alt_rel_m == (None if alt_rel_m is None else pytest.approx(alt_rel_m))


def test_reposition_without_position_is_a_pause_or_an_altitude_change(airframe: object) -> None:
    from autopilot.flight.commands import Hold, Reposition
    from autopilot.flight.modes import MavResult

    h = _px4_handler(AutopilotCore(cast(Any, airframe), make_param_store()))
    pause = Command(DO_REPOSITION, (-1.0, 1.0, 0.0, NAN, NAN, NAN, NAN), None, 255, 190)  # QGC pauseVehicle
    assert isinstance(h._decode(pause), Hold)
    pause_int = Command(DO_REPOSITION, (-1.0, 1.0, 0.0, NAN, 2**31 - 1, 2**31 - 1, NAN), 0, 255, 190)
    assert isinstance(h._decode(pause_int), Hold)
    climb = h._decode(Command(DO_REPOSITION, (-1.0, 1.0, 0.0, NAN, NAN, NAN, HOME_ALT_M + 9.0), None, 255, 190))
    assert isinstance(climb, Reposition) and math.isnan(climb.lat_deg) and climb.alt_amsl_m == HOME_ALT_M + 9.0
    heading = h._decode(Command(DO_REPOSITION, (-1.0, 1.0, 0.0, 1.2, NAN, NAN, NAN), None, 255, 190))
    assert not isinstance(heading, (Hold, Reposition)) and heading.result is MavResult.UNSUPPORTED
    goto = h._decode(Command(DO_REPOSITION, (-1.0, 1.0, 0.0, NAN, 473977420, 85455940, 494.0), 0, 255, 190))
    assert isinstance(goto, Reposition) and goto.lat_deg == pytest.approx(47.397742)


def test_request_message_unknown_is_unsupported_and_available_modes_by_index(airframe: object) -> None:
    from autopilot.flight.modes import MavResult

    h = _px4_handler(AutopilotCore(cast(Any, airframe), make_param_store()))
    unknown = h.handle(Command(REQUEST_MESSAGE, (12345.0, 0, 0, 0, 0, 0, 0), None, 255, 190), "l", cast(Any, None), 0.0)
    assert unknown.result.result is MavResult.UNSUPPORTED and not unknown.to_sender
    metadata = h.handle(Command(REQUEST_MESSAGE, (397.0, 0, 0, 0, 0, 0, 0), None, 255, 190), "l", cast(Any, None), 0.0)
    assert metadata.result.result is MavResult.UNSUPPORTED  # COMPONENT_METADATA: QGC then skips it
    third = h.handle(Command(REQUEST_MESSAGE, (435.0, 3.0, 0, 0, 0, 0, 0), None, 255, 190), "l", cast(Any, None), 0.0)
    assert third.result.accepted and [m.mode_index for m in third.to_sender] == [3]
    beyond = h.handle(Command(REQUEST_MESSAGE, (435.0, 99.0, 0, 0, 0, 0, 0), None, 255, 190), "l", cast(Any, None), 0.0)
    assert beyond.result.result is MavResult.DENIED
