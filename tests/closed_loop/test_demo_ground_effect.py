"""``python -m sitl demo`` with and without ground effect: the landing is cushioned, the figure is written;
``python -m sitl effects``: the open-loop figure of the other effects."""

from __future__ import annotations

from pathlib import Path

import pytest

from autopilot.model.vehicle import Airframe
from sitl.__main__ import main
from sitl.demo_figure import _rate_at, write_ground_effect_figure
from sitl.physics.plant import PlantConfig
from sitl.scenario import DemoReport, run_demo


@pytest.fixture(scope="module")
def landings(airframe: Airframe) -> dict[bool, DemoReport]:
    return {on: run_demo(airframe, config=PlantConfig(aero_effects=("ground_effect",) if on else ()))
            for on in (True, False)}


def test_ground_effect_slows_the_last_centimetres_of_the_descent(airframe: Airframe,
                                                                 landings: dict[bool, DemoReport]) -> None:
    # GIVEN the scripted descent at 0.5 m/s, whose altitude law asks for m g plus PD terms only
    on, off = landings[True], landings[False]
    # THEN out of ground effect both descend alike (20 cm up: T/T_inf - 1 below 1 %) ...
    assert _rate_at(on, 0.2) == pytest.approx(_rate_at(off, 0.2), abs=0.01)
    # ... and in the last 5 mm the ground effect (T/T_inf = 1.10 at the hubs there) has slowed the descent
    assert -_rate_at(off, 0.005) == pytest.approx(0.5, abs=0.005)
    assert 0.40 < -_rate_at(on, 0.005) < -_rate_at(off, 0.005) - 0.02
    # and both end landed, disarmed; the first contact is the reported touchdown: softer in ground effect
    assert on.phases[-1].landed and off.phases[-1].landed
    assert off.touchdown_speed_m_s == pytest.approx(0.5, abs=0.01)
    assert 0.40 < on.touchdown_speed_m_s < off.touchdown_speed_m_s - 0.02
    aero = airframe.rotor_aero
    assert 1.0 / (1.0 - (aero.rotor_radius_m / (4 * (aero.rotor_height_landed_m + 0.005))) ** 2) > 1.07


def test_the_landing_figure_is_written(airframe: Airframe, landings: dict[bool, DemoReport], tmp_path: Path) -> None:
    path = write_ground_effect_figure([(True, landings[True]), (False, landings[False])], airframe, (),
                                      tmp_path / "fig" / "landing.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000


def test_demo_cli_rejects_a_bad_aero_option(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["demo", "--aero", "lift"])
    assert exc.value.code == 2
    assert "--aero" in capsys.readouterr().err


def test_effects_command_writes_its_figure(tmp_path: Path) -> None:
    path = tmp_path / "effects.png"
    assert main(["effects", "--figure", str(path)]) == 0
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000
