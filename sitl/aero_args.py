"""The ``--aero LIST`` / ``--no-aero`` options of ``python -m sitl`` (serve, demo, paper): which rotor aero
effects (:data:`autopilot.model.vehicle.AERO_EFFECTS`) the plant simulates; without either, the airframe
file's ``[aero_effects.*] enabled`` keys decide. Parsed into ``args.aero_effects``: None or a tuple of names.
"""

from __future__ import annotations

import argparse

from autopilot.model.vehicle import AERO_EFFECTS


def aero_list(text: str) -> tuple[str, ...]:
    """``all``, ``none`` or a comma-separated list of effect names -> the names, in AERO_EFFECTS order."""
    if text == "all":
        return AERO_EFFECTS
    if text == "none":
        return ()
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in AERO_EFFECTS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"expected 'all', 'none' or a comma-separated list of "
                                         f"{', '.join(AERO_EFFECTS)}, got {text!r}")
    return tuple(n for n in AERO_EFFECTS if n in names)


def add_aero_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--aero", dest="aero_effects", type=aero_list, default=None, metavar="LIST",
                       help=f"rotor aero effects to simulate: 'all', 'none' or a list of {','.join(AERO_EFFECTS)} "
                            "(default: the airframe file's [aero_effects.*] enabled keys)")
    group.add_argument("--no-aero", dest="aero_effects", action="store_const", const=(),
                       help="no rotor aero effects (the same as --aero none)")
