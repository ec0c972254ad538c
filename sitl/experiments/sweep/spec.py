"""The sweep spec: a TOML file of what to fly, which axes to vary and what to record (pure; reads files only).

::

    [sweep]
    name = "paper_mc"          # a label (figures, table)
    duration_s = 20.0          # simulated time of each run (a mission run may end earlier: landed and done)
    samples = 50               # random samples per grid point (default 1); every grid point gets the same ones
    sample_seed = 2026         # seed of the random samples (numpy.random.default_rng)
    diverge_m = 50.0           # a run whose position error exceeds this is recorded as diverged (default 50 m)
    metrics = ["rms_pos_m", "max_pos_m"]   # default: all of METRICS

    [base]                     # fixed axis values for every run (defaults: AXES)
    trajectory = "helix"

    [grid]                     # the cartesian product of these lists
    controller = ["fl", "adaptive"]

    [random]                   # drawn per sample: {uniform = [lo, hi]}, {normal = [mean, std]},
    wind_speed_m_s = {uniform = [0.0, 3.0]}      # {integers = [lo, hi]} (hi included), {choice = [a, b, ...]}
    wind_from_deg = {uniform = [0.0, 360.0]}

    [params]                   # fixed parameter overrides (names and ranges from the parameter table)
    MPC_XY_CRUISE = 2.0

    [trajectories.square]      # named trajectories, chosen by the `trajectory` axis ("helix" is built in)
    kind = "mission"           # "helix" | "waypoints" | "mission"
    file = "../missions/square.waypoints"   # relative to the spec file

An axis appears in at most one of ``[base]``, ``[grid]`` and ``[random]``. Unless ``seed`` is an axis, the
plant's seed is the sample's index (0 .. samples-1), so ``samples = 50`` flies 50 seeds. Every error names the
key (``grid.controller[1]``) and the value; see :class:`SweepSpecError`.
"""

from __future__ import annotations

import hashlib
import math
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from autopilot.control import CONTROLLER_NAMES
from autopilot.flight.param_table import make_param_store
from autopilot.mission.plan_file import PlanFileError, parse_plan

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

Value = str | float | int


class SweepSpecError(ValueError):
    """A broken sweep spec: the message names the file, the key and the offending value."""


# ---- axes -----------------------------------------------------------------------------------------------

def _finite(v: float) -> str | None:
    return None if math.isfinite(v) else "must be finite"


def _ge0(v: float) -> str | None:
    return None if math.isfinite(v) and v >= 0.0 else "must be finite and >= 0"


def _gt0(v: float) -> str | None:
    return None if math.isfinite(v) and v > 0.0 else "must be finite and > 0"


def _in(names: Sequence[str]) -> Callable[[Any], str | None]:
    return lambda v: None if v in names else f"must be one of {', '.join(names)}"


ESTIMATOR_PARAM = "EST_SOURCE"
"""The parameter that picks the autopilot's state estimate (declared by the estimation stage when it has more
than the truth from the frame); its description lists ``N name`` pairs, e.g. "0 truth, 1 ekf"."""
NOMINAL_SETS = ("true", "paper")


@dataclass(frozen=True)
class Axis:
    """One swept quantity: its type, default, check (returns the problem or None) and meaning."""

    kind: type
    default: Value
    check: Callable[[Any], str | None]
    doc: str


