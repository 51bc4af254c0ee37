"""Sweeps and robustness runs on a real Dask cluster (``distributed.LocalCluster`` in a process of
its own: two worker processes, one thread each) against the local processes and a serial run: same results, a
killed worker's points retried or reported, the resume, the missing extra, a worker that runs
another robonova refused by name. docs/cluster.md."""

from __future__ import annotations

import csv
import importlib.metadata
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from distributed import Client

from robonova import table as gait_table
from robonova.cli import main
from robonova.planners import params, plan
from robonova.sweeps import executors, sweep

BASE = ["--preset", "default", "--steps", "0"]


#: the cluster runs in a process of its own, as a real one does: the local-process tests fork
#: this one, which must not be the one whose nannies are restarting a killed worker then
CLUSTER = """
import logging, sys
import dask
from distributed import LocalCluster
# a task whose worker dies twice is reported (KilledWorker) instead of three times
with dask.config.set({"distributed.scheduler.allowed-failures": 1}), \\
        LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=":0",
                     silence_logs=logging.ERROR) as c:
    print(c.scheduler_address, flush=True)
    sys.stdin.read()  # until the tests are done
"""


class Cluster:
    def __init__(self, address: str):
        self.scheduler_address = address

    def workers(self) -> set[str]:
        with Client(self.scheduler_address, set_as_default=False) as c:
            return set(c.scheduler_info()["workers"])


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    # its scheduler and workers import this module for the point functions below (KillAt, RaiseAt)
    here = str(Path(__file__).resolve().parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [here, os.environ.get("PYTHONPATH")]))}
    proc = subprocess.Popen([sys.executable, "-c", CLUSTER], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True, cwd=tmp_path_factory.mktemp("cluster"), env=env)
    try:
        address = proc.stdout.readline().strip()
        assert address.startswith("tcp://"), "the LocalCluster did not start"
        c = Cluster(address)
        both_workers_up(c)
        yield c
    finally:
        proc.stdin.close()
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def both_workers_up(cluster):
    """Wait for the nanny to have restarted a worker that a test killed."""
    with Client(cluster.scheduler_address, set_as_default=False) as c:
        c.wait_for_workers(2, timeout=60)


def spec_of(n=3, **kw) -> sweep.SweepSpec:
    base = params.load_preset("default").replace(steps=0)
    return sweep.SweepSpec(base.as_dict(), (sweep.parse_axis(f"step_length=0.01:0.03:{n}"),), **kw)


def in_order(spec, executor=None, **kw):
    try:
        return sorted(sweep.run(spec, executor, **kw), key=lambda r: r.point)
    finally:
        if executor is not None:
            executor.shutdown()


class KillAt:
    """A point function whose worker process dies at grid point ``index``: once (the first
    time, leaving ``marker``) or every time."""

    def __init__(self, index: int, marker: Path, always: bool = False):
        self.index, self.marker, self.always = index, str(marker), always

    def __call__(self, spec, i):
        if i == self.index and (self.always or not os.path.exists(self.marker)):
            Path(self.marker).touch()
            os._exit(3)
        return sweep.evaluate_point(spec, i)


class KillWhenOthersAreIn:
    """A point function whose worker process dies at grid point ``index``, every time, but only
    once the client holds every other point's result (``ready`` exists). A point that is
    processing, or queued, on a worker when it dies counts one of its deaths: killing the worker
    while a neighbour is still on it could report that neighbour as KilledWorker too (the flake
    this replaces: a worker still restarting from the previous test, all three points on the
    other). The waiting point secedes from its worker's thread, so a neighbour queued behind it
    runs meanwhile."""

    def __init__(self, index: int, ready: Path, patience: float = 300.0):
        self.index, self.ready, self.patience = index, str(ready), patience

    def __call__(self, spec, i):
        if i != self.index:
            return sweep.evaluate_point(spec, i)
        from distributed import secede

        secede()
        deadline = time.monotonic() + self.patience
        while not os.path.exists(self.ready):
            if time.monotonic() > deadline:  # never dies: the test fails on the result, not a hang
                raise RuntimeError("the other points never came in")
            time.sleep(0.05)
        os._exit(3)


class RaiseAt:
    """A point function that raises at grid point ``index``."""

    def __init__(self, index: int):
        self.index = index

    def __call__(self, spec, i):
        if i == self.index:
            raise RuntimeError(f"a bug at point {i}")
        return sweep.evaluate_point(spec, i)


