"""Where a sweep's points and a simulation's robustness runs are computed: an Executor.

``local(jobs)``: this machine's processes (``concurrent.futures.ProcessPoolExecutor``, forked),
or None for one process (the caller then runs the points itself). ``dask(address)``: an
existing Dask cluster's scheduler (``dask.distributed``, the optional extra
``pip install "robonova[dask]"``), through its ``concurrent.futures`` face; the client refuses
workers whose robonova version or URDF differs from its own, naming them.
"""

from __future__ import annotations

import multiprocessing
import sys
from concurrent.futures import Executor, ProcessPoolExecutor

from ..errors import RobonovaError


class ExecutorError(RobonovaError):
    """The executor cannot be used (the Dask extra is missing, the scheduler is unreachable,
    a worker runs another robonova or another robot)."""


def local(jobs: int) -> Executor | None:
    if jobs <= 1:
        return None
    mp = multiprocessing.get_context("fork" if sys.platform != "win32" else "spawn")
    return ProcessPoolExecutor(jobs, mp_context=mp)


def worker_versions() -> dict:
    """What a worker runs: robonova's version and the shipped URDF's sha256 (run on each worker)."""
    from importlib.metadata import PackageNotFoundError, version

    from ..model import URDF_PATH
    from ..model.urdf_writer import urdf_hash

    try:
        v = version("robonova")
    except PackageNotFoundError:  # pragma: no cover - a source tree
        v = "(not installed)"
    return {"robonova": v, "urdf_sha256": urdf_hash(URDF_PATH.read_text())}


def dask(address: str, timeout: float = 10.0):
    """A ``dask.distributed`` client executor on the scheduler at ``address`` (tcp://host:port),
    after checking every worker runs this robonova and this URDF."""
    try:
        from distributed import Client
    except ImportError as e:
        raise ExecutorError('--scheduler needs Dask: pip install "robonova[dask]"') from e
    try:
        client = Client(address, timeout=timeout)
    except (OSError, TimeoutError) as e:
        raise ExecutorError(f"--scheduler {address}: cannot reach it ({e})") from e
    mine = worker_versions()
    try:
        theirs = client.run(worker_versions)
    except Exception as e:  # noqa: BLE001 - a worker without robonova fails to run it
        client.close()
        raise ExecutorError(f"--scheduler {address}: a worker cannot run robonova ({type(e).__name__}: {e})") from e
    bad = {w: v for w, v in theirs.items() if v != mine}
    if bad:
        client.close()
        w, v = next(iter(bad.items()))
        raise ExecutorError(f"--scheduler {address}: worker {w} runs robonova {v['robonova']} with URDF "
                            f"{v['urdf_sha256'][:12]}…, this client {mine['robonova']} with {mine['urdf_sha256'][:12]}…"
                            f"{f' ({len(bad)} workers differ)' if len(bad) > 1 else ''}: install the same on every worker")
    if not theirs:
        client.close()
        raise ExecutorError(f"--scheduler {address}: the cluster has no workers")
    return DaskExecutor(client)


class DaskExecutor(Executor):
    """``client.get_executor()`` that closes its client when shut down."""

    def __init__(self, client):
        self.client = client
        self._ex = client.get_executor(pure=False)

    def submit(self, fn, /, *args, **kwargs):
        return self._ex.submit(fn, *args, **kwargs)

    def shutdown(self, wait=True, *, cancel_futures=False):
        try:
            self._ex.shutdown(wait=wait)
        finally:
            self.client.close()
