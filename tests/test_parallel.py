"""robonova.parallel.run_all on forked processes: a worker that dies while the results of its
neighbours are being handled (a results file written, a progress line) is a retried call or an
error row, never an exception out of the run."""

from __future__ import annotations

import os
import time

from robonova.parallel import Processes, run_all


def dies_at_five(i: int) -> int:
    time.sleep(0.1)
    if i == 5:
        os._exit(1)
    return i


def test_a_worker_dying_while_results_are_handled_is_an_error_row():
    for _ in range(3):  # the race is between the pool breaking and the next submit
        ex = Processes(2)
        out: dict = {}

        def done(key, value, error, out=out):
            out[key] = (value, error)
            time.sleep(0.02)  # a slow results file: the pool breaks while this runs

        try:
            run_all(dies_at_five, [(i, (i,)) for i in range(12)], ex, done, retries=1)
        finally:
            ex.shutdown(wait=False)
        assert sorted(out) == list(range(12))
        assert out[5] == (None, "the worker process died computing it (2 times)")
        assert all(out[i] == (i, None) for i in range(12) if i != 5)
