"""Sweep a grid of gait parameters, write the results as CSV and plot them as a heat map of
the smallest ZMP margin; draw the best walk of the grid.

    python examples/sweep_and_plot.py [OUT_DIR]      # default: the current directory

The same as ``robonova sweep --param step_length=0.02:0.04:3 --param body_height=0.17:0.19:3
-o sweep.csv`` then ``robonova plot sweep.csv``; here through the Python API, one point after
another (``robonova.sweeps.executors`` runs them in processes or on a Dask cluster).
"""

import csv
import sys
from pathlib import Path

from robonova import load
from robonova import table as gait_table
from robonova.figures import plot_file, plot_gait
from robonova.planners import params, plan
from robonova.sweeps import sweep

out = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
out.mkdir(parents=True, exist_ok=True)
base = params.load_preset("default").replace(steps=2)
spec = sweep.SweepSpec(base.as_dict(), (sweep.parse_axis("step_length=0.02:0.04:3"),
                                        sweep.parse_axis("body_height=0.17:0.19:3")))
results = sorted(sweep.run(spec), key=lambda r: r.point)  # planned and checked, point by point
with open(out / "sweep.csv", "w", newline="", encoding="utf-8") as f:
    w = csv.writer(f, lineterminator="\n")
    w.writerow(sweep.header(spec))
    w.writerows(sweep.csv_row(spec, r) for r in results)
counts = sweep.counts(results)
print(f"{spec.size} points: {counts['pass']} pass, {counts['fail']} fail, {counts['error']} not planned")
for r in results:
    m = r.margins or {}
    print(f"  L_p = {r.params['step_length']:.3f} m, h = {r.params['body_height']:.3f} m: {r.status.value:11s} "
          f"ZMP margin {m.get('zmp', float('nan')) * 1000:5.1f} mm, torque ratio {m.get('peak_torque_ratio', float('nan')):.3f}")
plot_file(out / "sweep.csv", out / "sweep.png", margin="zmp")

planned = [r for r in results if r.status.planned]
best = max(planned, key=lambda r: r.margins["zmp"])
robot = load(free_flyer=True)
table = plan.plan(base.replace(**best.params), robot, preset="default")
gait_table.write(table, out / "best.csv")
plot_gait(table, out / "best.png", robot, title=f"the grid's largest ZMP margin: {best.params}")
print(f"best: {best.params}, ZMP margin {best.margins['zmp'] * 1000:.1f} mm")
print(f"wrote sweep.csv, sweep.png, best.csv (and .json) and best.png in {out}")
