"""Fast walks judged by the simulator: the speed frontier of the optimiser (docs/optimizer.md,
"Fast walks judged by the simulator").

For each step count and each setting of the optimiser's proxies (ZMP floor, stance-ankle share
of the stall torque, swing clearance), `--objective speed` plans a walk; `robonova check`'s
verdict (the full RNEA, torque ratio 0.8) and the simulator's (the nominal run as `send`
streams it and --runs drawn runs) judge it. Prints one line per walk, the fastest that passes
per step count (check, nominal walked with flat feet, >= --min-walked of the drawn runs), and
with --plot a figure of speed against the drawn runs' walked and flat shares.

Run by hand:  nice -n 10 python bench/fast.py [--runs 10] [--steps 2 4 6] [--plot docs/fast-frontier.png]
              [--json out.json [--resume]] [--add earlier.json]
It takes several minutes (a solve and runs+1 simulations per line): each line says how many are
left and about how long they take; Ctrl-C stops it, and --resume (with the same --json) goes on
from the candidates already judged. `robonova search` is the same search for one walk as a
command (its settings are robonova.sweeps.search.SETTINGS, these), writing a preset.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import robonova
from robonova.planners import optimize, params
from robonova.sweeps import search

#: the settings tried: (ZMP floor m, ankle share, lowest swing clearance m)
SETTINGS = search.SETTINGS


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
    ap.add_argument("--resume", action="store_true", help="skip the candidates already in --json (a stopped run)")
    args = ap.parse_args()
    robot = robonova.load(free_flyer=True)
    rows: list[dict] = []  # every candidate judged, as written to --json
    if args.resume and args.json and os.path.exists(args.json):
        with open(args.json, encoding="utf-8") as f:
            rows = json.load(f)
        print(f"resuming: {len(rows)} candidates already judged in {args.json}", flush=True)
    todo = [(steps, setting) for steps in args.steps for setting in SETTINGS]
    done = {(d["steps"], d["setting"]["zmp_margin"], d["setting"]["ankle_share"], d["clearance"]) for d in rows}
    spent: list[float] = []
    try:
        for k, (steps, (zmp, ankle, clearance)) in enumerate(todo):
            if (steps, zmp, ankle, clearance) in done:
                continue
            p0 = params.load_preset("default").replace(steps=steps)
            setting = search.Setting(zmp_margin=zmp, ankle_share=ankle)
            opt = optimize.Optimizer(robot, ankle_share=ankle, bounds=optimize.Bounds(foot_height=(clearance, 0.04)))
            t0 = time.perf_counter()
            c = search.evaluate(p0.replace(foot_height=max(clearance, p0.foot_height)), robot, setting, args.runs,
                                args.seed, args.jobs, optimizer=opt)
            spent.append(time.perf_counter() - t0)
            rows.append({"steps": steps, "clearance": clearance, **c.as_dict()})
            if args.json:  # after every candidate: a stopped search resumes from here
                with open(args.json, "w", encoding="utf-8") as f:
                    json.dump(rows, f, indent=1)
            left = sum(1 for s, (z, a, cl) in todo[k + 1:] if (s, z, a, cl) not in done)
            eta = f"{left} left, about {left * sum(spent) / len(spent) / 60:.0f} min"
            if c.params is None:
                print(f"{steps:2d} steps  {setting}, clearance {clearance * 1000:.0f} mm: no walk ({c.error})  [{eta}]",
                      flush=True)
                continue
            print(f"{steps:2d} steps  {setting}, clearance {clearance * 1000:.0f} mm: {c.speed * 100:5.2f} cm/s  "
                  f"ZMP {c.zmp_margin * 1000:5.1f} mm  torque {c.torque_ratio:.2f}  check {'ok' if c.check_ok else 'FAIL'}  "
                  f"nominal {'walked' if c.nominal_walked else 'FELL'}{', flat' if c.nominal_flat else ''}  "
                  f"drawn: {c.walked:.0%} walked, {c.flat:.0%} flat of {c.runs}  ({spent[-1]:.0f} s)  [{eta}]",
                  flush=True)
            for line in c.failed[:3]:  # which drawn runs did not walk, and why
                print(f"           {line}", flush=True)
    except KeyboardInterrupt:
        print(f"\nstopped: {len(rows)} candidates judged" + (f", kept in {args.json}; run again with --resume"
                                                            if args.json else ""), flush=True)
        sys.exit(130)
    for steps in sorted({d["steps"] for d in rows}):
        ok = [d for d in rows if d["steps"] == steps and d["params"] is not None and d["check_ok"]
              and d["nominal_walked"] and d["nominal_flat"] and d["walked"] >= args.min_walked]
        best = max(ok, key=lambda d: d["speed"]) if ok else None
        print(f"{steps:2d} steps: fastest passing: "
              + (f"{best['speed'] * 100:.2f} cm/s ({search.Setting(**best['setting'])})" if best else "none"), flush=True)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        plotted = [(d["steps"], d) for d in rows]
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