AXES: dict[str, Axis] = {
    "controller": Axis(str, "fl", _in(CONTROLLER_NAMES), "the controller (autopilot.control)"),
    "estimator": Axis(str, "truth", lambda v: None, f"the state estimate: 'truth' (the frame's true state), "
                      f"or a name that parameter {ESTIMATOR_PARAM} lists"),
    "trajectory": Axis(str, "helix", lambda v: None, "a name of [trajectories] or the built-in 'helix'"),
    "wind_speed_m_s": Axis(float, 0.0, _ge0, "mean horizontal wind speed"),
    "wind_from_deg": Axis(float, 0.0, _finite, "direction the mean wind blows from, clockwise from north"),
    "turbulence_m_s": Axis(float, 0.0, _ge0, "Dryden turbulence intensity sigma_u = sigma_v (0: none)"),
    "gust_peak_m_s": Axis(float, 0.0, _finite, "peak of one 1-cosine gust along the mean wind's direction"),
    "gust_start_s": Axis(float, 5.0, _ge0, "start of the gust"),
    "gust_duration_s": Axis(float, 2.0, _gt0, "length of the gust"),
    "seed": Axis(int, 0, lambda v: None if v >= 0 else "must be >= 0", "the plant's seed (turbulence, noise)"),
    "nominal": Axis(str, "true", _in(NOMINAL_SETS), "the controllers' model: the airframe's true mass and inertia, "
                    "or the paper's erroneous set (VI.B)"),
    "mass_scale": Axis(float, 1.0, _gt0, "NOM_MASS = this times the nominal set's mass"),
    "inertia_scale": Axis(float, 1.0, _gt0, "NOM_IXX, NOM_IYY, NOM_IZZ = this times the nominal set's inertia"),
    "motor_tau_s": Axis(float, 0.03, _gt0, "the motors' first-order time constant (quad_x_paper's: 0.03 s)"),
    "noise_scale": Axis(float, 0.0, _ge0, "sensor noise: 0 off, 1 the airframe's, k times the airframe's sigmas"),
}
"""Every axis, in results.csv's column order."""

DISTRIBUTIONS = ("uniform", "normal", "integers", "choice")
METRICS: dict[str, str] = {
    "rms_pos_m": "RMS of |true position - setpoint| over the frames with a setpoint",
    "max_pos_m": "maximum of that norm",
    "z_ss_err_m": "|mean altitude error| over the last 5 s with a setpoint (the paper's steady z error)",
    "mission_complete": "1 when the mission finished (MISSION_STATE COMPLETE), 0 if not; empty for trajectories",
    "energy_j": "rotor shaft energy, sum over motors of k_m w^3 dt at the commanded rotor speeds",
    "time_saturated_s": "simulated time with any motor command at a limit (MOT_IDLE or 1) while flying a setpoint",
    "est_pos_err_rms_m": "RMS of |estimated - true position| (mission runs, where the core reports an estimate)",
}
"""Every metric, in results.csv's column order (definitions: :mod:`.metrics`)."""


# ---- the spec's records -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class TrajectoryDef:
    """A named trajectory. ``kind`` "helix" (the paper's, with overrides), "waypoints" (the paper's generator
    through ``points_ned_m``, stopping at each) or "mission" (a QGC WPL file flown by the whole flight core from
    the ground: arm, mission start; ``mission_text`` is the file's text, so a run needs no file)."""

    name: str
    kind: str
    radius_m: float = 1.0
    climb_m_s: float = 0.1
    rate_rad_s: float = 0.5
    ramp_s: float = 2.0
    center_ned_m: tuple[float, float, float] = (0.0, 0.0, -5.0)
    points_ned_m: tuple[tuple[float, float, float], ...] = ()
    max_speed_m_s: float = 1.0
    max_acc_m_s2: float = 1.0
    mission_file: str = ""
    mission_text: str = ""


@dataclass(frozen=True)
class Distribution:
    kind: str
    args: tuple[Value, ...]


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated spec. ``base``, ``grid`` and ``random`` keep the file's order."""

    source: str
    name: str
    duration_s: float
    diverge_m: float
    samples: int
    sample_seed: int
    base: tuple[tuple[str, Value], ...]
    grid: tuple[tuple[str, tuple[Value, ...]], ...]
    random: tuple[tuple[str, Distribution], ...]
    params: tuple[tuple[str, float], ...]
    trajectories: tuple[TrajectoryDef, ...]
    metrics: tuple[str, ...]
    estimator_values: tuple[tuple[str, float], ...]
    """Estimator name -> EST_SOURCE value (empty when the parameter table has no EST_SOURCE)."""

    @property
    def swept_axes(self) -> tuple[str, ...]:
        """The axes that vary (grid and random), in the file's order."""
        return tuple(n for n, _ in self.grid) + tuple(n for n, _ in self.random)

    def trajectory(self, name: str) -> TrajectoryDef:
        for t in self.trajectories:
            if t.name == name:
                return t
        raise KeyError(name)


# ---- parsing ----------------------------------------------------------------------------------------------

