"""Plan the default walk, optimise it (the largest ZMP margin, or the objective you name), and
write both gait tables (CSV + JSON sidecar) and a figure of the optimised walk.

    python examples/plan_and_optimize.py [OBJECTIVE [OUT_DIR]]   # margin (default), speed or effort

The optimiser compiles its model to C on first use (about 2 minutes, cached in
~/.cache/robonova); ``ROBONOVA_COMPILE=0`` runs it interpreted instead (a few seconds more a
solve). Then check and send the result: ``robonova check optimized.csv``,
``robonova send optimized.csv --dry-run``.
"""

import sys
import time
from pathlib import Path

import numpy as np

from robonova import load
from robonova import table as gait_table
from robonova.dynamics.torque import torque_profile_from_table
from robonova.figures import plot_gait
from robonova.joints import NAMES
from robonova.planners import optimize, params, plan

objective = sys.argv[1] if len(sys.argv) > 1 else "margin"
out = Path(sys.argv[2] if len(sys.argv) > 2 else ".")
out.mkdir(parents=True, exist_ok=True)
robot = load(free_flyer=True)  # the shipped URDF, with a floating base (the walk's torso)
legs = [j for j, name in enumerate(NAMES) if any(k in name for k in ("hip", "knee", "ankle"))]


def effort(table) -> float:
    """The torque effort (what --objective effort minimises): the mean squared torque ratio
    (tau / stall torque)^2 of the leg joints, here with the full multibody torques."""
    tp = torque_profile_from_table(robot, table)
    return float(np.mean((tp.tau[:, legs] / tp.stall) ** 2))


p = params.load_preset("default").replace(steps=2)  # the default walk, two full steps
tables = {"planned": plan.plan(p, robot, preset="default")}
t0 = time.monotonic()
result = optimize.Optimizer(robot).solve(p, objective=objective)  # verified with Pinocchio, or it raises
active = ", ".join(str(a) for a in result.active) or "none"  # each: the constraint, its joint, its time
print(f"{objective}: {result.status} in {time.monotonic() - t0:.1f} s; active: {active}")
tables["optimized"] = result.table.with_meta(preset="default")

print(f"{'walk':9s} {'ZMP margin':>10s} {'torque ratio':>12s} {'effort':>7s}  body_height  double_support_time")
for name, table in tables.items():
    gait_table.write(table, out / f"{name}.csv")  # and its .json sidecar
    s, q = table.summary, table.meta["parameters"]
    print(f"{name:9s} {s.min_zmp_margin.value * 1000:7.1f} mm {s.peak_torque_ratio.ratio:12.3f} {effort(table):7.4f}"
          f"  {q['body_height']:.4f} m     {q['double_support_time']:.3f} s")
plot_gait(tables["optimized"], out / "optimized.png", robot, title=f"optimised: {objective}")
print(f"wrote planned.csv, optimized.csv (and their .json) and optimized.png in {out}")
