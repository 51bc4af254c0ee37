"""``robonova simulate``: judge a gait table on the simulated robot.

    robonova simulate walk.csv [--ideal] [--runs N --seed S --jobs J --min-walked 0.95]
                               [--scheduler tcp://host:8786]
                               [--json] [--html sim.html] [--urdf U] [--calibration C]

The table is played as ``robonova send`` streams it (``--ideal``: its rows themselves), once
with the nominal figures and, with ``--runs N``, N more times with drawn figures
(``robonova.sim.robust``), on ``--jobs`` local processes or the Dask cluster at
``--scheduler`` (docs/cluster.md), with their progress on stderr. Exit 0: it walked (and, with ``--runs``, at least
``--min-walked`` of the runs did); 1: it did not; 2: the input is unusable (the error is
one line).

``--json`` prints schema ``robonova-simulate`` (its fields and a ``RunResult``'s: docs/schemas.md).

docs/simulation.md tells the model, the contact, the timestep and what a verdict means.
"""

from __future__ import annotations

import sys
from dataclasses import asdict

from .. import files
from .. import table as gait_table
from ..errors import InvalidInput
from ..files import to_json
from ..parallel import Progress
from ..preview.simulated import write
from ..robot import calibration
from ..sim import Criteria, SimParams
from ..sim import simulate as sim
from ..sim.model import build
from ..sim.robust import run_many
from ..sweeps import executors
from .args import add_jobs_argument, add_robot_data_argument, jobs, load_robot, note_robot_data, number
from .sim_text import print_result, robust_table

SCHEMA = "robonova-simulate"
SCHEMA_VERSION = 2  # 2: failed runs (null results, errors)
MAX_RUNS = 100_000


def register(sub) -> None:
    p = sub.add_parser("simulate", help="play a gait table on a simulated robot (MuJoCo): does it walk?",
                       description="Exit 0: it walked; 1: it did not (or fewer than --min-walked of the "
                                   "--runs did); 2: the input cannot be used.")
    p.add_argument("table", help="a gait table (walk.csv with walk.json beside it)")
    p.add_argument("--ideal", action="store_true",
                   help="play the table's rows directly (no bus frames, slots or µs quantisation)")
    p.add_argument("--runs", type=number(0, MAX_RUNS, integer=True), default=0, metavar="N",
                   help=f"robustness runs with drawn figures (default 0, at most {MAX_RUNS})")
    p.add_argument("--seed", type=number(0, 2**63 - 1, integer=True), default=0, metavar="S",
                   help="seed of the robustness draws (default 0)")
    add_jobs_argument(p, "robustness runs")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help='an existing Dask cluster (tcp://host:8786) to compute the robustness runs on '
                        '(pip install "robonova[dask]")')
    p.add_argument("--min-walked", type=number(0.0, 1.0), default=0.95, metavar="SHARE",
                   help="with --runs: the share of runs that must walk (default 0.95)")
    p.add_argument("--timestep", type=number(1e-5, 0.002, unit="s"), metavar="S",
                   help="simulation timestep (default 0.001 s)")
    p.add_argument("--json", action="store_true", help=f"print the results as JSON (schema {SCHEMA} v{SCHEMA_VERSION})")
    p.add_argument("--html", metavar="FILE", help="write the nominal run beside the plan as one offline HTML page")
    p.add_argument("--urdf", help="the URDF the table was planned with (and the simulated robot)")
    p.add_argument("--calibration", default="default", help="servo map: a shipped name or a TOML file (default: default)")
    add_robot_data_argument(p)
    p.set_defaults(func=simulate)


def _deg(x):
    import math

    return math.degrees(x)


