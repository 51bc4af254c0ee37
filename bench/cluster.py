"""Points per second of a simulated sweep: one process, two local processes, a 2-worker Dask
LocalCluster; and the Dask path's overhead per point (target <= 5 % of a point's time).

Run by hand:  python bench/cluster.py [--points 8] [--runs 1]

The sweep is the default preset standing (``--steps 0``) over ``step_length``, each point
planned, judged and played ``--runs`` times on the simulated robot (``sweep --simulate-runs``).
Every executor starts warm (robonova and MuJoCo imported, the robot loaded in each worker), as
a long sweep is after its first points; the cluster runs once with Dask's defaults and once
with its statistical profiler off. The overhead is measured two ways: the wall time of points
that do nothing but carry a real point's arguments (the spec, or a robustness run's table)
through the executor and back; and the CPU time a worker process spends on a point against
this process's (what the worker's own threads add). docs/cluster.md.
"""

from __future__ import annotations

import argparse
import logging
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from robonova.parallel import run_all
from robonova.planners import params, plan
from robonova.sweeps import executors, sweep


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


def cpu_of_point(spec, i) -> float:
    """CPU seconds of this process (all its threads) while it computes point ``i``."""
    c0 = time.process_time()
    sweep.evaluate_point(spec, i)
    return time.process_time() - c0


def on_cluster(spec, warm, serial, profile: bool) -> dict:
    """The sweep on a 2-worker LocalCluster (Dask's statistical profiler on or off)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.worker.profile.enabled": profile}), \
            LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=":0",
                         silence_logs=logging.ERROR) as cluster:
        ex = executors.dask(cluster.scheduler_address)
        ex.client.run(sweep.evaluate_point, warm, 0)  # warm: robonova, MuJoCo and the robot on every worker
        wall, got = timed(spec, ex)
        assert got == serial, "the cluster's results differ from the serial run"
        cpu: list[float] = []
        run_all(cpu_of_point, [(i, (spec, i)) for i in range(spec.size)], ex, lambda k, v, e: cpu.append(v))
        out = {"wall": wall, "cpu": sum(cpu) / len(cpu)}
        if profile:
            table = plan.plan(params.load_preset("default").replace(steps=0))
            out["point_trip"] = travel(ex, [(i, (spec, i)) for i in range(40)])
            out["run_trip"] = travel(ex, [(i, (table, i)) for i in range(40)])
        ex.shutdown()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=8)
    ap.add_argument("--runs", type=int, default=1, help="simulated runs per point")
    a = ap.parse_args()

    load0 = os.getloadavg()[0]
    spec = spec_of(a.points, a.runs)
    warm = spec_of(1, 1)
    sweep.evaluate_point(warm, 0)  # warm: robonova, MuJoCo, the robot loaded here (forked processes inherit them)

    t1, serial = timed(spec, None)
    per_point = t1 / a.points
    cpu_here = sum(cpu_of_point(spec, i) for i in range(a.points)) / a.points
    ex = executors.local(2)
    t2, local = timed(spec, ex)
    ex.shutdown()
    assert local == serial, "local processes differ from the serial run"
    on = on_cluster(spec, warm, serial, profile=True)
    off = on_cluster(spec, warm, serial, profile=False)

    load = os.getloadavg()[0]
    print(f"machine: {os.cpu_count()} CPUs, load average {load0:.1f} before, {load:.1f} after (figures with a load "
          "above the CPU count are shared with other work)")
    print(f"simulated sweep: {a.points} points, {a.runs} simulated run{'s' if a.runs > 1 else ''} each "
          f"(default preset, steps 0), one point {per_point:.2f} s on one core ({cpu_here:.2f} s CPU)")
    rows = [("1 process", t1), ("2 local processes", t2), ("Dask LocalCluster, 2 workers (Dask's default)", on["wall"]),
            ("Dask LocalCluster, 2 workers, profiler off", off["wall"])]
    for name, t in rows:
        print(f"  {name:<46} {a.points / t:6.3f} points/s  ({t:6.1f} s, ×{t1 / t:.2f})")
    print("Dask overhead per point (target <= 5 % of a point's time):")
    # a trip's wall time with both workers busy: each trip costs a worker about twice that
    for name, trip in (("a sweep point (the spec)", on["point_trip"]), ("a robustness run (the table)", on["run_trip"])):
        print(f"  sending {name:<30} and its result back: {2 * trip * 1000:6.1f} ms = {2 * trip / per_point:6.2%}")
    for name, r in (("Dask's default, its profiler sampling every 10 ms", on), ("profiler off", off)):
        print(f"  a worker's CPU per point, {name:<50} {r['cpu']:.2f} s = {r['cpu'] / cpu_here - 1:+6.1%} "
              "of this process's")


if __name__ == "__main__":
    main()
