"""The sweep's summary: a table (rich, and markdown for the README) and figures (matplotlib, Agg; files only).

Runs are grouped by the ``[grid]`` axes (one group per grid point; by controller when there is no grid). Per
group and metric the table gives the mean, the standard deviation and the median over the group's runs with
status "ok" (diverged and failed runs are counted, not averaged). Figures (in ``DIR/figures``):

- ``metrics_by_group.png``: each metric per group (box plots, every run drawn as a dot);
- ``vs_<axis>.png`` per numeric swept axis: each metric against that axis, one colour per group.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402
from rich.table import Table  # noqa: E402

from sitl.experiments.sweep.spec import AXES, SweepSpec  # noqa: E402

DPI = 100
Record = dict[str, str]


def group_axes(spec: SweepSpec) -> tuple[str, ...]:
    return tuple(n for n, _ in spec.grid) or ("controller",)


def group_label(rec: Record, axes: Sequence[str]) -> str:
    return ", ".join(rec[a] for a in axes)


def _number(text: str) -> float:
    return float(text) if text != "" else math.nan


@dataclass(frozen=True)
class GroupSummary:
    label: str
    runs: int
    ok: int
    diverged: int
    failed: int
    stats: tuple[tuple[str, float, float, float], ...]
    """(metric, mean, std, median) over the ok runs with a value; NaN when none."""


def summarize(records: Sequence[Record], spec: SweepSpec) -> list[GroupSummary]:
    """Per group (in first-seen order of the spec's grid): counts and statistics of each metric."""
    axes = group_axes(spec)
    groups: dict[str, list[Record]] = {}
    for rec in records:
        groups.setdefault(group_label(rec, axes), []).append(rec)
    out = []
    for label, recs in groups.items():
        ok = [r for r in recs if r["status"] == "ok"]
        stats = []
        for metric in spec.metrics:
            v = np.array([_number(r[metric]) for r in ok], dtype=float)
            v = v[np.isfinite(v)]
            stats.append((metric, *((float(np.mean(v)), float(np.std(v)), float(np.median(v))) if v.size
                                    else (math.nan,) * 3)))
        out.append(GroupSummary(label, len(recs), len(ok), sum(r["status"] == "diverged" for r in recs),
                                sum(r["status"] == "failed" for r in recs), tuple(stats)))
    return out


def _fmt(x: float) -> str:
    return "-" if math.isnan(x) else f"{x:.3g}"


def table_cells(summaries: Sequence[GroupSummary], spec: SweepSpec) -> list[list[str]]:
    """The table as rows of text, a column per group: the header, runs, ok/diverged/failed, one row per metric
    with ``mean ± std (median)``."""
    rows = [[", ".join(group_axes(spec)), *(s.label for s in summaries)],
            ["runs", *(str(s.runs) for s in summaries)],
            ["ok/diverged/failed", *(f"{s.ok}/{s.diverged}/{s.failed}" for s in summaries)]]
    for k, metric in enumerate(spec.metrics):
        rows.append([metric, *(f"{_fmt(s.stats[k][1])} ± {_fmt(s.stats[k][2])} ({_fmt(s.stats[k][3])})"
                               for s in summaries)])
    return rows


def rich_table(summaries: Sequence[GroupSummary], spec: SweepSpec) -> Table:
    cells = table_cells(summaries, spec)
    table = Table(title=f"{spec.name}: mean ± std (median) over the ok runs")
    for i, h in enumerate(cells[0]):
        table.add_column(h, justify="left" if i == 0 else "right", no_wrap=i == 0)
    for row in cells[1:]:
        table.add_row(*row)
    return table


def markdown_table(summaries: Sequence[GroupSummary], spec: SweepSpec) -> str:
    cells = table_cells(summaries, spec)
    lines = ["| " + " | ".join(cells[0]) + " |", "|---|" + "---:|" * (len(cells[0]) - 1)]
    lines += ["| " + " | ".join(row) + " |" for row in cells[1:]]
    return "\n".join(lines)


def _grid_shape(n: int) -> tuple[int, int]:
    cols = min(n, 3)
    return -(-n // cols), cols


def _log_if_wide(ax: plt.Axes, values: Sequence[np.ndarray]) -> None:
    """A log y axis when the positive values span more than two decades (FL against adaptive, say)."""
    v = np.concatenate([np.asarray(x, dtype=float) for x in values]) if values else np.array([])
    v = v[np.isfinite(v)]
    if v.size and np.all(v > 0.0) and v.max() > 100.0 * v.min():
        ax.set_yscale("log")


def plot_by_group(records: Sequence[Record], spec: SweepSpec, path: Path) -> Path:
    """Each metric per group: box plots of the ok runs, every run a dot."""
    axes_names = group_axes(spec)
    labels = list(dict.fromkeys(group_label(r, axes_names) for r in records))
    rows, cols = _grid_shape(len(spec.metrics))
    fig, axs = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax, metric in zip(axs.flat, spec.metrics, strict=False):
        data = [np.array([_number(r[metric]) for r in records
                          if r["status"] == "ok" and group_label(r, axes_names) == g]) for g in labels]
        data = [d[np.isfinite(d)] for d in data]
        if any(d.size for d in data):
            ax.boxplot([d if d.size else [math.nan] for d in data], showfliers=False)
            for k, d in enumerate(data, start=1):
                jitter = np.random.default_rng(k).uniform(-0.12, 0.12, d.size)
                ax.plot(k + jitter, d, ".", ms=3, alpha=0.5)
            _log_if_wide(ax, data)
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=15, fontsize=8)
        ax.set_title(metric, fontsize=9)
        ax.grid(True, alpha=0.3)
    for ax in list(axs.flat)[len(spec.metrics):]:
        ax.set_visible(False)
    fig.suptitle(f"{spec.name}: {len(records)} runs, by {', '.join(axes_names)}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_against(records: Sequence[Record], spec: SweepSpec, axis: str, path: Path) -> Path:
    """Each metric against one swept axis, one colour per group (ok runs)."""
    axes_names = group_axes(spec)
    labels = list(dict.fromkeys(group_label(r, axes_names) for r in records))
    rows, cols = _grid_shape(len(spec.metrics))
    fig, axs = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.4 * rows), squeeze=False)
    for ax, metric in zip(axs.flat, spec.metrics, strict=False):
        ys = []
        for g in labels:
            pts = [(float(r[axis]), _number(r[metric])) for r in records
                   if r["status"] == "ok" and group_label(r, axes_names) == g]
            if pts:
                x, y = np.array(pts).T
                ax.plot(x, y, ".", ms=4, alpha=0.7, label=g)
                ys.append(y)
        _log_if_wide(ax, ys)
        ax.set_xlabel(axis, fontsize=8)
        ax.set_title(metric, fontsize=9)
        ax.grid(True, alpha=0.3)
    axs.flat[0].legend(fontsize=7)
    for ax in list(axs.flat)[len(spec.metrics):]:
        ax.set_visible(False)
    fig.suptitle(f"{spec.name}: metrics against {axis}", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def write_figures(records: Sequence[Record], spec: SweepSpec, out_dir: Path) -> list[Path]:
    """``metrics_by_group.png`` and one ``vs_<axis>.png`` per numeric swept axis (with more than one value)."""
    if not records:
        return []
    paths = [plot_by_group(records, spec, out_dir / "metrics_by_group.png")]
    for axis in spec.swept_axes:
        if AXES[axis].kind is not str and len({r[axis] for r in records}) > 1:
            paths.append(plot_against(records, spec, axis, out_dir / f"vs_{axis}.png"))
    return paths
