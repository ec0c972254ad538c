"""The [aero_effects] table of the airframe file and the --aero / --no-aero options (issue 14)."""

from __future__ import annotations

import argparse
import copy
import sys
from typing import Any

import pytest

from autopilot.model.vehicle import AERO_EFFECTS, DEFAULT_AIRFRAME_PATH, AirframeError, airframe_from_dict
from sitl.aero_args import add_aero_arguments, aero_list

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


@pytest.fixture(scope="module")
def doc() -> dict[str, Any]:
    return tomllib.loads(DEFAULT_AIRFRAME_PATH.read_text(encoding="utf-8"))


def test_the_paper_airframe_describes_every_effect_with_its_values(doc: dict[str, Any]) -> None:
    aero = airframe_from_dict(doc).rotor_aero
    assert aero.available
    assert aero.rotor_radius_m == pytest.approx(0.0318)
    assert aero.inflow_coefficient_n_s_per_rad_m > 0.0 and aero.translational_lift_coefficient_n_s2_per_m2 > 0.0
    assert aero.flapping_tilt_per_advance_ratio > 0.0 and aero.ground_effect_ratio_max > 1.0
    assert set(aero.enabled) <= set(AERO_EFFECTS)
    assert aero.with_effects(AERO_EFFECTS).enabled == AERO_EFFECTS
    assert aero.with_effects(("flapping", "ground_effect")).enabled == ("ground_effect", "flapping")
    with pytest.raises(ValueError, match="unknown aero effect"):
        aero.with_effects(("lift",))


def test_an_airframe_without_the_table_has_no_effects(doc: dict[str, Any]) -> None:
    bare = copy.deepcopy(doc)
    del bare["aero_effects"]
    aero = airframe_from_dict(bare).rotor_aero
    assert not aero.available and aero.enabled == ()
    assert aero.with_effects(()).enabled == ()
    with pytest.raises(ValueError, match="no \\[aero_effects\\] table"):
        aero.with_effects(("inflow",))


@pytest.mark.parametrize(("path", "value", "message"), [
    (("ground_effect", "enabled"), "yes", "'aero_effects.ground_effect.enabled' must be true or false"),
    (("inflow", "inflow_coefficient_n_s_per_rad_m"), -1.0, "'aero_effects.inflow.inflow_coefficient_n_s_per_rad_m'"),
    (("ground_effect", "ratio_max"), 1.0, "'aero_effects.ground_effect.ratio_max' = 1.0 is out of range"),
    (("rotor_radius_m",), 0.0, "'aero_effects.rotor_radius_m' = 0.0 is out of range"),
    (("flapping", "tilt_per_advance_ratio"), "0.3", "'aero_effects.flapping.tilt_per_advance_ratio' must be a number"),
    (("flapping",), None, "missing key 'aero_effects.flapping'"),
    (("inflow", "enabled"), None, "missing key 'aero_effects.inflow.enabled'"),
])
def test_a_bad_value_is_named_with_its_key(doc: dict[str, Any], path: tuple[str, ...], value: object,
                                           message: str) -> None:
    bad = copy.deepcopy(doc)
    table = bad["aero_effects"]
    for key in path[:-1]:
        table = table[key]
    if value is None:
        del table[path[-1]]
    else:
        table[path[-1]] = value
    with pytest.raises(AirframeError, match=message.replace("[", "\\[").replace("]", "\\]")):
        airframe_from_dict(bad, source="x.toml")


def test_the_flapping_share_of_the_rotor_drag_cannot_exceed_it(doc: dict[str, Any]) -> None:
    bad = copy.deepcopy(doc)
    bad["aero_effects"]["flapping"]["tilt_per_advance_ratio"] = 5.0  # k_f a / R = 2.2e-5 > k_d = 3e-6
    with pytest.raises(AirframeError, match="flapping tilt's share of the rotor drag"):
        airframe_from_dict(bad, source="x.toml")


def test_aero_option_values() -> None:
    assert aero_list("all") == AERO_EFFECTS
    assert aero_list("none") == ()
    assert aero_list("flapping,ground_effect") == ("ground_effect", "flapping")
    for bad in ("", "lift", "inflow,lift", ","):
        with pytest.raises(argparse.ArgumentTypeError, match="expected 'all', 'none'"):
            aero_list(bad)


def test_aero_options_parse_and_exclude_each_other() -> None:
    p = argparse.ArgumentParser()
    add_aero_arguments(p)
    assert p.parse_args([]).aero_effects is None
    assert p.parse_args(["--no-aero"]).aero_effects == ()
    assert p.parse_args(["--aero", "inflow"]).aero_effects == ("inflow",)
    with pytest.raises(SystemExit):
        p.parse_args(["--aero", "inflow", "--no-aero"])
