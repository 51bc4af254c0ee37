"""Fast walks judged by the simulator: the speed frontier of the optimiser (docs/optimizer.md,
"Fast walks judged by the simulator").

For each step count and each setting of the optimiser's proxies (ZMP floor, stance-ankle share
of the stall torque, swing clearance), `--objective speed` plans a walk; `robonova check`'s
verdict (the full RNEA, torque ratio 0.8) and the simulator's (the nominal run as `send`
streams it and --runs drawn runs) judge it. Prints one line per walk, the fastest that passes
per step count (check, nominal walked with flat feet, >= --min-walked of the drawn runs), and
with --plot a figure of speed against the drawn runs' walked and flat shares.

Run by hand:  nice -n 10 python bench/fast.py [--runs 10] [--steps 2 4 6] [--plot docs/fast-frontier.png]
              [--json out.json] [--add earlier.json]
It takes several minutes (a solve and runs+1 simulations per line).
"""

from __future__ import annotations

import argparse
import json
import time

import robonova
from robonova.planners import optimize, params
from robonova.sweeps import search

#: the settings tried: (ZMP floor m, ankle share, lowest swing clearance m)
SETTINGS = ((0.015, 0.9, 0.01), (0.005, 0.9, 0.01), (0.005, 0.95, 0.01), (0.005, 1.0, 0.015), (0.005, 1.1, 0.015),
            (0.005, 1.2, 0.015), (0.005, 1.5, 0.01))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--steps", type=int, nargs="*", default=[2, 4, 6], help="none: only plot --add's candidates")
    ap.add_argument("--min-walked", type=float, default=0.95)
    ap.add_argument("--plot", help="write the frontier's figure here (PNG)")
    ap.add_argument("--json", help="write every candidate here")
    ap.add_argument("--add", help="plot these candidates too (an earlier run's --json)")
    args = ap.parse_args()
    robot = robonova.load(free_flyer=True)
    rows = []
    for steps in args.steps:
        p0 = params.load_preset("default").replace(steps=steps)
        cands = []
        for zmp, ankle, clearance in SETTINGS:
            setting = search.Setting(zmp_margin=zmp, ankle_share=ankle)
            opt = optimize.Optimizer(robot, ankle_share=ankle, bounds=optimize.Bounds(foot_height=(clearance, 0.04)))
            t0 = time.perf_counter()
            c = search.evaluate(p0.replace(foot_height=max(clearance, p0.foot_height)), robot, setting, args.runs,
                                args.seed, args.jobs, optimizer=opt)
            cands.append(c)
            rows.append((steps, clearance, c))
            if c.params is None:
                print(f"{steps:2d} steps  {setting}, clearance {clearance * 1000:.0f} mm: no walk ({c.error})", flush=True)
                continue
            print(f"{steps:2d} steps  {setting}, clearance {clearance * 1000:.0f} mm: {c.speed * 100:5.2f} cm/s  "
                  f"ZMP {c.zmp_margin * 1000:5.1f} mm  torque {c.torque_ratio:.2f}  check {'ok' if c.check_ok else 'FAIL'}  "
                  f"nominal {'walked' if c.nominal_walked else 'FELL'}{', flat' if c.nominal_flat else ''}  "
                  f"drawn: {c.walked:.0%} walked, {c.flat:.0%} flat of {c.runs}  ({time.perf_counter() - t0:.0f} s)",
                  flush=True)
            for line in c.failed[:3]:  # which drawn runs did not walk, and why
                print(f"           {line}", flush=True)
        best = search.fastest(cands, args.min_walked)
        print(f"{steps:2d} steps: fastest passing: "
              + (f"{best.speed * 100:.2f} cm/s ({best.setting})" if best else "none"), flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump([{"steps": s, "clearance": cl, **c.as_dict()} for s, cl, c in rows], f, indent=1)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        plotted = [(s, c.as_dict()) for s, _, c in rows]
        if args.add:
            with open(args.add, encoding="utf-8") as f:
                plotted = [(d["steps"], d) for d in json.load(f)] + plotted
        fig, axes = plt.subplots(1, 4, figsize=(15, 3.8), sharey=True)
        for steps in sorted({s for s, _ in plotted}):
            pts = [d for s, d in plotted if s == steps and d["params"] is not None]
            for ax, key, label in zip(axes, ("zmp_margin", "torque_ratio", "walked", "flat"),
                                      ("verified ZMP margin (mm)", "peak torque ratio (RNEA)", "drawn runs walked (%)",
                                       "drawn runs flat-footed (%)")):
                x = [d[key] * {"zmp_margin": 1000, "torque_ratio": 1}.get(key, 100) for d in pts]
                ax.scatter(x, [d["speed"] * 100 for d in pts], label=f"{steps} steps")
                ax.set_xlabel(label)
        axes[0].set_ylabel("speed over the table (cm/s)")
        axes[0].legend()
        fig.suptitle(f"--objective speed under the proxies' settings, judged by the simulator ({args.runs} drawn runs, "
                     f"seed {args.seed})")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=100)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
