"""Speed of the vectorised margins (``robonova check``): samples per second on one core.

Run by hand:  python bench/check.py
Target (issue 7): at least 1e5 samples/s. Measured on gait-table samples (a long walk's
joint trajectories, arms and head held as a walk holds them) and, for reference, on random
configurations where every limb moves.
"""

from __future__ import annotations

import time

import numpy as np

import robonova
from robonova import margins
from robonova.planners import params, plan
from robonova.verdict.summary import evaluate


def rate(fn, n, reps=3):
    fn()
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return n * reps / (time.perf_counter() - t0)


def main():
    robot = robonova.load()
    p = params.load_preset("thesis-2016").replace(steps=100, sample_period=0.005)
    table = plan.plan(p)
    q = np.tile(table.joints, (max(1, 100_000 // len(table)), 1))[:100_000]
    n = len(q)
    r = rate(lambda: margins.margins(q, robot.lower, robot.upper), n)
    print(f"margins, gait samples      : {r:10.0f} samples/s  ({n} samples: joint limits + 4 limbs' singular values)")
    qr = np.random.default_rng(0).uniform(-1, 1, (n, 18))
    r = rate(lambda: margins.margins(qr, robot.lower, robot.upper), n)
    print(f"margins, random (all move) : {r:10.0f} samples/s")
    r = rate(lambda: evaluate(robot, table), len(table))
    print(f"full evaluation of a table : {r:10.0f} samples/s  ({len(table)} samples: + ZMP polygon margin, "
          "explanations, FK check, speeds)")


if __name__ == "__main__":
    main()
