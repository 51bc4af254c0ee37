"""Time to plan 4, 10 and 40 steps; the thesis walk against PlaCo's walk pattern generator;
the thesis preset's minimum ZMP margin.

Run by hand:  python bench/plan.py [--repeats N] [--placo-python PYTHON]
Targets: a 10-step plan well under a second (issue 3); a plan of the thesis walk (4 steps,
25 ms samples; torques, targets and summary included) in at most a quarter of PlaCo's pattern
generator's time on the same walk at the same sampling (issue 19).

PlaCo (``pip install placo``, an optional bench dependency, not a test one) pins its own
Pinocchio: installed beside robonova it is timed in this process; installed in another
environment, ``--placo-python`` (or ``ROBONOVA_PLACO_PYTHON``) names that environment's python
and bench/placo_walk.py runs there, one plan per request. The two are timed side by side
(interleaved repeats, each timed in its own process with ``time.perf_counter``; medians).
What PlaCo is given and what is timed: bench/placo_walk.py.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import robonova
from robonova.planners import params, plan
from robonova.robot import kk

HERE = Path(__file__).resolve().parent


def placo_walk(p, table, robot) -> dict:
    """The walk PlaCo is asked to plan: robonova's step length, step time, double support,
    steps, sample period, feet spacing, foot height, sole size and mean CoM height."""
    rect = robot.sole_rectangle("left")
    return {"step_length": p.step_length, "step_time": p.step_time, "double_support_time": p.double_support_time,
            "steps": p.steps, "sample_period": p.sample_period, "hip_half_width": p.hip_half_width,
            "foot_height": p.foot_height, "com_height": float(table.com[:, 2].mean()),
            "foot_length": float(np.ptp(rect[:, 0])), "foot_width": float(np.ptp(rect[:, 1]))}


class InProcess:
    def __init__(self, walk: dict):
        sys.path.insert(0, str(HERE))
        import placo_walk as pw

        self.walk = pw.Walk(str(robonova.URDF_PATH), walk)
        self.info = self.walk.describe()

    def time_one(self) -> tuple[float, float]:
        return self.walk.time_one()

    def close(self):
        pass


class Worker:
    """bench/placo_walk.py in another python: one plan per line written, its time read back."""

    def __init__(self, python: str, walk: dict):
        self.proc = subprocess.Popen([python, str(HERE / "placo_walk.py"), str(robonova.URDF_PATH), json.dumps(walk)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"{python} bench/placo_walk.py exited with {self.proc.wait()} before planning")
        self.info = json.loads(line)

    def time_one(self) -> tuple[float, float]:
        self.proc.stdin.write("plan\n")
        self.proc.stdin.flush()
        wall, cpu = json.loads(self.proc.stdout.readline())
        return wall, cpu

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def placo_runner(python: str | None, walk: dict):
    """PlaCo in this process, else in ``python``; None (and why) when neither works."""
    try:
        return InProcess(walk), None
    except ImportError as e:
        why = f"placo is not importable here ({e})"
    except Exception as e:  # PlaCo's own errors (its URDF loader, its QP) are RuntimeErrors
        return None, f"PlaCo failed here: {type(e).__name__}: {e}"
    if not python:
        return None, why + "; pip install placo, or --placo-python PYTHON of an environment that has it"
    try:
        return Worker(python, walk), None
    except Exception as e:
        return None, f"PlaCo failed in {python}: {type(e).__name__}: {e}"


def versus_placo(robot, repeats: int, python: str | None):
    thesis = params.load_preset("thesis-2016").replace(steps=4)
    table = plan.plan(thesis, robot)  # warm up
    runner, why = placo_runner(python, placo_walk(thesis, table, robot))
    ours, theirs = [], []
    for _ in range(repeats):
        # the K-K chains a plan remembers would serve the next plan of the same walk: forgotten, so
        # that each repeat plans the walk as its first plan does (the torques' and checks' FK included)
        kk._remembered.cache_clear()
        t0, c0 = time.perf_counter(), time.process_time()
        plan.plan(thesis, robot)
        ours.append((time.perf_counter() - t0, time.process_time() - c0))
        if runner is not None:
            theirs.append(runner.time_one())
    ms, cpu = (statistics.median(x) * 1000 for x in zip(*ours))
    print(f"thesis-2016, 4 steps, {thesis.sample_period * 1000:.0f} ms samples ({len(table)} samples, {thesis.duration:.1f} s):"
          f" robonova plans it (torques, targets, summary) in {ms:.1f} ms ({cpu:.1f} ms CPU; medians of {repeats})")
    if runner is None:
        print(f"PlaCo: not measured: {why}")
        return
    runner.close()
    pm, pcpu = (statistics.median(x) * 1000 for x in zip(*theirs))
    info = runner.info
    print(f"PlaCo's walk pattern generator, the same steps at the same sampling ({info['samples']} samples, "
          f"{info['duration']:.1f} s): {pm:.1f} ms ({pcpu:.1f} ms CPU; medians of {repeats}, interleaved)")
    print(f"ratio robonova / PlaCo: {ms / pm:.2f} wall-clock, {cpu / pcpu:.2f} CPU (target <= 0.25)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=41, help="interleaved repeats of the PlaCo comparison (default 41)")
    ap.add_argument("--placo-python", default=os.environ.get("ROBONOVA_PLACO_PYTHON"),
                    help="the python of an environment with PlaCo, when this one has none (default: $ROBONOVA_PLACO_PYTHON)")
    args = ap.parse_args(argv)
    robot = robonova.load(free_flyer=True)
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs")
    versus_placo(robot, args.repeats, args.placo_python)
    thesis = params.load_preset("thesis-2016")
    for steps in (4, 10, 40):
        p = thesis.replace(steps=steps)
        reps = 11 if steps < 40 else 3
        times = []
        for _ in range(reps):
            kk._remembered.cache_clear()  # each repeat as a first plan (versus_placo)
            t0 = time.perf_counter()
            table = plan.plan(p, robot)
            times.append(time.perf_counter() - t0)
        dt = statistics.median(times)
        print(f"{steps:3d} steps: {len(table):5d} samples, {p.duration:5.1f} s walk, planned in {dt * 1000:7.1f} ms "
              f"(median of {reps})")
    for name in ("thesis-2016", "default"):
        s = plan.plan(params.load_preset(name), robot).summary
        z = s.min_zmp_margin
        print(f"preset {name:<12}: min ZMP margin {z.value * 1000:+6.1f} mm at t = {z.t:.3f} s")
    print(f"load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
