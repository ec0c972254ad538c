"""The sweep's shell: ``python -m sitl sweep SPEC.toml --out DIR [--scheduler tcp://HOST:PORT] [--workers N]``.

Expands the spec (:mod:`.expand`), skips the runs whose key is already in ``DIR/results.csv`` (so an interrupted
sweep resumes), and flies the rest (:func:`.run.run_one`):

- ``--workers 0``: serially, in this process (for debugging: breakpoints and tracebacks work);
- default: on a Dask ``LocalCluster`` of worker processes on 127.0.0.1, one per core (``--workers N``: N), one
  thread each (a flight is pure Python: threads would share one GIL);
- ``--scheduler tcp://HOST:PORT``: on an existing Dask cluster (``dask scheduler`` and ``dask worker`` processes,
  or any Dask deployment); its workers need this package installed.

Rows are written to results.csv as runs finish (whatever order they finish in), with a progress bar. A run that
raises, or whose worker dies, is a "failed" row with the error; the sweep goes on. Ctrl-C stops the sweep after
closing the cluster; the rows written so far stay (rerun to resume). Then the summary table is printed and the
figures are written to ``DIR/figures`` (:mod:`.report`).

Exit codes: 0 when the sweep finished (even with failed runs: they are results), 2 for bad input (the spec, an
option, a results.csv of another spec), 130 when interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from sitl.experiments.sweep import report
from sitl.experiments.sweep.expand import RunConfig, expand
from sitl.experiments.sweep.results import RESULTS_NAME, ResultsError, ResultsFile, read_rows
from sitl.experiments.sweep.run import RunRow, failed_row, run_one
from sitl.experiments.sweep.spec import SweepSpec, SweepSpecError, load_spec

log = logging.getLogger("sitl.sweep")


@dataclass(frozen=True)
class SweepOutcome:
    total: int
    """Runs in the spec."""
    skipped: int
    """Runs already in results.csv."""
    flown: int
    failed: int
    """Flown runs with status failed or diverged."""
    wall_s: float
    """Wall time from the first submitted run to the last row written (cluster start-up excluded)."""


def run_serially(todo: Sequence[RunConfig]) -> Generator[RunRow, None, None]:
    for config in todo:
        yield run_one(config)


class SweepDriverError(RuntimeError):
    """The cluster cannot fly the runs (its workers cannot import this package): exit code 2."""


def _import_on_workers(client: Any) -> None:
    """Import the run code on every worker now (once, before the clock starts; a clear error without it)."""
    try:
        client.run(importlib.import_module, run_one.__module__)
    except Exception as exc:  # noqa: BLE001 - whatever a worker raised, the message says which
        raise SweepDriverError(f"the Dask workers cannot import {run_one.__module__} "
                               f"(install quadpilot where they run): {type(exc).__name__}: {exc}") from None


def run_on_dask(todo: Sequence[RunConfig], address: str | None, workers: int,
                on_ready: Callable[[], None] = lambda: None) -> Generator[RunRow, None, None]:
    """Rows as runs finish on a Dask cluster (a LocalCluster of ``workers`` processes unless ``address``)."""
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if address is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address="127.0.0.1:0", silence_logs=logging.WARNING)
    try:
        with Client(cluster if cluster is not None else address, timeout=30) as client:
            if address is not None and not client.scheduler_info().get("workers"):
                log.warning("the scheduler at %s has no workers yet; runs wait for one", address)
            _import_on_workers(client)
            on_ready()
            by_key = {f"sweep-run-{c.key}": c for c in todo}
            futures = client.map(run_one, list(todo), key=list(by_key), pure=False)
            for fut in as_completed(futures):
                if fut.status == "finished":
                    yield fut.result()
                else:  # the worker died or the task could not run: a failed row, the sweep goes on
                    yield failed_row(by_key[fut.key], fut.exception())
                fut.release()
    finally:
        if cluster is not None:
            cluster.close()


def _progress(console: Console, quiet: bool) -> Progress:
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[failed]} failed"), TimeElapsedColumn(), TimeRemainingColumn(),
                    console=console, disable=quiet, transient=False)


def run_sweep(spec: SweepSpec, out_dir: Path, *, address: str | None = None, workers: int | None = None,
              console: Console | None = None, quiet: bool = False) -> SweepOutcome:
    """Fly every run of ``spec`` not yet in ``out_dir/results.csv``; rows appended as they finish."""
    console = console or Console(stderr=True)
    configs = expand(spec)
    n_workers = (os.cpu_count() or 1) if workers is None else workers
    with ResultsFile(out_dir / RESULTS_NAME, spec.metrics) as results:
        todo = [c for c in configs if c.key not in results.done]
        skipped = len(configs) - len(todo)
        if skipped:
            console.print(f"{skipped} of {len(configs)} runs already in {RESULTS_NAME}: skipped")
        where = ("serially in-process" if address is None and n_workers == 0 else
                 f"on the Dask scheduler {address}" if address else f"on a local Dask cluster of {n_workers} workers")
        console.print(f"{spec.name}: flying {len(todo)} runs {where}")
        failed = 0
        start = [time.perf_counter()]
        if not todo:
            return SweepOutcome(len(configs), skipped, 0, 0, 0.0)
        rows = (run_serially(todo) if address is None and n_workers == 0
                else run_on_dask(todo, address, n_workers, on_ready=lambda: start.__setitem__(0, time.perf_counter())))
        try:
            with _progress(console, quiet) as bar:
                task = bar.add_task(spec.name, total=len(todo), failed=0)
                for row in rows:
                    results.append(row)
                    failed += row.status != "ok"
                    bar.update(task, advance=1, failed=failed)
        finally:
            rows.close()  # stops the cluster now, also on Ctrl-C
        return SweepOutcome(len(configs), skipped, len(todo), failed, time.perf_counter() - start[0])


def summarize(spec: SweepSpec, out_dir: Path, console: Console, figures: bool = True) -> list[dict[str, str]]:
    """The summary table of the spec's rows in results.csv (printed) and its figures; returns those rows."""
    keys = {c.key for c in expand(spec)}
    records = [r for r in read_rows(out_dir / RESULTS_NAME) if r["run_key"] in keys]
    console.print(report.rich_table(report.summarize(records, spec), spec))
    if figures:
        for p in report.write_figures(records, spec, out_dir / "figures"):
            console.print(f"wrote {p}")
    return records


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``python -m sitl sweep``."""
    parser.add_argument("spec", type=Path, metavar="SPEC.toml", help="the sweep spec (see the README)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="directory for results.csv and figures/ (created if missing; reused to resume)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="an existing Dask scheduler (default: a LocalCluster on this machine)")
    parser.add_argument("--workers", type=int, default=None, metavar="N",
                        help="LocalCluster worker processes (default: one per core); 0: serially in-process")
    parser.add_argument("--no-figures", action="store_true", help="results.csv and the table only")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def _check_args(args: argparse.Namespace) -> str | None:
    if args.workers is not None and args.workers < 0:
        return f"argument --workers: must be >= 0, got {args.workers}"
    if args.scheduler is not None and args.workers is not None:
        return "argument --workers: the cluster at --scheduler has its own workers; give one of the two"
    if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
        return f"argument --scheduler: expected tcp://HOST:PORT, got {args.scheduler!r}"
    return None


def run(args: argparse.Namespace) -> int:
    """Run the sweep for parsed ``args``; 0 done, 2 bad input, 130 interrupted."""
    console = Console(stderr=True)
    logging.getLogger("distributed").setLevel(logging.WARNING)  # the cluster's INFO lines drown the progress bar
    problem = _check_args(args)
    if problem is not None:
        print(f"sitl sweep: error: {problem}", file=sys.stderr)
        return 2
    try:
        spec = load_spec(args.spec)
        outcome = run_sweep(spec, args.out, address=args.scheduler, workers=args.workers, console=console,
                            quiet=args.quiet)
    except (SweepSpecError, ResultsError, SweepDriverError) as exc:
        print(f"sitl sweep: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"sitl sweep: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"sitl sweep: interrupted; the rows written so far are in {args.out / RESULTS_NAME} "
              "(run the same command again to resume)", file=sys.stderr)
        return 130
    console.print(f"{outcome.flown} runs flown ({outcome.failed} failed or diverged), {outcome.skipped} skipped, "
                  f"{outcome.wall_s:.1f} s")
    summarize(spec, args.out, Console(), figures=not args.no_figures)
    return 0