class _Ctx:
    """Error messages that name the file and key."""

    def __init__(self, source: str) -> None:
        self.source = source

    def error(self, key: str, problem: str) -> SweepSpecError:
        return SweepSpecError(f"{self.source}: {key}: {problem}")

    def table(self, doc: Mapping[str, Any], key: str) -> dict[str, Any]:
        v = doc.get(key, {})
        if not isinstance(v, dict):
            raise self.error(key, f"must be a table, got {v!r}")
        return v

    def number(self, key: str, v: Any) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(key, f"must be a number, got {v!r}")
        return float(v)

    def integer(self, key: str, v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(key, f"must be an integer, got {v!r}")
        return v


def estimator_values() -> dict[str, float]:
    """Estimator names -> EST_SOURCE values, from the parameter's description; {} without the parameter.

    Each ``N words`` segment of the description (segments split at commas) names value N by its last word and
    by all its words joined with ``_``, lower case: "0 ground truth, 1 EKF" gives truth and ground_truth -> 0,
    ekf -> 1."""
    store = make_param_store()
    if ESTIMATOR_PARAM not in store:
        return {}
    desc = store.spec(ESTIMATOR_PARAM).description
    out: dict[str, float] = {}
    for m in re.finditer(r"(\d+)\s*[:=]?\s+([A-Za-z][^,;()]*)", desc):
        words = m.group(2).lower().split()
        for name in (words[-1], "_".join(words)):
            out.setdefault(name, float(m.group(1)))
    return out


def check_axis_value(ctx: _Ctx, key: str, axis_name: str, v: Any, names: Mapping[str, Any]) -> Value:
    """``v`` as the axis's type, checked; ``names`` holds the trajectory and estimator names."""
    axis = AXES[axis_name]
    value: Value
    if axis.kind is str:
        if not isinstance(v, str):
            raise ctx.error(key, f"must be a string, got {v!r}")
        value = v
    elif axis.kind is int:
        value = ctx.integer(key, v)
    else:
        value = ctx.number(key, v)
    problem = axis.check(value)
    if axis_name == "trajectory" and value not in names["trajectories"]:
        problem = f"unknown trajectory {value!r}; define it in [trajectories] or use one of " \
                  f"{', '.join(names['trajectories'])}"
    if axis_name == "estimator" and value not in names["estimators"]:
        problem = (f"unknown estimator {value!r}; this autopilot offers {', '.join(names['estimators'])}"
                   + ("" if len(names["estimators"]) > 1 else f" (no parameter {ESTIMATOR_PARAM} in its table)"))
    if problem is not None:
        raise ctx.error(key, f"{problem}, got {value!r}")
    return value


def _axis_name(ctx: _Ctx, table: str, name: str, seen: dict[str, str]) -> str:
    if name not in AXES:
        raise ctx.error(f"{table}.{name}", f"unknown axis; axes: {', '.join(AXES)}")
    if name in seen:
        raise ctx.error(f"{table}.{name}", f"axis already given in [{seen[name]}]")
    seen[name] = table
    return name


def _distribution(ctx: _Ctx, key: str, axis: str, v: Any, names: Mapping[str, Any]) -> Distribution:
    if not isinstance(v, dict) or len(v) != 1:
        raise ctx.error(key, f"must be one of {{{' | '.join(f'{d} = [...]' for d in DISTRIBUTIONS)}}}, got {v!r}")
    ((kind, args),) = v.items()
    if kind not in DISTRIBUTIONS:
        raise ctx.error(f"{key}.{kind}", f"unknown distribution; choose one of {', '.join(DISTRIBUTIONS)}")
    if not isinstance(args, list) or not args:
        raise ctx.error(f"{key}.{kind}", f"must be a non-empty list, got {args!r}")
    if kind == "choice":
        return Distribution(kind, tuple(check_axis_value(ctx, f"{key}.choice[{i}]", axis, a, names)
                                        for i, a in enumerate(args)))
    if len(args) != 2:
        raise ctx.error(f"{key}.{kind}", f"must be [a, b], got {args!r}")
    if kind == "integers":
        if AXES[axis].kind is not int:
            raise ctx.error(f"{key}.{kind}", f"integers are for integer axes; {axis} is a {AXES[axis].kind.__name__}")
        lo: float
        hi: float
        lo, hi = (ctx.integer(f"{key}.{kind}[{i}]", a) for i, a in enumerate(args))
    else:
        if AXES[axis].kind is str:
            raise ctx.error(f"{key}.{kind}", f"{axis} takes strings: use choice = [...]")
        lo, hi = (ctx.number(f"{key}.{kind}[{i}]", a) for i, a in enumerate(args))
    if (kind != "normal" and hi < lo) or (kind == "normal" and not hi >= 0.0):
        raise ctx.error(f"{key}.{kind}", f"needs {'std >= 0' if kind == 'normal' else 'lo <= hi'}, got {args!r}")
    return Distribution(kind, (lo, hi))


def _vec3(ctx: _Ctx, key: str, v: Any) -> tuple[float, float, float]:
    if not isinstance(v, list) or len(v) != 3:
        raise ctx.error(key, f"must be [north, east, down] in m, got {v!r}")
    x, y, z = (ctx.number(f"{key}[{i}]", c) for i, c in enumerate(v))
    return (x, y, z)


_TRAJ_KEYS: dict[str, tuple[str, ...]] = {
    "helix": ("radius_m", "climb_m_s", "rate_rad_s", "ramp_s", "center_ned_m"),
    "waypoints": ("points_ned_m", "max_speed_m_s", "max_acc_m_s2"),
    "mission": ("file",),
}


def _trajectory(ctx: _Ctx, name: str, t: Any, base_dir: Path) -> TrajectoryDef:
    key = f"trajectories.{name}"
    if not isinstance(t, dict):
        raise ctx.error(key, f"must be a table, got {t!r}")
    kind = t.get("kind")
    if kind not in _TRAJ_KEYS:
        raise ctx.error(f"{key}.kind", f"must be one of {', '.join(_TRAJ_KEYS)}, got {kind!r}")
    for k in t:
        if k != "kind" and k not in _TRAJ_KEYS[kind]:
            raise ctx.error(f"{key}.{k}", f"unknown key for kind {kind!r}; keys: {', '.join(_TRAJ_KEYS[kind])}")
    fields: dict[str, Any] = {}
    for k in ("radius_m", "climb_m_s", "rate_rad_s", "ramp_s", "max_speed_m_s", "max_acc_m_s2"):
        if k in t:
            fields[k] = ctx.number(f"{key}.{k}", t[k])
            if k not in ("climb_m_s",) and not fields[k] > 0.0 and not (k == "ramp_s" and fields[k] == 0.0):
                raise ctx.error(f"{key}.{k}", f"must be > 0, got {t[k]!r}")
    if "center_ned_m" in t:
        fields["center_ned_m"] = _vec3(ctx, f"{key}.center_ned_m", t["center_ned_m"])
    if kind == "waypoints":
        pts = t.get("points_ned_m")
        if not isinstance(pts, list) or len(pts) < 2:
            raise ctx.error(f"{key}.points_ned_m", f"must be a list of at least 2 [n, e, d] points, got {pts!r}")
        fields["points_ned_m"] = tuple(_vec3(ctx, f"{key}.points_ned_m[{i}]", p) for i, p in enumerate(pts))
    if kind == "mission":
        fields.update(_mission(ctx, f"{key}.file", t.get("file"), base_dir))
    return TrajectoryDef(name=name, kind=kind, **fields)


def _mission(ctx: _Ctx, key: str, file: Any, base_dir: Path) -> dict[str, str]:
    if not isinstance(file, str) or not file:
        raise ctx.error(key, f"must be the path of a QGC WPL 110 mission file, got {file!r}")
    path = base_dir / file
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ctx.error(key, f"cannot read {file!r}: {exc.strerror or exc}") from None
    try:
        parse_plan(text, file)
    except PlanFileError as exc:
        raise ctx.error(key, str(exc)) from None
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:12]
    return {"mission_file": f"{Path(file).name}@{digest}", "mission_text": text}


