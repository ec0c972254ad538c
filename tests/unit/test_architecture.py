"""ARCHITECTURE.md's dependency rules, checked on the imports of every module (AST, not runtime)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("autopilot", "sitl", "groundstation")

# I/O shells: the only modules allowed to touch sockets, clocks, threads and processes.
SHELL_PREFIXES = {
    "autopilot": ("autopilot.shell", "autopilot.__main__"),
    "sitl": ("sitl.lockstep", "sitl.__main__", "sitl.launch", "sitl.experiments.sweep.driver"),
    "groundstation": ("groundstation.client", "groundstation.transfer", "groundstation.launcher",
                      "groundstation.__main__", "groundstation.watch", "groundstation.demo"),
}
IMPURE_MODULES = ("socket", "time", "threading", "asyncio", "subprocess", "multiprocessing", "select",
                  "selectors", "signal", "serial", "pymavlink.mavutil", "concurrent", "dask", "distributed")


def module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: set[str] = set()
    pkg = module_name(path)
    if path.name != "__init__.py":
        pkg = pkg.rpartition(".")[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.add(mod)
            found.update(f"{mod}.{alias.name}" for alias in node.names)
    return found


def all_modules() -> list[tuple[str, Path]]:
    mods = []
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            mods.append((module_name(path), path))
    return mods


def _is(mod: str, prefix: str) -> bool:
    return mod == prefix or mod.startswith(prefix + ".")


def is_shell(mod: str) -> bool:
    top = mod.split(".")[0]
    return any(_is(mod, p) for p in SHELL_PREFIXES[top])


MODULES = all_modules()


def test_every_package_has_modules() -> None:
    tops = {m.split(".")[0] for m, _ in MODULES}
    assert tops == set(PACKAGES)


@pytest.mark.parametrize("mod,path", MODULES, ids=[m for m, _ in MODULES])
def test_dependency_rules(mod: str, path: Path) -> None:
    top = mod.split(".")[0]
    imported = imports_of(path)
    problems = []
    for imp in imported:
        itop = imp.split(".")[0]
        if top == "autopilot" and itop in ("sitl", "groundstation"):
            problems.append(f"the flight stack imports {imp}")
        if top == "groundstation" and itop in ("autopilot", "sitl"):
            problems.append(f"the ground station imports {imp}: it must be a black-box MAVLink client")
        if top == "sitl" and itop == "groundstation":
            problems.append(f"the plant imports {imp}")
        if top == "sitl" and itop == "autopilot" and is_shell(imp):
            problems.append(f"the plant imports the autopilot's I/O shell ({imp})")
        if not is_shell(mod) and any(_is(imp, bad) for bad in IMPURE_MODULES):
            problems.append(f"pure module imports {imp} (sockets, clocks, threads and processes live in the shell)")
        if top == "autopilot" and _is(imp, "pymavlink") and not (is_shell(mod) or mod == "autopilot.hil.codec"):
            problems.append(f"pymavlink ({imp}) outside the autopilot's MAVLink edge")
    assert not problems, f"{mod}: " + "; ".join(sorted(problems))


def test_packages_document_their_rules() -> None:
    for pkg in PACKAGES:
        doc = ast.get_docstring(ast.parse((ROOT / pkg / "__init__.py").read_text()))
        assert doc and "import" in doc, f"{pkg}/__init__.py must say what lives there and what it may import"


LOCKSTEP_PROTOCOL = "autopilot.hil.lockstep"
LOCKSTEP_USERS = ("sitl.lockstep", "sitl.runner", "autopilot.shell.sim_link")
HIL_ENCODERS = ("encode", "encode_hil_sensor", "encode_hil_sensor_values", "encode_hil_state_quaternion",
                "encode_hil_state_quaternion_values", "encode_hil_gps", "encode_hil_actuator_controls")


def test_one_lockstep_protocol() -> None:
    """The UDP server, the in-process runner and the sim link share one protocol object (issue 8): they import it,
    and only it encodes lockstep frames and replies, so in-process equals UDP because there is one implementation."""
    mods = dict(MODULES)
    for user in LOCKSTEP_USERS:
        imported = imports_of(mods[user])
        assert any(_is(imp, LOCKSTEP_PROTOCOL) for imp in imported), f"{user} must use {LOCKSTEP_PROTOCOL}"
    encoders = {f"autopilot.hil.codec.{name}" for name in HIL_ENCODERS}
    for mod, path in MODULES:
        if mod in (LOCKSTEP_PROTOCOL, "autopilot.hil.codec"):
            continue
        used = sorted(imports_of(path) & encoders)
        assert not used, f"{mod} encodes lockstep messages itself ({', '.join(used)}): use {LOCKSTEP_PROTOCOL}"


# The layers of the flight stack (issue 8): each autopilot package may import only the packages listed (and
# itself); ``model`` is the bottom, ``shell`` the top.
AUTOPILOT_LAYERS: dict[str, frozenset[str]] = {
    "model": frozenset(),
    "hil": frozenset({"model"}),
    "estimation": frozenset({"model", "hil"}),
    "control": frozenset({"model", "hil", "estimation"}),
    "guidance": frozenset({"model", "hil", "estimation", "control"}),
    "mission": frozenset({"model", "hil", "estimation", "control", "guidance"}),
    "flight": frozenset({"model", "hil", "estimation", "control", "guidance", "mission"}),
}
AUTOPILOT_PACKAGES = ("model", "hil", "estimation", "control", "guidance", "mission", "flight", "shell")


@pytest.mark.parametrize("mod,path", [(m, p) for m, p in MODULES if m.split(".")[:2][-1] in AUTOPILOT_LAYERS
                                      and m.startswith("autopilot.")],
                         ids=[m for m, _ in MODULES if m.split(".")[:2][-1] in AUTOPILOT_LAYERS
                              and m.startswith("autopilot.")])
def test_autopilot_layers(mod: str, path: Path) -> None:
    own = mod.split(".")[1]
    allowed = AUTOPILOT_LAYERS[own] | {own}
    bad = sorted(imp for imp in imports_of(path) if imp.startswith("autopilot.")
                 and imp.split(".")[1] in AUTOPILOT_PACKAGES and imp.split(".")[1] not in allowed)
    assert not bad, f"{mod} ({own}) may import only {sorted(allowed)}; imports {bad}"


@pytest.mark.parametrize("pkg", AUTOPILOT_PACKAGES)
def test_autopilot_packages_document_what_lives_there(pkg: str) -> None:
    doc = ast.get_docstring(ast.parse((ROOT / "autopilot" / pkg / "__init__.py").read_text()))
    assert doc and "import" in doc, f"autopilot/{pkg}/__init__.py must say what lives there and what it may import"
