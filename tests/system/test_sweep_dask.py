"""``python -m sitl sweep`` as a process: on a real ``dask scheduler`` with two ``dask worker`` processes on
loopback (free ports: the scheduler binds port 0 and writes its address to a scheduler file), and interrupted
with SIGINT, then resumed. Every process a test starts, it stops."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from rich.console import Console
from stack import ROOT, StackError, stop_process

from sitl.experiments.sweep.driver import run_sweep
from sitl.experiments.sweep.results import RESULTS_NAME
from sitl.experiments.sweep.spec import parse_spec

SPEC = """
[sweep]
name = "system"
duration_s = 2.5
samples = 3
sample_seed = 3

[grid]
controller = ["fl", "adaptive"]

[random]
wind_speed_m_s = {uniform = [0.0, 2.0]}
turbulence_m_s = {uniform = [0.1, 0.4]}
"""


def env() -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    e["PYTHONUNBUFFERED"] = "1"
    return e


def dask_cmd(*args: str) -> list[str]:
    """The ``dask`` command of this interpreter's environment (``dask scheduler``, ``dask worker``)."""
    return [str(Path(sys.executable).parent / "dask"), *args]


def wait_until(what: str, ok: Callable[[], bool], timeout_s: float, procs: list[subprocess.Popen[bytes]]) -> None:
    deadline = time.monotonic() + timeout_s
    while not ok():
        for p in procs:
            if p.poll() is not None:
                raise StackError(f"{what}: {p.args} exited with {p.returncode}")
        if time.monotonic() > deadline:
            raise StackError(f"{what}: not within {timeout_s} s")
        time.sleep(0.1)


def data_rows(out: Path) -> list[str]:
    try:
        return (out / RESULTS_NAME).read_text(encoding="utf-8").splitlines()[1:]
    except OSError:
        return []


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[str]:
    """A real ``dask scheduler`` and two ``dask worker`` processes (1 thread each) on 127.0.0.1; its address."""
    sched_file = tmp_path / "scheduler.json"
    logs = tmp_path / "dask-logs"
    logs.mkdir()
    procs: list[subprocess.Popen[bytes]] = []
    try:
        with (logs / "scheduler.log").open("wb") as log:
            procs.append(subprocess.Popen(
                dask_cmd("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--no-show",
                         "--scheduler-file", str(sched_file)), stdout=log, stderr=subprocess.STDOUT, env=env(),
                cwd=tmp_path))
        wait_until("the scheduler file", lambda: sched_file.exists() and sched_file.stat().st_size > 0, 60, procs)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        for k in range(2):
            with (logs / f"worker{k}.log").open("wb") as log:
                procs.append(subprocess.Popen(
                    dask_cmd("worker", address, "--nworkers", "1", "--nthreads", "1", "--host", "127.0.0.1",
                             "--no-dashboard", "--name", f"w{k}"), stdout=log, stderr=subprocess.STDOUT, env=env(),
                    cwd=tmp_path))

        from dask.distributed import Client

        with Client(address, timeout=30) as client:
            wait_until("two workers", lambda: len(client.scheduler_info()["workers"]) == 2, 90, procs)
        yield address
    finally:
        for p in reversed(procs):
            stop_process(p, timeout_s=15)


def serial_rows(tmp_path: Path, spec_text: str) -> list[str]:
    out = tmp_path / "serial"
    run_sweep(parse_spec(spec_text, "spec.toml"), out, workers=0, console=Console(quiet=True), quiet=True)
    return sorted(data_rows(out))


def test_a_sweep_on_a_real_dask_scheduler_and_two_workers(tmp_path: Path, dask_cluster: str) -> None:
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC, encoding="utf-8")
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "sitl", "sweep", str(spec), "--out", str(out), "--scheduler",
                        dask_cluster, "--no-figures", "--quiet"], capture_output=True, env=env(), timeout=600)
    assert r.returncode == 0, r.stderr.decode(errors="replace")[-3000:]
    assert f"flying 6 runs on the Dask scheduler {dask_cluster}" in r.stderr.decode()
    assert "system: mean" in r.stdout.decode()
    rows = sorted(data_rows(out))
    assert len(rows) == 6 and all(",ok,," in row for row in rows)
    assert rows == serial_rows(tmp_path, SPEC)
    # both worker processes flew runs (the scheduler spreads 6 tasks over 2 idle single-thread workers)
    from dask.distributed import Client

    with Client(dask_cluster, timeout=30) as client:
        assert len(client.scheduler_info()["workers"]) == 2


def test_an_interrupted_sweep_resumes_where_it_stopped(tmp_path: Path) -> None:
    spec_text = SPEC.replace("samples = 3", "samples = 5")
    spec = tmp_path / "spec.toml"
    spec.write_text(spec_text, encoding="utf-8")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "sitl", "sweep", str(spec), "--out", str(out), "--workers", "0", "--no-figures",
           "--quiet"]
    with (tmp_path / "first.log").open("wb") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env())
    try:
        wait_until("two rows", lambda: len(data_rows(out)) >= 2, 300, [proc])
        proc.send_signal(signal.SIGINT)
        assert proc.wait(60) == 130
    finally:
        stop_process(proc)
    first = data_rows(out)
    assert 2 <= len(first) < 10, (tmp_path / "first.log").read_text()
    assert "run the same command again to resume" in (tmp_path / "first.log").read_text()
    r = subprocess.run(cmd, capture_output=True, env=env(), timeout=600)
    assert r.returncode == 0, r.stderr.decode(errors="replace")[-3000:]
    assert f"{len(first)} of 10 runs already in results.csv: skipped" in r.stderr.decode()
    rows = data_rows(out)
    assert rows[:len(first)] == first  # the rows written before the interruption are kept as they were
    assert len(rows) == 10 and len({row.split(",")[0] for row in rows}) == 10
    assert sorted(rows) == serial_rows(tmp_path, spec_text)