def _params(ctx: _Ctx, table: Mapping[str, Any]) -> tuple[tuple[str, float], ...]:
    store = make_param_store()
    out = []
    for name, v in table.items():
        key = f"params.{name}"
        if name not in store:
            raise ctx.error(key, "unknown parameter (not in the autopilot's parameter table)")
        if name in ("NOM_MASS", "NOM_IXX", "NOM_IYY", "NOM_IZZ") or name == ESTIMATOR_PARAM:
            raise ctx.error(key, "set by the axes nominal/mass_scale/inertia_scale/estimator; use those")
        try:
            out.append((name, store.spec(name).check(ctx.number(key, v))))
        except ValueError as exc:
            raise ctx.error(key, str(exc)) from None
    return tuple(out)


_SWEEP_KEYS = ("name", "duration_s", "diverge_m", "samples", "sample_seed", "metrics")


def _sweep_table(ctx: _Ctx, s: Mapping[str, Any]) -> dict[str, Any]:
    for k in s:
        if k not in _SWEEP_KEYS:
            raise ctx.error(f"sweep.{k}", f"unknown key; keys: {', '.join(_SWEEP_KEYS)}")
    name = s.get("name", "sweep")
    if not isinstance(name, str):
        raise ctx.error("sweep.name", f"must be a string, got {name!r}")
    if "duration_s" not in s:
        raise ctx.error("sweep.duration_s", "missing (the simulated time of each run, s)")
    duration = ctx.number("sweep.duration_s", s["duration_s"])
    diverge = ctx.number("sweep.diverge_m", s.get("diverge_m", 50.0))
    samples = ctx.integer("sweep.samples", s.get("samples", 1))
    seed = ctx.integer("sweep.sample_seed", s.get("sample_seed", 0))
    for key, v, ok in (("duration_s", duration, 0.0 < duration <= 3600.0), ("diverge_m", diverge, diverge > 0.0),
                       ("samples", samples, samples >= 1), ("sample_seed", seed, seed >= 0)):
        if not ok:
            raise ctx.error(f"sweep.{key}", f"out of range, got {v!r}")
    metrics = s.get("metrics", list(METRICS))
    if not isinstance(metrics, list) or not metrics:
        raise ctx.error("sweep.metrics", f"must be a non-empty list of metric names, got {metrics!r}")
    for i, m in enumerate(metrics):
        if m not in METRICS:
            raise ctx.error(f"sweep.metrics[{i}]", f"unknown metric {m!r}; metrics: {', '.join(METRICS)}")
    return {"name": name, "duration_s": duration, "diverge_m": diverge, "samples": samples, "sample_seed": seed,
            "metrics": tuple(m for m in METRICS if m in metrics)}