def dask_executor(cluster) -> executors.DaskExecutor:
    return executors.dask(cluster.scheduler_address)


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# --- same results, whichever executor --------------------------------------------------------

def test_simulated_sweep_same_on_the_cluster_as_local_and_serial(cluster, tmp_path, capsys):
    spec = spec_of(2, simulate_runs=1, seed=5)
    serial = in_order(spec)
    local = in_order(spec, executors.local(2))
    assert serial == local and all(r.simulation is not None for r in serial)
    assert all(r.simulation["runs"] == 1 for r in serial)

    out = tmp_path / "sweep.csv"
    argv = ["sweep", *BASE, "--param", "step_length=0.01:0.03:2", "--simulate-runs", "1", "--seed", "5",
            "--scheduler", cluster.scheduler_address, "-o", str(out)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "on " + cluster.scheduler_address + " (2 worker threads)" in err
    assert "sweep: note: 2 of 2 workers run Dask's profiler" in err  # Dask's default: it costs a point CPU
    assert "sweep: 2/2 points done (" in err and "points/s" in err and " in all" in err
    got = rows(out)  # in grid order, each row as the serial run makes it
    want = [dict(zip(sweep.header(spec), map(str, sweep.csv_row(spec, r)))) for r in serial]
    assert got == want and [r["point"] for r in got] == ["0", "1"] and got[0]["walked"] in ("0", "1")
    assert json.loads(out.with_suffix(".json").read_text())["complete"] is True

    png = tmp_path / "walked.png"
    assert main(["plot", str(out), "--margin", "walked", "-o", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_simulate_runs_on_the_cluster_equal_the_serial_runs(cluster, tmp_path, capsys):
    path = tmp_path / "still.csv"
    gait_table.write(plan.plan(params.load_preset("default").replace(steps=0)), path)
    argv = ["simulate", str(path), "--runs", "2", "--seed", "3", "--json"]
    serial_code = main(argv)
    serial = json.loads(capsys.readouterr().out)
    assert main([*argv, "--scheduler", cluster.scheduler_address]) == serial_code
    cap = capsys.readouterr()
    on_cluster = json.loads(cap.out)
    assert on_cluster["robustness"] == serial["robustness"] and on_cluster["robustness"]["errors"] == []
    assert len(serial["robustness"]["results"]) == 2
    assert "simulate: 2/2 runs done (" in cap.err and "runs/s" in cap.err


# --- a worker that dies ------------------------------------------------------------------------

def test_killed_dask_worker_point_is_retried(cluster, tmp_path):
    spec = spec_of(3)
    marker = tmp_path / "killed"
    got = in_order(spec, dask_executor(cluster), point=KillAt(1, marker))
    assert marker.exists()  # the worker did die, and the scheduler ran the point again
    assert got == in_order(spec)


@pytest.mark.parametrize("where", ["serial", "local", "dask"])
def test_point_that_raises_is_an_error_row_and_the_sweep_goes_on(cluster, where):
    spec = spec_of(3)
    ex = {"serial": lambda: None, "local": lambda: executors.local(2), "dask": lambda: dask_executor(cluster)}[where]()
    got = in_order(spec, ex, point=RaiseAt(0))
    assert got[0] == sweep.error_row(spec, 0, "RuntimeError: a bug at point 0")
    assert got[1:] == in_order(spec)[1:]


def test_point_that_keeps_killing_dask_workers_is_an_error_row(cluster, tmp_path):
    both_workers_up(cluster)  # the previous tests' killed worker is back
    spec = spec_of(3)
    ready = tmp_path / "others-in"
    seen = set()

    def on_result(r):
        seen.add(r.point)
        if seen >= {0, 1}:
            ready.touch()

    got = in_order(spec, dask_executor(cluster), point=KillWhenOthersAreIn(2, ready), on_result=on_result)
    serial = in_order(spec)
    assert got[:2] == serial[:2]
    assert got[2].status == "failed" and got[2].point == 2 and got[2].params == spec.point(2)
    assert got[2].reason.startswith("KilledWorker")


def test_killed_local_process_point_is_retried_or_reported(tmp_path):
    spec = spec_of(3)
    serial = in_order(spec)
    ex = executors.local(2)
    assert in_order(spec, ex, point=KillAt(0, tmp_path / "once")) == serial
    assert ex.restarts == 1  # the pool broke once and was replaced
    ex = executors.local(2)
    got = in_order(spec, ex, point=KillAt(1, tmp_path / "always", always=True))
    assert [got[0], got[2]] == [serial[0], serial[2]]  # its neighbours were re-run alone and came through
    assert got[1] == sweep.error_row(spec, 1, "the worker process died computing it (3 times)")


# --- resume, size bound ------------------------------------------------------------------------

def test_resumed_cluster_sweep_skips_the_points_already_written(cluster, tmp_path, capsys):
    both_workers_up(cluster)
    out = tmp_path / "sweep.csv"
    argv = ["sweep", *BASE, "--param", "step_length=0.01:0.03:3", "--scheduler", cluster.scheduler_address,
            "-o", str(out)]
    assert main(argv) == 0
    full = out.read_text()
    lines = full.splitlines(keepends=True)
    out.write_text("".join(lines[:2]) + lines[3][:10])  # point 0 written, point 2 cut by the interruption
    capsys.readouterr()
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "3 points, 1 already in" in err and "sweep: 2/2 points done" in err
    assert out.read_text() == full

    assert main(["plot", str(out), "--margin", "walked"]) == 2  # no --simulate-runs: nothing to map
    assert "--simulate-runs" in capsys.readouterr().err


def test_size_bound_applies_before_the_cluster_is_asked(capsys):
    argv = ["sweep", *BASE, "--param", "step_length=0.01:0.05:5", "--param", "body_height=0.15:0.19:3",
            "--scheduler", "tcp://127.0.0.1:9"]
    assert main([*argv, "--max-points", "10"]) == 2
    err = capsys.readouterr().err
    assert "15 points (more than --max-points 10)" in err and "raise --max-points" in err


# --- refusals ---------------------------------------------------------------------------------

def test_missing_dask_extra_is_one_line(monkeypatch, capsys):
    from robonova import optional

    real = optional.importlib.import_module

    def no_dask(name, *args, **kwargs):
        # this thread only: the cluster's scheduler and nannies run in another thread of this process
        if name.split(".")[0] in ("distributed", "dask") and threading.current_thread() is threading.main_thread():
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    # robonova imports Dask through robonova.optional.load only (tests/test_layers.py)
    monkeypatch.setattr(optional.importlib, "import_module", no_dask)
    assert main(["sweep", *BASE, "--param", "step_length=0.01:0.02:2", "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"robonova sweep: error: {executors.MISSING}" and 'pip install "robonova[dask]"' in err


def test_client_refuses_a_worker_with_another_robonova_naming_it(cluster, monkeypatch, capsys):
    both_workers_up(cluster)
    real = importlib.metadata.version
    monkeypatch.setattr(importlib.metadata, "version", lambda d: "9.9.9" if d == "robonova" else real(d))
    assert main(["sweep", *BASE, "--param", "step_length=0.01:0.02:2", "--scheduler", cluster.scheduler_address]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    named = [w for w in cluster.workers() if f"worker {w} runs robonova" in err]
    assert len(named) == 1 and "this client 9.9.9" in err and "(2 of 2 workers differ)" in err


def test_worker_that_joined_later_with_another_robonova_fails_its_points(cluster):
    other = {**executors.worker_versions(), "robonova": "0.0.1"}  # what a client of another version expects
    spec = spec_of(2)
    both_workers_up(cluster)
    workers = cluster.workers()
    client = Client(cluster.scheduler_address, set_as_default=False)
    got = in_order(spec, executors.DaskExecutor(client, other))  # closes the client
    assert [r.status for r in got] == ["failed", "failed"]
    for r in got:
        assert r.reason.startswith("ExecutorError: worker tcp://")
        assert any(f"worker {w} runs robonova" in r.reason for w in workers) and "this client 0.0.1" in r.reason


def test_scheduler_address_that_is_not_one_is_refused_in_one_line(capsys):
    assert main(["sweep", *BASE, "--param", "step_length=0.01:0.02:2", "--scheduler", "nonsense"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("robonova sweep: error: --scheduler nonsense: expected a Dask scheduler's address, "
                   "such as tcp://host:8786")
