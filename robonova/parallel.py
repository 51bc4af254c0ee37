"""Many independent calls on a ``concurrent.futures.Executor``, surviving a worker that dies.

``run_all(fn, calls, executor, on_done)`` submits ``fn(*args)`` for every ``(key, args)`` of
``calls`` and hands each outcome to ``on_done(key, value, error)`` as it finishes (``error``
a one-line string, ``value`` None then). A call that raises is reported, not retried (it would
raise again). A local worker process that dies (killed, out of memory, a crash in native code)
breaks a ``ProcessPoolExecutor`` and every call in flight with it: ``Processes`` is a pool that
restarts, and ``run_all`` then re-runs the calls that were in flight *one at a time*, so the
one that kills its worker is told apart from those that were only beside it; it is retried
``retries`` times before it is reported. A Dask cluster reschedules the work of a dead worker
itself (and raises ``KilledWorker`` for a task that killed too many), so its executor needs
none of this. docs/cluster.md.

``Progress`` prints the one-line progress of such a run on stderr: done, failed, rate, time left.
"""

from __future__ import annotations

import multiprocessing
import sys
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, BrokenExecutor, Executor, Future, ProcessPoolExecutor, wait
from typing import Any

#: times a call whose worker process died (alone) is run again before it is reported
RETRIES = 2


class Processes(Executor):
    """``jobs`` forked processes of this machine (``ProcessPoolExecutor``), restartable after
    one of them died."""

    def __init__(self, jobs: int):
        self.jobs = int(jobs)
        self.restarts = 0
        self._pool = self._new()

    def _new(self) -> ProcessPoolExecutor:
        mp = multiprocessing.get_context("fork" if sys.platform != "win32" else "spawn")
        return ProcessPoolExecutor(self.jobs, mp_context=mp)

    @property
    def workers(self) -> int:
        return self.jobs

    @property
    def window(self) -> int:
        """Calls kept in flight: enough to keep every process busy, few to re-run after a death."""
        return 2 * self.jobs

    def submit(self, fn, /, *args, **kwargs) -> Future:
        return self._pool.submit(fn, *args, **kwargs)

    def restart(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new()
        self.restarts += 1

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        self._pool.shutdown(wait=wait, cancel_futures=cancel_futures)


def describe(e: BaseException) -> str:
    """An exception on one line: ``Type: message``."""
    text = " ".join(str(e).split())
    return f"{type(e).__name__}: {text}" if text else type(e).__name__


def run_all(fn: Callable, calls: Iterable[tuple[Any, tuple]], executor: Executor | None,
            on_done: Callable[[Any, Any, str | None], None], retries: int = RETRIES) -> None:
    """Every ``fn(*args)`` of ``calls`` (``(key, args)`` pairs); see the module docstring.
    Without an executor the calls run here, one after another, in order."""
    if executor is None:
        for key, args in calls:
            try:
                value = fn(*args)
            except Exception as e:  # noqa: BLE001 - one call's failure is its own outcome
                on_done(key, None, describe(e))
            else:
                on_done(key, value, None)
        return
    todo = deque(calls)
    restartable = callable(getattr(executor, "restart", None))
    window = int(getattr(executor, "window", 0) or len(todo) or 1)
    suspects: deque = deque()  # in flight when a worker died: each re-run alone
    deaths: Counter = Counter()
    running: dict[Future, tuple[Any, tuple]] = {}
    alone = False

    def submit(queue: deque) -> bool:
        """Submit the head of ``queue``; False (it stays at the head) when the pool is already
        broken: a worker died after the last wait, and the pool refuses new calls."""
        key, args = queue.popleft()
        try:
            running[executor.submit(fn, *args)] = (key, args)
        except BrokenExecutor:
            if not restartable:
                raise
            queue.appendleft((key, args))
            return False
        return True

    while todo or suspects or running:
        refused = False
        if suspects and not running:
            alone = True
            refused = not submit(suspects)
        elif not suspects:
            alone = False
            while todo and len(running) < window and not refused:
                refused = not submit(todo)
        finished, _ = wait(running, return_when=FIRST_COMPLETED) if running else (set(), set())
        broken = refused
        for f in finished:
            key, args = running.pop(f)
            err = f.exception()
            if err is None:
                on_done(key, f.result(), None)
            elif isinstance(err, BrokenExecutor) and restartable:
                broken = True
                if alone:
                    deaths[key] += 1
                    if deaths[key] > retries:
                        on_done(key, None, f"the worker process died computing it ({deaths[key]} times)")
                        continue
                suspects.append((key, args))
            else:
                on_done(key, None, describe(err))
        if broken:
            # every other call in flight fails with the pool, or finished before it broke
            for f in list(running):
                key, args = running.pop(f)
                err = f.exception()
                if err is None:
                    on_done(key, f.result(), None)
                elif isinstance(err, BrokenExecutor):
                    suspects.append((key, args))
                else:
                    on_done(key, None, describe(err))
            executor.restart()  # type: ignore[attr-defined]


class Progress:
    """``sweep: 12/35 points done (8 pass, 3 fail, 1 error), 0.85 points/s, about 27 s left``
    on stderr, about every 5 % of the run, at least every ``interval`` seconds, and at the end."""

    def __init__(self, label: str, total: int, unit: str, file=None, interval: float = 10.0):
        self.label, self.total, self.unit = label, int(total), unit
        self.file = file if file is not None else sys.stderr
        self.interval = interval
        self.done = 0
        self.counts: Counter = Counter()
        self.start = self._last = time.monotonic()
        self._every = max(1, self.total // 20)

    def add(self, kind: str) -> None:
        """One more finished, of ``kind`` (``pass``, ``walked``, ``failed``, …)."""
        self.done += 1
        self.counts[kind] += 1
        now = time.monotonic()
        if self.done % self._every == 0 or self.done == self.total or now - self._last >= self.interval:
            self._last = now
            print(self.line(now), file=self.file, flush=True)

    def rate(self, now: float | None = None) -> float:
        dt = (time.monotonic() if now is None else now) - self.start
        return self.done / dt if dt > 0 else 0.0

    def line(self, now: float | None = None) -> str:
        now = time.monotonic() if now is None else now
        rate = self.rate(now)
        if self.done < self.total:
            left = (self.total - self.done) / rate if rate > 0 else float("inf")
            when = f"about {duration(left)} left"
        else:
            when = f"{duration(now - self.start)} in all"
        kinds = ", ".join(f"{n} {k}" for k, n in self.counts.items())
        return f"{self.label}: {self.done}/{self.total} {self.unit} done ({kinds}), {rate:.3g} {self.unit}/s, {when}"


def duration(s: float) -> str:
    if s != s or s == float("inf"):
        return "? s"
    return f"{s:.0f} s" if s < 120 else f"{s / 60:.0f} min" if s < 7200 else f"{s / 3600:.1f} h"


__all__ = ["RETRIES", "Processes", "Progress", "describe", "duration", "run_all"]
