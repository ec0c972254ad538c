"""Size limits (STYLE.md, issue 8): no class over 300 lines, no function over 60, in ``autopilot/`` and ``sitl/``.

Measured on the AST (first line of the ``def``/``class`` to its last, docstring and comments included). Every
exception is listed here with why; a new one needs a reason in review.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
MAX_CLASS_LINES = 300
MAX_FUNCTION_LINES = 60

EXCEPTIONS: dict[str, str] = {
    # permanent: the hand-unrolled RK4 stages of the rigid-body dynamics (code generated once, flat for speed)
    "sitl/physics/dynamics.py::_build": "hand-unrolled RK4 stages",
    "sitl/physics/dynamics.py::rk4_step": "hand-unrolled RK4 stages",
    # the closure factory of the aero path's derivative (flat, constants bound once, for speed); the
    # derivative inside it is under the limit
    "sitl/physics/aero.py::build_aero": "closure factory of the aero derivative",
}


def _oversized() -> list[tuple[str, str, int]]:
    found = []
    for pkg in ("autopilot", "sitl"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=rel)):
                if isinstance(node, ast.ClassDef):
                    limit, kind = MAX_CLASS_LINES, "class"
                elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    limit, kind = MAX_FUNCTION_LINES, "function"
                else:
                    continue
                assert node.end_lineno is not None
                lines = node.end_lineno - node.lineno + 1
                if lines > limit:
                    found.append((f"{rel}::{node.name}", kind, lines))
    return found


def test_no_class_over_300_and_no_function_over_60_lines() -> None:
    over = [f"{name}: {kind} of {lines} lines" for name, kind, lines in _oversized() if name not in EXCEPTIONS]
    assert not over, "too long (split it, or list it in EXCEPTIONS with a reason):\n" + "\n".join(over)


@pytest.mark.parametrize("name", sorted(EXCEPTIONS))
def test_every_exception_is_still_needed(name: str) -> None:
    assert name in {n for n, _, _ in _oversized()}, f"{name} is within the limits now: remove its exception"
