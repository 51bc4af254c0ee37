"""Plan and judge every point of a parameter grid (``robonova sweep``).

A grid axis is ``name=start:stop:count`` (``count`` evenly spaced values, ends included)
over the gait parameters' names. Every point becomes one result, whether it passes,
fails (margins) or could not be planned (invalid parameters, out of reach, solver).
Results are identical whether the sweep runs serially or in ``jobs`` processes.
"""

from __future__ import annotations

import itertools
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import InvalidInput, OptimizationError, OutOfReach, ParameterError, RobonovaError
from ..model import Robot, load
from ..planners import plan as planner
from ..planners.params import NAMES, GaitParams
from .check import Thresholds, judge

if TYPE_CHECKING:
    from ..planners.optimize import Optimizer

RESULT_COLUMNS = ("point", "status", "zmp_margin", "joint_limit_margin", "singular_margin",
                  "peak_joint_speed", "bus_fits", "failed_checks", "reason")


@dataclass(frozen=True)
class Axis:
    name: str
    values: tuple


def parse_axis(spec: str) -> Axis:
    """``name=start:stop:count`` -> an Axis (count evenly spaced values, ends included)."""
    name, sep, rng = spec.partition("=")
    name = name.strip().replace("-", "_")
    if not sep:
        raise InvalidInput(f"--param {spec!r}: expected name=start:stop:count, e.g. step_length=0.01:0.07:7")
    if name not in NAMES or name == "first_foot":
        raise InvalidInput(f"--param {spec!r}: unknown gait parameter {name!r}; sweepable: "
                           f"{', '.join(n for n in NAMES if n != 'first_foot')}")
    parts = rng.split(":")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise InvalidInput(f"--param {spec!r}: expected name=start:stop:count with numbers, count a whole number") from None
    if count < 1:
        raise InvalidInput(f"--param {spec!r}: count must be >= 1")
    values = np.linspace(start, stop, count)
    if name == "steps":
        if not np.allclose(values, np.round(values)):
            raise InvalidInput(f"--param {spec!r}: steps takes whole numbers")
        return Axis(name, tuple(int(round(v)) for v in values))
    return Axis(name, tuple(float(v) for v in values))


def grid(axes: list[Axis]) -> list[dict]:
    names = [a.name for a in axes]
    if len(set(names)) != len(names):
        raise InvalidInput(f"--param names a parameter twice: {names}")
    return [dict(zip(names, combo)) for combo in itertools.product(*[a.values for a in axes])]


@dataclass
class Context:
    """What every point of a sweep needs: the robot, the thresholds, and (with --optimize)
    one optimiser whose CasADi graph is built once; each point is still solved cold, from
    its own parametric walk, so that results do not depend on the order of the points."""

    robot: Robot
    thresholds: Thresholds
    optimize: dict | None
    optimizer: Optimizer | None = None

    @classmethod
    def create(cls, optimize, thresholds, urdf):
        ctx = cls(load(urdf, free_flyer=True), thresholds, optimize)
        if optimize is not None:
            from ..planners.optimize import Optimizer

            ctx.optimizer = Optimizer(ctx.robot)
        return ctx


_PROCESS_CONTEXT = None  # set in each worker process by its initializer


def _init_worker(optimize, thresholds, urdf):
    global _PROCESS_CONTEXT
    _PROCESS_CONTEXT = Context.create(optimize, thresholds, urdf)


def evaluate_point(base: dict, point: int, values: dict, ctx: Context | None = None) -> dict:
    ctx = ctx or _PROCESS_CONTEXT
    if ctx is None:
        raise RuntimeError("evaluate_point outside a sweep: pass ctx")
    robot, thresholds = ctx.robot, ctx.thresholds
    result = {"point": point, "params": values, "status": "error", "reason": None}
    try:
        p = GaitParams(**{**base, **values})
    except ParameterError as e:
        return {**result, "reason": f"invalid: {e}"}
    try:
        if ctx.optimizer is not None:
            ev = ctx.optimizer.solve(p, warm=False, **(ctx.optimize or {})).evaluation
        else:
            ev = planner.plan_evaluated(p, robot)[1]
    except OutOfReach as e:
        return {**result, "reason": f"unreachable: {e}"}
    except OptimizationError as e:
        return {**result, "reason": f"not optimised: {e}"}
    except RobonovaError as e:
        return {**result, "reason": f"not planned: {e}"}
    report = judge(ev, thresholds)
    moving = [k for k, v in report.limbs.items() if v.moving] or list(report.limbs)
    return {**result, "status": "pass" if report.ok else "fail",
            "margins": {"zmp": report.zmp.min_margin,
                        "joint_limit": min(v.min_limit_margin for v in report.joints.values()),
                        "singular": min(report.limbs[k].min_singular_margin for k in moving),
                        "peak_joint_speed": report.speed.peak},
            "bus_fits": report.bus.fits,
            "failures": [asdict(f) for f in report.failures]}


def _call(args):
    return evaluate_point(*args)


def run(base: GaitParams, axes: list[Axis], thresholds: Thresholds | None = None, optimize=None,
        jobs: int = 1, urdf=None, progress=None) -> list[dict]:
    """One result per grid point, in grid order."""
    thresholds = thresholds or Thresholds()
    points = grid(axes)
    tasks = [(base.as_dict(), i, v) for i, v in enumerate(points)]
    results = []
    report = progress or (lambda done, total: None)
    if jobs <= 1:
        ctx = Context.create(optimize, thresholds, urdf)
        for t in tasks:
            results.append(evaluate_point(*t, ctx=ctx))
            report(len(results), len(tasks))
    else:
        mp = multiprocessing.get_context("fork" if sys.platform != "win32" else "spawn")
        with ProcessPoolExecutor(jobs, mp_context=mp, initializer=_init_worker,
                                 initargs=(optimize, thresholds, urdf)) as pool:
            for r in pool.map(_call, tasks, chunksize=max(1, len(tasks) // (8 * jobs))):
                results.append(r)
                report(len(results), len(tasks))
    return results


def csv_rows(results: list[dict], axes: list[Axis]):
    names = [a.name for a in axes]
    yield ["point", *names, *RESULT_COLUMNS[1:]]
    for r in results:
        m = r.get("margins", {})

        def cell(k, m=m):
            return "" if k not in m else f"{m[k]:.6g}"

        yield [r["point"], *[r["params"][n] for n in names], r["status"], cell("zmp"), cell("joint_limit"),
               cell("singular"), cell("peak_joint_speed"), "" if "bus_fits" not in r else str(r["bus_fits"]).lower(),
               " ".join(sorted({f["check"] for f in r.get("failures", [])})), r["reason"] or ""]
