"""A spec turned into run configs, one per run, each with a stable run key (pure).

The runs are the cartesian product of the ``[grid]`` lists (in the file's order, the last axis varying fastest),
times ``samples`` random samples. The samples are drawn once from ``numpy.random.default_rng(sample_seed)``, the
axes of ``[random]`` in the file's order within each sample, and every grid point gets the same samples (common
random numbers: controllers are compared on the same winds and seeds). Unless ``seed`` is an axis, the plant's
seed is the sample's index.

The run key is the first 16 hex digits of the SHA-256 of the run config as canonical JSON (every field,
including the trajectory's definition with the mission file's text, the duration and the fixed parameters),
under a schema tag: the same config gives the same key in any process, on any machine, in any order; any
change to what is flown gives another key. (The key covers the config, not the code: after a change to the
flight code, write to a new ``--out``.)
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import asdict, dataclass, field

import numpy as np

from sitl.experiments.sweep.spec import (
    AXES,
    Distribution,
    SweepSpec,
    SweepSpecError,
    TrajectoryDef,
    Value,
    _Ctx,
    check_axis_value,
)

KEY_SCHEMA = "quadpilot-sweep-run/1"


@dataclass(frozen=True)
class RunConfig:
    """Everything one run depends on. The axis fields are :data:`spec.AXES`; the rest comes from the spec."""

    controller: str
    estimator: str
    trajectory: str
    wind_speed_m_s: float
    wind_from_deg: float
    turbulence_m_s: float
    gust_peak_m_s: float
    gust_start_s: float
    gust_duration_s: float
    seed: int
    nominal: str
    mass_scale: float
    inertia_scale: float
    motor_tau_s: float
    noise_scale: float
    duration_s: float
    diverge_m: float
    trajectory_def: TrajectoryDef
    params: tuple[tuple[str, float], ...] = ()
    """Fixed overrides of the spec's ``[params]``, plus EST_SOURCE when the table has it."""
    key: str = field(default="", compare=False)

    def axis_values(self) -> dict[str, Value]:
        """The axis fields, in :data:`spec.AXES` order (results.csv's config columns)."""
        return {name: getattr(self, name) for name in AXES}


def run_key(config: RunConfig) -> str:
    """The stable key of a run (see the module docstring)."""
    doc = asdict(config)
    doc.pop("key")
    text = json.dumps({"schema": KEY_SCHEMA, "config": doc}, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _draw(rng: np.random.Generator, d: Distribution) -> Value:
    a = d.args
    if d.kind == "uniform":
        return float(rng.uniform(float(a[0]), float(a[1])))
    if d.kind == "normal":
        return float(rng.normal(float(a[0]), float(a[1])))
    if d.kind == "integers":
        return int(rng.integers(int(a[0]), int(a[1]), endpoint=True))
    return a[int(rng.integers(0, len(a)))]


def draw_samples(spec: SweepSpec) -> list[dict[str, Value]]:
    """The random samples of the spec, each a dict axis -> value, checked as an axis value."""
    rng = np.random.default_rng(spec.sample_seed)
    ctx = _Ctx(spec.source)
    names = {"trajectories": [t.name for t in spec.trajectories],
             "estimators": [n for n, _ in spec.estimator_values] or ["truth"]}
    out = []
    for i in range(spec.samples):
        sample: dict[str, Value] = {}
        for axis, dist in spec.random:
            value = _draw(rng, dist)
            sample[axis] = check_axis_value(ctx, f"random.{axis} (sample {i})", axis, value, names)
        out.append(sample)
    return out


def _params(spec: SweepSpec, estimator: str) -> tuple[tuple[str, float], ...]:
    est = dict(spec.estimator_values)
    if (est and estimator not in est) or (not est and estimator != "truth"):
        raise SweepSpecError(f"{spec.source}: estimator: unknown estimator {estimator!r}; this autopilot offers "
                             f"{', '.join(est) or 'truth'}")
    extra = (("EST_SOURCE", est[estimator]),) if est else ()
    return tuple(sorted(spec.params + extra))


def expand(spec: SweepSpec) -> list[RunConfig]:
    """Every run of the spec, keyed, in a fixed order (grid points, then samples); duplicates dropped."""
    base = {name: axis.default for name, axis in AXES.items()}
    base.update(dict(spec.base))
    grid_names = [n for n, _ in spec.grid]
    samples = draw_samples(spec)
    seed_is_axis = "seed" in {n for n, _ in spec.base} | set(grid_names) | {n for n, _ in spec.random}
    configs: list[RunConfig] = []
    seen: set[str] = set()
    for point in itertools.product(*(values for _, values in spec.grid)):
        for i, sample in enumerate(samples):
            values = {**base, **dict(zip(grid_names, point, strict=True)), **sample}
            if not seed_is_axis:
                values["seed"] = i
            config = _config(spec, values)
            if config.key not in seen:
                seen.add(config.key)
                configs.append(config)
    return configs


def _config(spec: SweepSpec, values: dict[str, Value]) -> RunConfig:
    try:
        traj = spec.trajectory(str(values["trajectory"]))
    except KeyError:
        raise SweepSpecError(f"{spec.source}: trajectory: unknown trajectory {values['trajectory']!r}") from None
    config = RunConfig(**values, duration_s=spec.duration_s, diverge_m=spec.diverge_m,  # type: ignore[arg-type]
                       trajectory_def=traj, params=_params(spec, str(values["estimator"])))
    object.__setattr__(config, "key", run_key(config))
    return config
