"""Cold and warm solve times for 2, 4 and 10 steps; ZMP margins before/after; the fastest walk.

Run by hand:  python bench/optimize.py
Cold: a new Optimizer (building the CasADi graph and the IPOPT solver) and a solve from the
parametric walk. Warm: the same Optimizer solving again, started from its last solution
(and, as a harder case, for a 10 % longer step).
Targets (issue 5): under 1 s cold and 100 ms warm for 4 steps; with --objective speed at
least 6 cm/s with a >= 5 mm ZMP margin, within servo speed and bus budget.
"""

from __future__ import annotations

import time

import robonova
from robonova.planners import optimize, params, plan


def main():
    robot = robonova.load(free_flyer=True)
    thesis = params.load_preset("thesis-2016")
    optimize.Optimizer(robot)  # import and first-use costs out of the figures
    for steps in (2, 4, 10):
        p = thesis.replace(steps=steps)
        t0 = time.perf_counter()
        opt = optimize.Optimizer(robot)
        r = opt.solve(p)
        cold = time.perf_counter() - t0
        t0 = time.perf_counter()
        w = opt.solve(p)
        warm = time.perf_counter() - t0
        t0 = time.perf_counter()
        w2 = opt.solve(p.replace(step_length=1.1 * p.step_length))
        warm2 = time.perf_counter() - t0
        print(f"{steps:2d} steps: cold {cold:6.2f} s ({r.iterations} it., IPOPT {r.solve_time:.2f} s) | "
              f"warm {warm * 1000:6.0f} ms ({w.iterations} it.) | warm, step +10 % {warm2 * 1000:6.0f} ms "
              f"({w2.iterations} it.)  [times include the Pinocchio verification]")
    before = plan.plan(thesis.replace(steps=4), robot).summary.min_zmp_margin.value
    after = optimize.Optimizer(robot).solve(thesis.replace(steps=4)).verified["zmp_margin"]
    print(f"thesis-2016, 4 steps: min ZMP margin {before * 1000:+.1f} mm before, {after * 1000:+.1f} mm after (verified)")
    p = thesis.replace(steps=6)
    r = optimize.Optimizer(robot).solve(p, objective="speed")
    q = r.params
    speed = (q.steps + 1) * q.step_length / ((q.steps + 2) * q.step_time)
    s = r.table.meta["summary"]
    print(f"--objective speed, 6 steps: {speed * 100:.1f} cm/s (step {q.step_length * 100:.1f} cm in {q.step_time:.3f} s, "
          f"double support {q.double_support_time:.3f} s), verified ZMP margin {r.verified['zmp_margin'] * 1000:.1f} mm, "
          f"peak joint speed {r.verified['peak_joint_speed']:.2f} of {robot.velocity_limit[0]:.2f} rad/s, bus "
          f"{s['bus']['commands_per_s_needed']:.0f} of {s['bus']['commands_per_s_available']:.1f} commands/s "
          f"(thesis: 3.0 cm/s)")


if __name__ == "__main__":
    main()
