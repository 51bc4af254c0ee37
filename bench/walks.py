"""Do the shipped walks stand up? The planner's verdict (`robonova check`) against the
simulator's (`robonova simulate`, nominal and under drawn conditions), for every shipped preset
and `plan --optimize` of every preset under every objective at 2, 4 and 6 steps.

Run by hand:  python bench/walks.py [--runs 100] [--jobs 2] [--seed 1] [--markdown] [--only presets|optimized]
                                   [--objective speed ...] [--preset default ...]
Each line: check (the defaults, torque included), the nominal simulation (walked, feet flat,
distance), the share of --runs robustness runs that walked (and with feet flat), and the walk's
speed and peak torque ratio. Then the fastest optimised walk that walked in >= 95 % of the runs.
tests/test_walks.py runs a short version (two runs per walk) in CI.
"""

from __future__ import annotations

import argparse
import time

import robonova
from robonova.errors import RobonovaError
from robonova.planners import optimize, params, plan
from robonova.sim import simulate
from robonova.sim.robust import run_many
from robonova.verdict.check import Thresholds, judge
from robonova.verdict.summary import evaluate

OBJECTIVES = ("margin", "speed", "effort")
STEPS = (2, 4, 6)


def judge_walk(robot, table, runs: int, seed: int, jobs: int) -> dict:
    """check, nominal simulation and robustness runs of ``table``."""
    report = judge(evaluate(robot, table), Thresholds())
    nominal = simulate(table)
    robust = run_many(table, runs, seed, jobs=jobs) if runs else None
    s = table.summary
    return {"check": report.ok, "failed": report.failed_checks(), "walked": nominal.walked,
            "flat": nominal.feet_flat, "distance": nominal.distance, "planned": nominal.planned_distance,
            "robust": robust.share_walked if robust else None, "robust_flat": robust.share_flat if robust else None,
            "speed": s.distance / s.duration, "torque": s.peak_torque_ratio.ratio, "zmp": s.min_zmp_margin.value,
            "step_length": float(table.meta["parameters"]["step_length"]),
            "step_time": float(table.meta["parameters"]["step_time"])}


def walks(robot, presets: bool = True, optimized: bool = True, objectives=OBJECTIVES, names=None):
    """(label, table or error) of every walk of the matrix, as `robonova plan` makes them: every
    shipped preset, and `plan --optimize` of each of ``names`` (default: every preset) under each
    of ``objectives``."""
    opt = optimize.Optimizer(robot) if optimized else None
    for name in sorted(params.presets()):
        if presets:
            yield f"{name}", plan.plan(params.load_preset(name), robot, preset=name)
        for objective in objectives if optimized and (names is None or name in names) else ():
            for steps in STEPS:
                label = f"{name} --optimize {objective} {steps} steps"
                try:
                    yield label, opt.solve(params.load_preset(name).replace(steps=steps), objective, warm=False).table
                except RobonovaError as e:
                    yield label, e


def line(label, r, markdown: bool) -> str:
    check = "PASS" if r["check"] else "FAIL " + ",".join(r["failed"])
    sim = f"{'walks' if r['walked'] else 'FALLS'}{', flat' if r['flat'] else ', edge'}"
    robust = "" if r["robust"] is None else f"{r['robust']:.0%} ({r['robust_flat']:.0%} flat)"
    if markdown:
        return (f"| {label} | {check} | {sim} | {r['distance'] * 100:.1f} / {r['planned'] * 100:.1f} cm | {robust} | "
                f"{r['speed'] * 100:.1f} cm/s | {r['torque']:.2f} |")
    return (f"{label:38s} check {check:12s} sim {sim:12s} {r['distance'] * 100:5.1f}/{r['planned'] * 100:5.1f} cm "
            f"robust {robust:16s} {r['speed'] * 100:4.1f} cm/s torque {r['torque']:.2f} zmp {r['zmp'] * 1000:4.1f} mm")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--only", choices=("presets", "optimized"), help="one half of the matrix")
    ap.add_argument("--objective", action="append", choices=OBJECTIVES,
                    help="the optimised walks of this objective only (repeat it; default: every objective)")
    ap.add_argument("--preset", action="append", choices=sorted(params.presets()),
                    help="optimise from this preset only (repeat it; default: every preset)")
    a = ap.parse_args()
    robot = robonova.load(free_flyer=True)
    if a.markdown:
        print("| walk | check | simulated | distance | robust | speed | peak torque |\n|---|---|---|---|---|---|---|")
    results = {}
    t0 = time.perf_counter()
    for label, table in walks(robot, a.only != "optimized", a.only != "presets", tuple(a.objective or OBJECTIVES),
                              a.preset):
        if isinstance(table, Exception):
            print(f"{label}: not planned ({table})", flush=True)
            continue
        results[label] = r = judge_walk(robot, table, a.runs, a.seed, a.jobs)
        print(line(label, r, a.markdown), flush=True)
    robust = {k: r for k, r in results.items() if "--optimize" in k and r["check"] and r["walked"] and r["flat"]
              and (r["robust"] or 0) >= 0.95}
    if robust:
        k = max(robust, key=lambda k: robust[k]["speed"])
        r = robust[k]
        print(f"\nfastest walk in >= 95 % of {a.runs} runs: {k}: {r['speed'] * 100:.1f} cm/s (step {r['step_length'] * 100:.1f} "
              f"cm in {r['step_time']:.2f} s), peak torque ratio {r['torque']:.2f}, simulated {r['distance'] * 100:.1f} of "
              f"{r['planned'] * 100:.1f} cm, robust {r['robust']:.0%} [target >= 6 cm/s]")
    print(f"({len(results)} walks in {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
