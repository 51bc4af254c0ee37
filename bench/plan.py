"""Time to plan 4, 10 and 40 steps; the thesis preset's minimum ZMP margin.

Run by hand:  python bench/plan.py
Target (issue 3): a 10-step plan well under a second here.
"""

from __future__ import annotations

import time

import robonova
from robonova.planners import params, plan


def main():
    robot = robonova.load(free_flyer=True)
    thesis = params.load_preset("thesis-2016")
    plan.plan(thesis, robot)  # warm up
    for steps in (4, 10, 40):
        p = thesis.replace(steps=steps)
        reps = 5 if steps < 40 else 2
        t0 = time.perf_counter()
        for _ in range(reps):
            table = plan.plan(p, robot)
        dt = (time.perf_counter() - t0) / reps
        print(f"{steps:3d} steps: {len(table):5d} samples, {p.duration:5.1f} s walk, planned in {dt * 1000:7.1f} ms")
    for name in ("thesis-2016", "default"):
        s = plan.plan(params.load_preset(name), robot).meta["summary"]
        z = s["min_zmp_margin"]
        print(f"preset {name:<12}: min ZMP margin {z['value'] * 1000:+6.1f} mm at t = {z['t']:.3f} s")


if __name__ == "__main__":
    main()
