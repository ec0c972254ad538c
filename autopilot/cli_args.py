"""Argument types for the command lines of ``python -m autopilot`` and ``python -m sitl`` (one place).

Each returns the parsed value or raises ``argparse.ArgumentTypeError`` naming the text and the allowed
range, which argparse prints after the option's name. Pure: no I/O.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def int_in(lo: int, hi: int) -> Callable[[str], int]:
    """An integer in [lo, hi]."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r} is out of range [{lo}, {hi}]")
        return v

    return parse


def number_in(text: str, lo: float, hi: float, lo_open: bool = False) -> float:
    """A finite number in [lo, hi] (or (lo, hi] with ``lo_open``)."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v) or v > hi or (v <= lo if lo_open else v < lo):
        raise argparse.ArgumentTypeError(f"{text!r} is out of range {'(' if lo_open else '['}{lo:g}, {hi:g}]")
    return v


def positive(text: str) -> float:
    """A finite number > 0."""
    return number_in(text, 0.0, 1e9, lo_open=True)
