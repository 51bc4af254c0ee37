"""``robonova search``: the fastest optimised walk the simulator confirms (docs/optimizer.md,
"Fast walks judged by the simulator").

Each ``--setting`` of the optimiser's proxies (ZMP floor, stance ankles' share, swing clearance)
gives one ``plan --optimize --objective speed`` walk, judged by ``check`` and by ``simulate`` (the
nominal run and ``--runs`` drawn runs, on ``--jobs`` processes or the Dask cluster at
``--scheduler``). Progress with the time left goes to stderr; every candidate is written to
``--log`` as it is judged, so a Ctrl-C stops at a candidate boundary and ``--resume`` goes on from
there; ``-o fast.toml`` writes the fastest passing walk as a preset, with its simulator figures.
Exit 0: a walk passed; 1: none did; 130: stopped.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from .. import files
from ..errors import InvalidInput
from ..sweeps import executors
from ..sweeps import search as sr
from ..sweeps.search import Candidate
from .args import add_gait_arguments, add_jobs_argument, add_robot_data_argument, gait_params, jobs, load_robot, number

SCHEMA = "robonova-search"
SCHEMA_VERSION = 1


def register(sub) -> None:
    p = sub.add_parser("search", help="the fastest optimised walk the simulator confirms (takes minutes)",
                       description="Optimise the fastest walk (--objective speed) under each --setting of the optimiser's "
                                   "proxies and judge it by check and the simulator; keep the fastest that passes check, "
                                   "walks with flat feet in the nominal run and walks in at least --min-walked of the "
                                   "drawn runs. Ctrl-C stops it; --resume goes on from --log.")
    add_gait_arguments(p)
    add_robot_data_argument(p)
    p.add_argument("--setting", action="append", metavar="ZMP:ANKLES:CLEARANCE",
                   help="one candidate: the ZMP floor (m), the stance ankles' share of the stall torque, the swing foot's "
                        "lowest clearance (m), e.g. 0.005:0.9:0.01 (repeat for more; default: the 7 settings of "
                        "docs/optimizer.md's frontier)")
    p.add_argument("--runs", type=number(0, 10_000, integer=True), default=20, metavar="N",
                   help="drawn simulator runs per candidate (friction, mass, servo gain, voltage, latency; default 20)")
    p.add_argument("--seed", type=number(0, 2**63 - 1, integer=True), default=0, metavar="S",
                   help="seed of the drawn runs (default 0)")
    p.add_argument("--min-walked", type=number(0.0, 1.0), default=0.95, metavar="SHARE",
                   help="the share of the drawn runs that must walk (default 0.95)")
    add_jobs_argument(p, "drawn runs")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help='an existing Dask cluster (tcp://host:8786) to run the drawn runs on (pip install "robonova[dask]")')
    p.add_argument("--log", metavar="FILE.json",
                   help="every candidate, written as it is judged (default with -o: beside it, PRESET.search.json)")
    p.add_argument("--resume", action="store_true", help="skip the candidates already judged in --log (a stopped search)")
    p.add_argument("-o", "--output", metavar="PRESET.toml",
                   help="write the fastest passing walk as a preset (use it with --config), with its figures")
    p.set_defaults(func=search)


def _log_path(args) -> Path | None:
    if args.log:
        return Path(args.log)
    return Path(args.output).with_suffix(".search.json") if args.output else None


def _read_log(log: Path, header: dict) -> list:
    try:
        d = json.loads(files.read_text(log, limit=64 * 2**20))
    except ValueError as e:
        raise InvalidInput(f"--resume: {log} is not a search log ({e})") from None
    if not isinstance(d, dict) or d.get("schema") != SCHEMA:
        raise InvalidInput(f"--resume: {log} is not a search log (no schema {SCHEMA!r})")
    differ = [k for k in header if d.get(k) != header[k]]
    if differ:
        raise InvalidInput(f"--resume: {log} was a search with other {', '.join(differ)}: give the same walk, --runs, "
                           "--seed and --robot-data, or another --log")
    return [Candidate.from_dict(c) for c in d["candidates"]]


def search(args) -> int:
    p0, _ = gait_params(args)
    settings = [sr.parse_setting(t) for t in args.setting] if args.setting else \
        [sr.Setting(zmp_margin=z, ankle_share=a, clearance=c) for z, a, c in sr.SETTINGS]
    n_jobs = jobs(args)
    if args.scheduler and n_jobs > 1:
        raise InvalidInput("--scheduler runs the drawn runs on the cluster's workers: leave out --jobs")
    log = _log_path(args)
    if args.resume and log is None:
        raise InvalidInput("--resume reads the candidates already judged from --log (or -o's PRESET.search.json): give one")
    for f in (args.output, log):
        if f is not None:
            files.check_writable(f, "-o" if f == args.output else "--log")
            files.refuse_overwrite(f, [args.config, args.robot_data], "-o" if f == args.output else "--log")
    robot = load_robot(args)  # the shipped robot, or the servo and bus figures of --robot-data
    header = {"params": p0.as_dict(), "runs": args.runs, "seed": args.seed,
              "robot_data_sha256": robot.robot_data.sha256}
    done = _read_log(log, header) if args.resume and log is not None and log.exists() else []
    judged = {c.setting for c in done}
    todo = [s for s in settings if s not in judged]
    if done:
        print(f"search: resuming: {len(done)} candidates already judged in {log}, {len(todo)} to go", file=sys.stderr)
    executor = executors.make(args.scheduler, n_jobs)
    for note in getattr(executor, "notes", ()):
        print(f"search: note: {note}", file=sys.stderr)
    candidates = list(done)
    spent: list[float] = []
    try:
        for k, setting in enumerate(todo):
            print(f"search: candidate {k + 1} of {len(todo)}: {setting}"
                  + (f" [about {(len(todo) - k) * sum(spent) / len(spent) / 60:.1f} min left]" if spent else ""),
                  file=sys.stderr, flush=True)
            t0 = time.perf_counter()
            c = sr.evaluate(p0, robot, setting, args.runs, args.seed, executor=executor)
            spent.append(time.perf_counter() - t0)
            candidates.append(c)
            if log is not None:  # after every candidate: a stopped search resumes from here
                files.write_text(log, json.dumps({"schema": SCHEMA, "version": SCHEMA_VERSION, **header,
                                                  "candidates": [x.as_dict() for x in candidates]}, indent=1))
            left = len(todo) - k - 1
            eta = f"{left} left, about {left * sum(spent) / len(spent) / 60:.1f} min" if left else "done"
            print(f"search:   {_line(c)} ({spent[-1]:.0f} s) [{eta}]", file=sys.stderr, flush=True)
    except KeyboardInterrupt:
        kept = f", kept in {log}; run again with --resume" if log is not None else " (give --log to resume)"
        print(f"search: stopped: {len(candidates)} of {len(done) + len(todo)} candidates judged{kept}", file=sys.stderr)
        return 130
    finally:
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
    return _report(args, candidates, p0)


def _line(c) -> str:
    if c.params is None:
        return f"{c.setting}: no walk ({c.error})"
    drawn = f"drawn: {c.walked:.0%} walked, {c.flat:.0%} flat of {c.runs}" if c.runs else "no drawn runs"
    return (f"{c.setting}: {c.speed * 100:.2f} cm/s, ZMP {c.zmp_margin * 1000:.1f} mm, torque {c.torque_ratio:.2f}, "
            f"check {'ok' if c.check_ok else 'FAILS'}, nominal {'walked' if c.nominal_walked else 'did not walk'}"
            f"{', flat' if c.nominal_flat else ', feet not flat' if c.nominal_walked else ''}, {drawn}")


def _report(args, candidates, p0) -> int:
    for c in sorted(candidates, key=lambda c: -c.speed):
        verdict = "passes" if c.passes(args.min_walked) else "fails"
        print(f"{verdict:6s} {_line(c)}")
        for why in c.check_failures:
            print(f"         check: {why}")
        for why in c.failed:  # which drawn runs did not walk, and why
            print(f"         {why}")
    best = sr.fastest(candidates, args.min_walked)
    if best is None:
        print(f"no candidate passes (check, the nominal run walked with flat feet, {args.min_walked:.0%} of the drawn "
              "runs walked)" + ("; nothing written" if args.output else ""))
        return 1
    print(f"fastest passing: {best.speed * 100:.2f} cm/s ({best.setting})")
    if args.output:
        files.write_text(args.output, preset_text(best, p0, args.seed))
        print(f"wrote {args.output} (use it with --config {args.output})")
    return 0


def preset_text(c, p0, seed: int) -> str:
    """The candidate as a preset TOML file: its figures as comments, a description, its parameters."""
    p = c.params
    lines = [
        "# The fastest walk `robonova search` found that the simulator confirms (docs/optimizer.md,",
        f"# \"Fast walks judged by the simulator\"): `plan --optimize --objective speed`, {c.setting}.",
        f"# robonova check: {'passes' if c.check_ok else 'fails'} (ZMP margin {c.zmp_margin * 1000:.1f} mm, "
        f"peak torque ratio {c.torque_ratio:.2f} of what the servo has).",
        f"# robonova simulate, as send streams it: nominal run {'walked' if c.nominal_walked else 'did not walk'}"
        f"{' with flat feet' if c.nominal_flat else ''}; --runs {c.runs} --seed {seed}: {c.walked:.0%} walked, "
        f"{c.flat:.0%} with flat feet.",
    ]
    lines += [f"#   {why}" for why in c.failed]
    desc = (f"Found by robonova search: {c.speed * 100:.2f} cm/s (L_p {p.step_length * 100:.1f} cm, t_p {p.step_time:.2f} s), "
            f"{c.walked:.0%} of {c.runs} drawn runs walked")
    lines.append(f"description = {json.dumps(desc, ensure_ascii=False)}")
    for k, v in p.as_dict().items():
        if v is not None:
            lines.append(f"{k} = {json.dumps(v) if isinstance(v, str) else repr(v)}")
    return "\n".join(lines) + "\n"
