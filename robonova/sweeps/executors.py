"""Where a sweep's points and a simulation's robustness runs are computed: an Executor.

``local(jobs)``: this machine's processes (``robonova.parallel.Processes``: forked, restarted
when one dies), or None for one process (the caller then runs the points itself).
``dask(address)``: an existing Dask cluster's scheduler (``dask.distributed``, the optional
extra ``pip install "robonova[dask]"``), through its ``concurrent.futures`` face; the client
refuses workers whose robonova version or URDF differs from its own, naming them, both when it
connects and, for workers that join later, on the worker before its first point.
``make(scheduler, jobs)`` is the one the commands call. docs/cluster.md.
"""

from __future__ import annotations

import os
import re
import socket
from concurrent.futures import Executor

from .. import optional
from ..errors import MissingDependency, RobonovaError
from ..parallel import Processes
from ..robot import URDF_PATH
from ..robot.urdf_writer import urdf_hash


class ExecutorError(RobonovaError):
    """The executor cannot be used (the Dask extra is missing, the scheduler is unreachable,
    a worker runs another robonova or another robot)."""


#: a scheduler's address: [tcp|tls|ws|wss|ucx://]host:port (host a name, IPv4, or [IPv6])
ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx)://)?(?:\[[0-9A-Fa-f:.]+\]|[^\s:/\[\]]+):\d{1,5}$")
MISSING = '--scheduler needs Dask, which is not installed: pip install "robonova[dask]"'


def local(jobs: int) -> Executor | None:
    return Processes(jobs) if jobs > 1 else None


def make(scheduler: str | None, jobs: int) -> Executor | None:
    """The executor of a command: the Dask cluster at ``scheduler``, or ``jobs`` local processes."""
    return dask(scheduler) if scheduler else local(jobs)


def worker_versions() -> dict:
    """What a worker runs: robonova's version and the shipped URDF's sha256 (run on each worker)."""
    from importlib.metadata import PackageNotFoundError, version


    try:
        v = version("robonova")
    except PackageNotFoundError:  # pragma: no cover - a source tree
        v = "(not installed)"
    return {"robonova": v, "urdf_sha256": urdf_hash(URDF_PATH.read_text())}


#: how long (s) a scheduler has to answer before ``dask`` gives up on it
TIMEOUT = 10.0


