"""``DIR/results.csv``: one row per run, appended (and flushed) as runs finish; read back to resume.

Columns: ``run_key``, the axes (:data:`spec.AXES`), ``status`` (ok, diverged, failed), ``error``, the spec's
metrics. Floats are written as Python's shortest round-trip repr (the same bits give the same text), an
unavailable metric (NaN) as an empty field. A sweep that was interrupted may leave a half-written last line:
:meth:`ResultsFile.open` cuts it off, so that run is flown again. A results.csv with other columns (another
spec's metrics) is refused rather than mixed.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from sitl.experiments.sweep.run import RunRow
from sitl.experiments.sweep.spec import AXES, Value

RESULTS_NAME = "results.csv"


class ResultsError(ValueError):
    """results.csv cannot be resumed (other columns, a broken row): the message names the file and line."""


def columns(metrics: Sequence[str]) -> list[str]:
    return ["run_key", *AXES, "status", "error", *metrics]


def _text(v: Value | float) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)
    return str(v)


def row_record(row: RunRow, metrics: Sequence[str]) -> list[str]:
    values = dict(row.metrics)
    return [row.key, *(_text(v) for _, v in row.axes), row.status, row.error, *(_text(values[k]) for k in metrics)]


def read_rows(path: Path) -> list[dict[str, str]]:
    """Every complete row of a results file as a dict column -> text."""
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


class ResultsFile:
    """An open results.csv: :attr:`done` holds the run keys already in it; :meth:`append` adds a row."""

    def __init__(self, path: Path, metrics: Sequence[str]) -> None:
        self.path = path
        self.metrics = tuple(metrics)
        self.columns = columns(metrics)
        self.done: set[str] = set()
        self._file: TextIO | None = None

    def open(self) -> ResultsFile:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.path.exists() and self.path.stat().st_size > 0:
            self._load()
            self._file = self.path.open("a", newline="", encoding="utf-8")
        else:
            self._file = self.path.open("w", newline="", encoding="utf-8")
            self._write(self.columns)
        return self

    def _load(self) -> None:
        data = self.path.read_bytes()
        if not data.endswith(b"\n"):  # a half-written last row: cut it off (that run is flown again)
            data = data[: data.rfind(b"\n") + 1]
            self.path.write_bytes(data)
        reader = csv.reader(io.StringIO(data.decode("utf-8"), newline=""))
        header = next(reader, None)
        if header != self.columns:
            raise ResultsError(f"{self.path}: has columns {header}, this spec writes {self.columns}; "
                               "use another --out directory")
        for n, rec in enumerate(reader, start=2):
            if len(rec) != len(self.columns):
                raise ResultsError(f"{self.path}: line {n}: {len(rec)} fields, expected {len(self.columns)}")
            self.done.add(rec[0])

    def _write(self, record: list[str]) -> None:
        assert self._file is not None
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(record)
        self._file.write(buf.getvalue())
        self._file.flush()

    def append(self, row: RunRow) -> None:
        self._write(row_record(row, self.metrics))
        self.done.add(row.key)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> ResultsFile:
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()
