"""``robonova sweep``: plan (or optimise) and judge every point of a parameter grid."""

from __future__ import annotations

import csv
import io
import json
import sys

from ..errors import RobonovaError
from .args import add_gait_arguments, add_threshold_arguments, gait_params, thresholds


def register(sub) -> None:
    p = sub.add_parser("sweep", help="plan and check every point of a parameter grid")
    add_gait_arguments(p)
    p.add_argument("--param", action="append", required=True, metavar="NAME=START:STOP:COUNT",
                   help="a grid axis over a gait parameter (repeat for more axes)")
    p.add_argument("--optimize", action="store_true", help="optimise every point (see `robonova plan --optimize`)")
    p.add_argument("--jobs", type=int, default=1, help="parallel processes (results identical to --jobs 1)")
    p.add_argument("--json", action="store_true", help="print {'results': [...]} as JSON")
    p.add_argument("-o", "--output", help="write the results as CSV (for `robonova plot sweep.csv`)")
    p.add_argument("--urdf", help="plan for a URDF other than the shipped one")
    add_threshold_arguments(p)
    p.set_defaults(func=sweep)


def sweep(args) -> int:
    from .. import files
    from ..evaluation import sweep as sw

    base, _ = gait_params(args)
    axes = [sw.parse_axis(s) for s in args.param]
    if args.jobs < 1:
        raise RobonovaError(f"--jobs {args.jobs}: must be >= 1")
    optimize = {"zmp_margin": args.min_zmp_margin} if args.optimize else None
    total = len(sw.grid(axes))
    step = max(1, -(-total // 10))  # about ten progress lines

    def progress(done, n):
        if n >= 10 and (done % step == 0 or done == n):
            print(f"sweep: {done}/{n} points", file=sys.stderr, flush=True)

    results = sw.run(base, axes, thresholds(args), optimize=optimize, jobs=args.jobs, urdf=args.urdf,
                     progress=progress)
    if args.output:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows(sw.csv_rows(results, axes))
        files.write_text(args.output, buf.getvalue())
        print(f"wrote {args.output}: {total} points", file=sys.stderr)
    if args.json:
        json.dump({"schema": "robonova-sweep", "version": 1, "base": base.as_dict(),
                   "axes": {a.name: list(a.values) for a in axes}, "thresholds": thresholds(args).as_dict(),
                   "results": results}, sys.stdout, indent=2)
        print()
    elif not args.output:
        w = csv.writer(sys.stdout, lineterminator="\n")
        w.writerows(sw.csv_rows(results, axes))
    counts = {s: sum(r["status"] == s for r in results) for s in ("pass", "fail", "error")}
    print(f"sweep: {counts['pass']} pass, {counts['fail']} fail, {counts['error']} not planned", file=sys.stderr)
    return 0