def dask(address: str, timeout: float | None = None):
    """A ``dask.distributed`` client executor on the scheduler at ``address`` (tcp://host:port),
    after checking every worker runs this robonova and this URDF. A scheduler that cannot be
    reached, or that accepts the connection and does not answer, is an ``ExecutorError`` within
    about ``timeout`` seconds (``TIMEOUT``)."""
    try:
        Client = optional.load("distributed").Client
    except MissingDependency as e:
        raise ExecutorError(MISSING) from e
    if not ADDRESS.match(address):
        raise ExecutorError(f"--scheduler {address}: expected a Dask scheduler's address, such as tcp://host:8786")
    timeout = TIMEOUT if timeout is None else timeout
    _probe(address, timeout)  # bounded: Client() itself waits forever on a silent scheduler

    class BoundedClient(Client):  # type: ignore[misc, valid-type]  # Client: distributed's, loaded through optional
        """A client whose clean-up after a failed start is bounded (Client's own waits 20 s in
        ``__del__`` and prints an "Exception ignored" traceback)."""

        def __del__(self):
            try:
                self.close(timeout=1)
            except Exception:  # noqa: BLE001, S110 - nothing to close, or already closed
                pass

    try:
        client = BoundedClient(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as e:
        raise ExecutorError(f"--scheduler {address}: cannot reach a Dask scheduler there "
                            f"({' '.join(str(e).split()) or type(e).__name__})") from e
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
        more = f" ({len(bad)} of {len(theirs)} workers differ)" if len(bad) > 1 else ""
        raise ExecutorError(f"--scheduler {address}: {mismatch(w, v, mine)}{more}")
    if not theirs:
        client.close()
        raise ExecutorError(f"--scheduler {address}: the cluster has no workers")
    ex = DaskExecutor(client, mine)
    try:
        profiled = [w for w, on in client.run(_profiler_on).items() if on]
    except Exception:  # noqa: BLE001 - only a note
        profiled = []
    if profiled:
        ex.notes.append(f"{len(profiled)} of {len(theirs)} workers run Dask's profiler, which makes a point take "
                        "10-30 % longer: start them with DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False "
                        "(docs/cluster.md)")
    return ex


def _probe(address: str, timeout: float) -> None:
    """Ask the scheduler at ``address`` who it is, within ``timeout`` s in all, with the
    connection arguments (TLS) the client would use; an ``ExecutorError`` if it cannot be
    reached, refuses, or does not answer."""
    import asyncio

    connect = optional.load("distributed.comm").connect
    Security = optional.load("distributed.security").Security

    async def ask():
        comm = await connect(address, timeout=timeout, **Security().get_connection_args("client"))
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    def probe():
        return asyncio.run(asyncio.wait_for(ask(), timeout))

    try:
        try:
            asyncio.get_running_loop()
        except RuntimeError:  # no loop here (the CLI): run it on this thread
            answer = probe()
        else:  # called from a running loop (a notebook): asyncio.run refuses it there, a thread of its own
            import concurrent.futures

            with concurrent.futures.ThreadPoolExecutor(1) as pool:
                answer = pool.submit(probe).result()
    except (asyncio.TimeoutError, TimeoutError):
        raise ExecutorError(f"--scheduler {address}: no Dask scheduler answered there within {timeout:g} s") from None
    except Exception as e:  # noqa: BLE001 - TLS without its settings, a UCX without ucx-py, a refused port
        why = " ".join(str(e).split()) or type(e).__name__
        raise ExecutorError(f"--scheduler {address}: cannot reach a Dask scheduler there ({why})") from None
    if not isinstance(answer, dict) or answer.get("type") != "Scheduler":
        raise ExecutorError(f"--scheduler {address}: what answered there is not a Dask scheduler")


def _profiler_on() -> bool:
    """On a worker: does Dask's statistical profiler sample its tasks?"""
    dask = optional.load("dask")

    return bool(dask.config.get("distributed.worker.profile.enabled", True))


def mismatch(worker: str, theirs: dict, mine: dict) -> str:
    return (f"worker {worker} runs robonova {theirs['robonova']} with URDF {theirs['urdf_sha256'][:12]}…, "
            f"this client {mine['robonova']} with {mine['urdf_sha256'][:12]}…: install the same on every worker")


_SEEN: dict = {}  # on a worker: its own versions, computed once


def checked(expected: dict, fn, /, *args, **kwargs):
    """Run ``fn`` on a worker after checking it runs what the client runs (a worker that joined
    the cluster after the client connected was not checked then)."""
    if "mine" not in _SEEN:
        _SEEN["mine"] = worker_versions()
    if _SEEN["mine"] != expected:
        raise ExecutorError(mismatch(_worker_name(), _SEEN["mine"], expected))
    return fn(*args, **kwargs)


def _worker_name() -> str:
    try:
        return str(optional.load("distributed").get_worker().address)
    except (MissingDependency, ValueError):
        return f"{socket.gethostname()} (pid {os.getpid()})"


class DaskExecutor(Executor):
    """``client.get_executor()``: every call checked on its worker (``checked``); closes its
    client when shut down. The scheduler reschedules the calls of a worker that died."""

    def __init__(self, client, versions: dict):
        self.client = client
        self.versions = versions
        self.notes: list[str] = []  # for the user, one line each (stderr)
        self._ex = client.get_executor(pure=False)

    @property
    def workers(self) -> int:
        """The cluster's worker threads now."""
        return max(1, sum(self.client.nthreads().values()))

    def submit(self, fn, /, *args, **kwargs):
        return self._ex.submit(checked, self.versions, fn, *args, **kwargs)

    def shutdown(self, wait=True, *, cancel_futures=False):
        try:
            self._ex.shutdown(wait=wait)
        finally:
            self.client.close()
