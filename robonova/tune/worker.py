"""One background thread that runs the latest request: those that arrive while one is being
run coalesce, and every waiting caller gets the result of the latest.

A slider moving sends a request per step; planning one takes tens of milliseconds. The
requests waiting when the thread comes free are one: the thread runs the newest and answers
all of them with it (``Outcome.superseded`` tells the older ones), so the page never queues
behind walks nobody looks at any more (docs/tuner.md, "Coalescing").
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Outcome:
    """What a request got: the latest request's result (or its error), and whether it was
    superseded by a newer one."""

    value: Any = None
    error: BaseException | None = None
    superseded: bool = False
    ran: int = 0  # which request (submission count) was run


class LatestWorker:
    """Runs ``fn(request)`` on one thread for the newest request waiting."""

    def __init__(self, fn: Callable[[Any], Any], name: str = "robonova-tune-worker"):
        self._fn = fn
        self._cond = threading.Condition()
        self._pending: Any = None
        self._waiting: list[tuple[int, Future]] = []
        self._count = 0
        self._closed = False
        self.runs = 0  # requests actually run (for tests and the benchmark)
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, request) -> Future:
        """Queue ``request`` (replacing any that is waiting); the future resolves to an ``Outcome``."""
        fut: Future = Future()
        with self._cond:
            if self._closed:
                raise RuntimeError("the worker is closed")
            self._count += 1
            self._pending = request
            self._waiting.append((self._count, fut))
            self._cond.notify()
        return fut

    def _loop(self) -> None:
        while True:
            with self._cond:
                while not self._waiting and not self._closed:
                    self._cond.wait()
                if self._closed and not self._waiting:
                    return
                request, waiting = self._pending, self._waiting
                self._pending, self._waiting = None, []
            latest = waiting[-1][0]
            try:
                value, error = self._fn(request), None
            except BaseException as e:  # handed to the callers, who turn it into a reply
                value, error = None, e
            self.runs += 1
            for n, fut in waiting:
                fut.set_result(Outcome(value, error, superseded=n != latest, ran=latest))

    def close(self, timeout: float = 5.0) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout)
