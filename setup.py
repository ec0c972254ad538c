"""Build hook: compile the hot pure modules with mypyc when a C compiler is present (issue 12).

Everything else about the distribution is in pyproject.toml. The list of compiled modules is
``autopilot/native.py``'s ``COMPILED_MODULES`` (one place); the same source runs as pure Python when the
compiled build is absent, stale or switched off (``QUADPILOT_PURE=1`` at run time).

Build switch: ``QUADPILOT_COMPILE=0`` (or no C compiler) installs pure Python only.
"""

from __future__ import annotations

import ast
import os
import shutil
import sys
from pathlib import Path

from setuptools import setup

ROOT = Path(__file__).resolve().parent


def compiled_modules() -> list[str]:
    tree = ast.parse((ROOT / "autopilot" / "native.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.AnnAssign) and getattr(node.target, "id", "") == "COMPILED_MODULES":
            return list(ast.literal_eval(node.value))
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "COMPILED_MODULES" for t in node.targets):
            return list(ast.literal_eval(node.value))
    raise SystemExit("setup.py: autopilot/native.py has no COMPILED_MODULES")


def want_compiled() -> bool:
    if os.environ.get("QUADPILOT_COMPILE", "1").strip().lower() in ("0", "no", "false", "off"):
        return False
    cc = os.environ.get("CC", "cc").split()[0]
    if shutil.which(cc) is None and shutil.which("gcc") is None:
        print("setup.py: no C compiler found: installing pure Python only", file=sys.stderr)
        return False
    return True


ext_modules = []
if want_compiled():
    from mypyc.build import mypycify

    paths = [m.replace(".", "/") + ".py" for m in compiled_modules()]
    ext_modules = mypycify(paths, opt_level="3", group_name="autopilot.native_build", debug_level="0")

setup(ext_modules=ext_modules)
