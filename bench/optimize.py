"""The optimiser's speed, as ratios measured in one run (issue: compiled model, warm re-solves).

Run by hand:  python bench/optimize.py [--runs 5]

Prints, for the thesis's walk (4 steps) and the default preset:
- whole process: `robonova plan --optimize` over `robonova plan` of the same walk (cache warm;
  target <= 2x), CPU and wall medians of alternating runs;
- in process: a warm re-solve (same walk; and after a 10 % step change) over the parametric
  plan (target <= 3x), and a cold solve (a new Optimizer, cache warm; target <= 0.5 s);
- the compiled graph against CasADi's interpreter (cold solves, same result).
CPU time is quoted beside wall time: on a shared machine the wall clock measures the others.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import robonova
from robonova.planners import codegen, optimize, params, plan


def cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def whole_process(args_a, args_b, runs):
    """Medians (cpu, wall) of commands a and b, run alternately."""
    a, b = [], []
    for _ in range(runs + 1):  # the first pair warms the disk cache
        for cmd, out in ((args_a, a), (args_b, b)):
            c0, w0 = cpu_children(), time.perf_counter()
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            out.append((cpu_children() - c0, time.perf_counter() - w0))
    a, b = a[1:], b[1:]
    return [tuple(statistics.median(x[k] for x in v) for k in (0, 1)) for v in (a, b)]


def timed(fn, runs):
    """Medians (cpu, wall) of fn() over runs calls."""
    cpu, wall = [], []
    for _ in range(runs):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(cpu), statistics.median(wall)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    n = ap.parse_args().runs
    robot = robonova.load(free_flyer=True)
    t0 = time.perf_counter()
    optimize.Optimizer(robot).prepare(params.load_preset("default"))  # compiles on the first run
    print(f"compiled model: cache {codegen.cache_dir()} (ready in {time.perf_counter() - t0:.1f} s); "
          f"compiler {codegen.compiler()}")
    for entry in sorted(codegen.cache_dir().glob("*/entry.json")):
        record = json.loads(entry.read_text())
        print(f"  {record['function']:18s} compiled in {record['compile_s']:6.1f} s, "
              f"{(entry.parent / 'lib.so').stat().st_size / 1e6:.2f} MB")
    exe = [sys.executable, "-m", "robonova"]
    with tempfile.TemporaryDirectory() as tmp:
        for preset in ("thesis-2016", "default"):
            p = params.load_preset(preset).replace(steps=4)
            out = os.path.join(tmp, "walk.csv")
            common = ["plan", "--preset", preset, "--steps", "4", "-o", out]
            (ca, wa), (cb, wb) = whole_process(exe + common + ["--optimize"], exe + common, n)
            print(f"\n{preset}, 4 steps")
            print(f"  whole process: plan --optimize {ca:.2f} s cpu ({wa:.2f} s wall), plan {cb:.2f} s cpu "
                  f"({wb:.2f} s wall): {ca / cb:.2f}x cpu, {wa / wb:.2f}x wall   [target <= 2x]")
            plan.plan(p, robot)
            c_plan, w_plan = timed(lambda p=p: plan.plan(p, robot), 3 * n)
            opt = optimize.Optimizer(robot)
            first = opt.solve(p)
            c_warm, w_warm = timed(lambda p=p, opt=opt: opt.solve(p), 2 * n)
            lengths = iter([1.1 * p.step_length, p.step_length] * n)
            c_step, w_step = timed(lambda p=p, opt=opt, s=lengths: opt.solve(p.replace(step_length=next(s))), n)
            c_cold, w_cold = timed(lambda p=p: optimize.Optimizer(robot).solve(p), max(2, n // 2))
            print(f"  in process: parametric plan {c_plan * 1000:.0f} ms cpu ({w_plan * 1000:.0f} ms wall)")
            print(f"    warm re-solve      {c_warm * 1000:5.0f} ms cpu = {c_warm / c_plan:.2f}x plan "
                  f"({w_warm / w_plan:.2f}x wall)   [target <= 3x]")
            print(f"    warm, step +-10 %  {c_step * 1000:5.0f} ms cpu = {c_step / c_plan:.2f}x plan "
                  f"({w_step / w_plan:.2f}x wall)")
            print(f"    cold (new Optimizer, cache warm) {c_cold:.2f} s cpu ({w_cold:.2f} s wall), "
                  f"{first.iterations} iterations   [target <= 0.5 s]")
            c_int, _ = timed(lambda p=p: optimize.Optimizer(robot, compile=False).solve(p), 1)
            slow = optimize.Optimizer(robot, compile=False).solve(p)
            same = max(abs(getattr(slow.verified, k).value - getattr(first.verified, k).value)
                       for k in ("min_zmp_margin", "peak_torque_ratio"))
            print(f"    interpreted cold {c_int:.2f} s cpu: the compiled graph is {c_int / c_cold:.1f}x faster; "
                  f"verified margins differ by {same:.1e}")


if __name__ == "__main__":
    main()
