"""Points per second of a simulated sweep: one process, two local processes, a 2-worker Dask
LocalCluster; and the Dask path's overhead per point (target <= 5 % of a point's time).

Run by hand:  python bench/cluster.py [--points 6] [--runs 1]

The sweep is the default preset standing (``--steps 0``) over ``step_length``, each point
planned, judged and played ``--runs`` times on the simulated robot (``sweep --simulate-runs``).
Every executor starts warm (robonova imported, the robot loaded in each worker), as a long
sweep is after its first points. The overhead is measured two ways: the wall time of points
that do nothing but carry a real point's arguments (the spec, or a robustness run's table)
through the executor and back, per point and per worker; and the difference between the
cluster's and the local processes' time per point of the real sweep. docs/cluster.md.
"""

from __future__ import annotations

import argparse
import logging
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from robonova.evaluation import executors, sweep
from robonova.parallel import run_all
from robonova.planners import params, plan


def nothing(*args):  # a point that only travels: sent by value to the workers (this is __main__)
    return None


def spec_of(points: int, runs: int) -> sweep.SweepSpec:
    base = params.load_preset("default").replace(steps=0)
    return sweep.SweepSpec(base.as_dict(), (sweep.parse_axis(f"step_length=0.01:0.04:{points}"),),
                           simulate_runs=runs, seed=1)


def timed(spec, executor) -> tuple[float, list[dict]]:
    t0 = time.perf_counter()
    out = sweep.run(spec, executor)
    return time.perf_counter() - t0, sorted(out, key=lambda r: r["point"])


def travel(executor, calls: list, repeats: int = 3) -> float:
    """Wall seconds per call of ``nothing`` with these arguments, the best of ``repeats``."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_all(nothing, calls, executor, lambda *a: None)
        best = min(best, (time.perf_counter() - t0) / len(calls))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=6)
    ap.add_argument("--runs", type=int, default=1, help="simulated runs per point")
    a = ap.parse_args()
    from distributed import LocalCluster

    spec = spec_of(a.points, a.runs)
    sweep._context(None, False)  # warm: the robot loaded here (the forked processes inherit it)
    sweep.evaluate_point(spec_of(1, 0), 0)

    t1, serial = timed(spec, None)
    per_point = t1 / a.points
    ex = executors.local(2)
    t2, local = timed(spec, ex)
    ex.shutdown()
    assert local == serial, "local processes differ from the serial run"

    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster:
        ex = executors.dask(cluster.scheduler_address)
        ex.client.run(sweep._context, None, False)  # warm: robonova imported, the robot loaded
        run_all(sweep.evaluate_point, [(i, (spec_of(2, 0), i)) for i in range(2)], ex, lambda *r: None)
        td, on_dask = timed(spec, ex)
        assert on_dask == serial, "the cluster's results differ from the serial run"
        n = 40
        table = plan.plan(params.load_preset("default").replace(steps=0))
        point_trip = travel(ex, [(i, (spec, i)) for i in range(n)])
        run_trip = travel(ex, [(i, (table, i)) for i in range(n)])
        ex.shutdown()

    print(f"simulated sweep: {a.points} points, {a.runs} simulated run{'s' if a.runs > 1 else ''} each "
          f"(default preset, steps 0), one point {per_point:.2f} s on one core")
    print(f"  1 process               {a.points / t1:6.3f} points/s  ({t1:6.1f} s)")
    print(f"  2 local processes       {a.points / t2:6.3f} points/s  ({t2:6.1f} s, ×{t1 / t2:.2f})")
    print(f"  Dask LocalCluster, 2 w. {a.points / td:6.3f} points/s  ({td:6.1f} s, ×{t1 / td:.2f})")
    # a trip's wall time with 2 workers busy: each costs a worker about 2 × that
    for name, trip in (("sweep point (the spec)", point_trip), ("robustness run (the table)", run_trip)):
        cost = 2 * trip
        print(f"  Dask overhead per {name:<27} {cost * 1000:6.1f} ms = {cost / per_point:6.2%} of a point "
              f"(target <= 5 %)")
    extra = 2 * (td - t2) / a.points
    print(f"  Dask vs local processes, per point of the sweep: {extra * 1000:+.0f} ms = {extra / per_point:+.2%} "
          "(end to end, noisy on two cores)")


if __name__ == "__main__":
    main()