def parse_spec(text: str, source: str = "<spec>", base_dir: Path | None = None) -> SweepSpec:
    """A spec from TOML text; mission files are read relative to ``base_dir``. Raises :class:`SweepSpecError`."""
    ctx = _Ctx(source)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepSpecError(f"{source}: not valid TOML: {exc}") from None
    for k in doc:
        if k not in ("sweep", "base", "grid", "random", "params", "trajectories"):
            raise ctx.error(k, "unknown table; tables: sweep, base, grid, random, params, trajectories")
    head = _sweep_table(ctx, ctx.table(doc, "sweep"))
    trajs = [TrajectoryDef("helix", "helix")]
    for name, t in ctx.table(doc, "trajectories").items():
        if name == "helix":
            trajs = [t_ for t_ in trajs if t_.name != "helix"]
        trajs.append(_trajectory(ctx, name, t, base_dir or Path(".")))
    est = estimator_values()
    names = {"trajectories": [t.name for t in trajs], "estimators": list(est) if est else ["truth"]}
    seen: dict[str, str] = {}
    base = tuple((_axis_name(ctx, "base", n, seen), check_axis_value(ctx, f"base.{n}", n, v, names))
                 for n, v in ctx.table(doc, "base").items())
    grid = []
    for n, values in ctx.table(doc, "grid").items():
        _axis_name(ctx, "grid", n, seen)
        if not isinstance(values, list) or not values:
            raise ctx.error(f"grid.{n}", f"must be a non-empty list of values, got {values!r}")
        grid.append((n, tuple(check_axis_value(ctx, f"grid.{n}[{i}]", n, v, names) for i, v in enumerate(values))))
    random = tuple((_axis_name(ctx, "random", n, seen), _distribution(ctx, f"random.{n}", n, v, names))
                   for n, v in ctx.table(doc, "random").items())
    return SweepSpec(source=source, base=base, grid=tuple(grid), random=random,
                     params=_params(ctx, ctx.table(doc, "params")), trajectories=tuple(trajs),
                     estimator_values=tuple(est.items()), **head)


def load_spec(path: str | Path) -> SweepSpec:
    """Read and parse a spec file (mission files relative to its directory)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SweepSpecError(f"{p}: cannot read: {exc.strerror or exc}") from None
    return parse_spec(text, p.name, p.parent)
