"""``robonova sweep``: plan (or optimise), judge (and simulate) every point of a parameter grid."""

from __future__ import annotations

import csv
import sys

from .. import files
from ..errors import InvalidInput
from ..parallel import Progress
from ..planners.optimize import ZMP_MARGIN
from ..robot import robot_data
from ..sweeps import executors
from ..sweeps import sweep as sw
from ..sweeps.results import ResultsFile, sidecar
from ..sweeps.row import Status
from ..sweeps.sweep import MAX_POINTS, SweepSpec
from .args import (
    add_gait_arguments,
    add_jobs_argument,
    add_robot_data_argument,
    add_threshold_arguments,
    gait_params,
    jobs,
    number,
    thresholds,
)


def register(sub) -> None:
    p = sub.add_parser("sweep", help="plan and check every point of a parameter grid",
                       description="Every point becomes a row, whether it passes, fails or could not be planned. "
                                   "With -o the rows are written as points finish; re-run with the same arguments "
                                   "and -o to resume an interrupted sweep.")
    add_gait_arguments(p)
    p.add_argument("--param", action="append", required=True, metavar="NAME=START:STOP:COUNT",
                   help="a grid axis over a gait parameter, COUNT values from START to STOP in its SI unit (NAME as the gait "
                        "flags spell it, e.g. step_length=0.01:0.04:4; repeat for more axes)")
    p.add_argument("--optimize", action="store_true", help="optimise every point (see `robonova plan --optimize`)")
    p.add_argument("--simulate-runs", type=number(0, 10_000, integer=True), default=0, metavar="N",
                   help="also play each planned point N times on the simulated robot with drawn friction, mass, "
                        "servo gain, voltage and latency: the share that walked and the worst run (default 0: none)")
    p.add_argument("--seed", type=number(0, 2**63 - 1, integer=True), default=0, metavar="S",
                   help="seed of the simulated runs' draws (default 0; per point: results do not depend on the executor)")
    add_jobs_argument(p, "points")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help='an existing Dask cluster (tcp://host:8786) to compute the points on (pip install "robonova[dask]")')
    p.add_argument("--max-points", type=number(1, 10**9, integer=True), default=MAX_POINTS, metavar="N",
                   help=f"refuse a grid of more points than this (default {MAX_POINTS})")
    p.add_argument("--json", action="store_true", help="print {'results': [...]} as JSON")
    p.add_argument("-o", "--output", help="write the results as CSV (for `robonova plot sweep.csv`), as they come")
    p.add_argument("--urdf", help="plan for a URDF other than the shipped one")
    add_robot_data_argument(p)
    add_threshold_arguments(p)
    p.set_defaults(func=sweep)


def _robot_data(args):
    """--robot-data's figures (None without it: the shipped ones, and the fingerprint of old sweeps)."""

    return robot_data.load(args.robot_data) if args.robot_data else None


def sweep(args) -> int:
    base, _ = gait_params(args)
    axes = tuple(sw.parse_axis(s) for s in args.param)
    n_jobs = jobs(args)
    if args.scheduler and n_jobs > 1:
        raise InvalidInput("--scheduler runs the points on the cluster's workers: leave out --jobs")
    urdf_text = None
    if args.urdf:
        urdf_text = files.read_text(args.urdf, limit=16 * 2**20)
    th = thresholds(args)

    spec = SweepSpec(base.as_dict(), axes, th, {"zmp_margin": ZMP_MARGIN} if args.optimize else None,
                     args.simulate_runs, args.seed, urdf_text, _robot_data(args))
    sw.check_size(spec, args.max_points, n_jobs)
    sw.check_points(spec)
    if args.output:
        if not str(args.output).lower().endswith(".csv"):
            raise InvalidInput(f"-o {args.output}: a sweep's results are a .csv file")

        for f in (args.output, sidecar(args.output)):
            files.check_writable(f, "-o")
            files.refuse_overwrite(f, [args.config, args.urdf, args.robot_data], "-o")
    executor = executors.make(args.scheduler, n_jobs)  # before -o is touched: a refused cluster leaves it be
    for note in getattr(executor, "notes", ()):
        print(f"sweep: note: {note}", file=sys.stderr)
    results_file = None
    try:
        results_file = ResultsFile(args.output, spec).open() if args.output else None
        done = results_file.done() if results_file else set()
        total = spec.size
        todo = total - len(done)
        workers = getattr(executor, "workers", 1)
        where = f" on {args.scheduler} ({workers} worker threads)" if args.scheduler else ""
        print(f"sweep: {total} points{f', {len(done)} already in {args.output}' if done else ''}{where}; about "
              f"{sw._duration(spec.estimate(workers) * todo / max(1, total))}", file=sys.stderr, flush=True)
        progress = Progress("sweep", todo, "points")
        results = []

        def on_result(r):
            results.append(r)
            if results_file is not None:
                results_file.add(r)
            if r.status is Status.FAILED:
                values = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.params.items())
                print(f"sweep: point {r.point} ({values}) failed: {r.reason}", file=sys.stderr, flush=True)
            progress.add(r.status.value)

        sw.run(spec, executor, done, on_result)
    finally:
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
        if results_file is not None:
            results_file.close()
    results.sort(key=lambda r: r.point)
    if results_file is not None:
        print(f"wrote {args.output}: {len(results_file.rows)} of {total} points", file=sys.stderr)
    if args.json:
        print(files.to_json({"schema": "robonova-sweep", "version": 3, "base": base.as_dict(),
                             "axes": {a.name: list(a.values) for a in axes}, "thresholds": th.as_dict(),
                             "resumed_points": sorted(done), "results": [r.as_dict() for r in results]}, indent=2))
    elif not args.output:
        w = csv.writer(sys.stdout, lineterminator="\n")
        w.writerow(sw.header(spec))
        w.writerows(sw.csv_row(spec, r) for r in results)
    c = sw.counts(results)
    print(f"sweep: {c['pass']} pass, {c['fail']} fail, {c['error']} not planned"
          f"{f' (and {len(done)} resumed from {args.output})' if done else ''}", file=sys.stderr)
    return 0