def simulate(args) -> int:
    n_jobs = jobs(args)
    if args.scheduler and n_jobs > 1:
        raise InvalidInput("--scheduler runs the robustness runs on the cluster's workers: leave out --jobs")
    if args.scheduler and not args.runs:
        raise InvalidInput("--scheduler computes robustness runs: give --runs N")
    if args.html:
        files.check_writable(args.html, "--html")
        files.refuse_overwrite(args.html, [args.table, gait_table.sidecar(args.table), args.urdf, args.calibration,
                                          args.robot_data], "--html")
    robot = load_robot(args, free_flyer=False)
    table = gait_table.read(args.table, model_hash=robot.hash)
    note_robot_data(table, robot, "simulate", args.table)
    calib = calibration.load(args.calibration)
    params = SimParams() if args.timestep is None else SimParams(timestep=args.timestep)
    build(robot.urdf_text, params, robot_data=robot.robot_data)  # refuse a bad URDF once, before any run
    criteria = Criteria()
    executor = executors.make(args.scheduler, n_jobs) if args.runs else None  # refused before any run
    for note in getattr(executor, "notes", ()):
        print(f"simulate: note: {note}", file=sys.stderr)
    try:
        return _simulate(args, table, robot, calib, params, criteria, executor)
    finally:
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)


def _simulate(args, table, robot, calib, params, criteria, executor) -> int:
    result, trace = sim(table, params, calib=calib, ideal=args.ideal, urdf_text=robot.urdf_text,
                        criteria=criteria, return_trace=True, robot_data=robot.robot_data)
    robust = None
    if args.runs:
        robust = _robust(args, table, params, calib, robot.urdf_text, criteria, executor, robot.robot_data)
    ok = result.walked and (robust is None or robust.share_walked >= args.min_walked)
    if args.html:
        write(args.html, trace, table, load_robot(args), result=result)
        print(f"wrote {args.html}", file=sys.stderr)
    mode = "ideal" if args.ideal else "sent"
    if args.json:
        print(to_json({"schema": SCHEMA, "version": SCHEMA_VERSION, "table": str(args.table), "mode": mode,
                       "criteria": asdict(criteria), "sim_params": params.as_dict(), "nominal": result.to_json(),
                       "robustness": None if robust is None else robust.to_json(),
                       "min_walked": args.min_walked if robust is not None else None, "ok": ok}, indent=2))
    else:
        how = "its rows played directly" if args.ideal else "as `robonova send` streams it"
        verdict = "WALKED" if result.walked else "DID NOT WALK"
        print(f"{args.table} ({how}): {verdict}, feet {'flat' if result.feet_flat else 'NOT flat'}")
        print_result(result, sys.stdout, criteria.flat_margin)
        if robust is not None:
            w = robust.worst_index
            failed = f", {len(robust.errors)} could not be computed" if robust.errors else ""
            print(f"robustness: {len(robust.runs)} runs (seed {robust.seed}): {robust.share_walked:.0%} walked "
                  f"(need {args.min_walked:.0%}), {robust.share_flat:.0%} walked flat-footed{failed}; worst run {w}")
            for line in robust_table(robust):
                print(line)
            for i, error in robust.errors:
                print(f"  run {i} could not be computed: {error}")
            worst = robust.worst
            if worst is not None:
                print(f"worst run {w}: " + ("; ".join(worst.reasons) or
                                            f"walked, peak tilt {_deg(worst.peak_tilt):.1f}° ({worst.peak_tilt_direction})"))
    return 0 if ok else 1


def _robust(args, table, params, calib, urdf_text, criteria, executor, robot_data=None):
    """The ``--runs``, on the executor of ``--jobs`` or ``--scheduler``, with progress on stderr."""

    progress = Progress("simulate", args.runs, "runs")

    def on_run(i, r, error):
        if error is not None:
            print(f"simulate: run {i} failed: {error}", file=sys.stderr, flush=True)
        progress.add("failed" if r is None else "walked" if r.walked else "did not walk")

    return run_many(table, args.runs, args.seed, base=params, calib=calib, ideal=args.ideal,
                    urdf_text=urdf_text, criteria=criteria, executor=executor, on_run=on_run,
                    robot_data=robot_data)
