"""Plan and judge every point of a parameter grid (``robonova sweep``).

A grid axis is ``name=start:stop:count`` (``count`` evenly spaced values, ends included)
over the gait parameters' names. Every point becomes one result, whether it passes,
fails (margins) or could not be planned (invalid parameters, out of reach, solver), and a
point that raises anything else becomes an error row naming it: the sweep goes on. With
``simulate_runs``, each planned point is also played ``simulate_runs`` times on the simulated
robot with drawn figures (``robonova.sim.robust``): the share that walked and the worst run.

Points are submitted to a ``concurrent.futures.Executor`` (``robonova.sweeps.executors``:
local processes, or a Dask cluster); each point carries the whole ``SweepSpec`` and its grid
index, and its robustness seeds come from (seed, index), so results are identical whichever
executor runs them and in whatever order they finish. docs/schemas.md, "Sweeps".
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from ..errors import InvalidInput, OptimizationError, OutOfReach, ParameterError, RobonovaError
from ..parallel import RETRIES, Processes, duration, run_all
from ..planners import plan as planner
from ..planners.optimize import Optimizer
from ..planners.params import NAMES, GaitParams
from ..robot import load
from ..robot.robot import from_text
from ..sim.robust import run_many
from ..verdict.check import Thresholds, judge
from .row import RESULT_COLUMNS, Status, SweepResult, counts

#: the most grid points a sweep takes unless raised (``--max-points``)
MAX_POINTS = 10_000
#: the most values one axis takes (bounded before any allocation)
MAX_AXIS = 100_000
#: rough cost of a point (s, one core): planned, optimised, one simulated run of a walk
COST = {"plan": 0.05, "optimize": 5.0, "simulate_run": 3.0}


@dataclass(frozen=True)
class Axis:
    name: str
    values: tuple


def parse_axis(spec: str) -> Axis:
    """``name=start:stop:count`` -> an Axis (count evenly spaced values, ends included)."""
    if not isinstance(spec, str):
        raise InvalidInput(f"--param {spec!r}: expected the text name=start:stop:count, e.g. step_length=0.01:0.07:7")
    name, sep, rng = spec.partition("=")
    name = name.strip().replace("-", "_")
    if not sep:
        raise InvalidInput(f"--param {spec!r}: expected name=start:stop:count, e.g. step_length=0.01:0.07:7")
    if name not in NAMES or name == "first_foot":
        raise InvalidInput(f"--param {spec!r}: unknown gait parameter {name!r}; sweepable: "
                           f"{', '.join(n for n in NAMES if n != 'first_foot')}")
    parts = rng.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except (ValueError, IndexError, OverflowError):
        raise InvalidInput(f"--param {spec!r}: expected name=start:stop:count with numbers, "
                           "count a whole number") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise InvalidInput(f"--param {spec!r}: start and stop must be finite numbers")
    if not 1 <= count <= MAX_AXIS:
        raise InvalidInput(f"--param {spec!r}: count must be 1..{MAX_AXIS}")
    values = np.linspace(start, stop, count)
    if name == "steps":
        if not np.allclose(values, np.round(values)):
            raise InvalidInput(f"--param {spec!r}: steps takes whole numbers")
        return Axis(name, tuple(int(round(v)) for v in values))
    return Axis(name, tuple(float(v) for v in values))


def grid_size(axes: Iterable[Axis]) -> int:
    return math.prod(len(a.values) for a in axes)


@dataclass(frozen=True)
class SweepSpec:
    """Everything a point needs, picklable: sent with every point to any worker."""

    base: dict  # GaitParams.as_dict() of the preset, --config and flags
    axes: tuple[Axis, ...]
    thresholds: Thresholds = field(default_factory=Thresholds)
    optimize: dict | None = None  # Optimizer.solve keyword arguments, or None: the parametric plan
    simulate_runs: int = 0
    seed: int = 0
    urdf_text: str | None = None  # the robot (None: the shipped URDF)
    robot_data: Any = None  # robot_data.RobotData the robot carries (None: the shipped figures)

    def __post_init__(self):
        names = [a.name for a in self.axes]
        if len(set(names)) != len(names):
            raise InvalidInput(f"--param names a parameter twice: {names}")

    @property
    def size(self) -> int:
        return grid_size(self.axes)

    def point(self, index: int) -> dict:
        """The values of grid point ``index`` (row-major over the axes, the first axis slowest)."""
        values, rest = {}, index
        for a in reversed(self.axes):
            rest, k = divmod(rest, len(a.values))
            values[a.name] = a.values[k]
        return {a.name: values[a.name] for a in self.axes}

    def fingerprint(self) -> str:
        """A hash of what determines the results (a resumed sweep must match it)."""
        data = {"base": self.base, "axes": [[a.name, list(a.values)] for a in self.axes],
                "thresholds": asdict(self.thresholds), "optimize": self.optimize,
                "simulate_runs": self.simulate_runs, "seed": self.seed,
                "urdf": hashlib.sha256((self.urdf_text or "").encode()).hexdigest(),
                **({"robot_data": self.robot_data.sha256} if self.robot_data is not None else {}),
                "columns": list(RESULT_COLUMNS)}
        return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()

    def estimate(self, jobs: int) -> float:
        """Rough wall time (s) of the whole sweep on ``jobs`` processes."""
        per = COST["optimize" if self.optimize is not None else "plan"] + self.simulate_runs * COST["simulate_run"]
        return self.size * per / max(1, jobs)


def check_size(spec: SweepSpec, max_points: int, jobs: int) -> None:
    """Refuse a grid larger than ``max_points`` before anything is allocated, with its cost."""
    if spec.size > max_points:
        raise InvalidInput(f"the grid has {spec.size} points (more than --max-points {max_points}): about "
                           f"{_duration(spec.estimate(jobs))} on {jobs} process{'es' if jobs > 1 else ''}; "
                           "use fewer or coarser --param axes, or raise --max-points")


def check_points(spec: SweepSpec) -> None:
    """Refuse a grid none of whose points has valid parameters, before anything is computed
    (``InvalidInput`` naming the first point's fault): it would give only ``invalid`` rows."""
    first = None
    for i in range(spec.size):
        try:
            GaitParams(**{**spec.base, **spec.point(i)})
            return
        except ParameterError as e:
            first = first or e
    if first is not None:
        raise InvalidInput(f"no point of the grid has valid parameters ({spec.size} point{'s' if spec.size > 1 else ''}); "
                           f"point 0: {first}")


_duration = duration


# --- one point ----------------------------------------------------------------------------

class _Context:
    """What every point of a sweep needs in one process: the robot and (with --optimize) one
    optimiser whose CasADi graph is built once; each point is still solved cold, from its own
    parametric walk, so that results do not depend on which points a process got."""

    def __init__(self, urdf_text: str | None, optimize: bool, robot_data=None):
        self.robot = load(free_flyer=True, robot_data=robot_data) if urdf_text is None else \
            from_text(urdf_text, free_flyer=True, robot_data=robot_data)
        self.optimizer = None
        if optimize:
            self.optimizer = Optimizer(self.robot)


def _context(urdf_text: str | None, optimize: bool, robot_data=None) -> _Context:
    """One per process, thread and robot (a Dask worker may run points in several threads; an
    optimiser is not shared between them)."""
    main = threading.current_thread() is threading.main_thread()  # so forked processes inherit it
    return _context_of(urdf_text, optimize, 0 if main else threading.get_ident(), robot_data)


@lru_cache(maxsize=16)
def _context_of(urdf_text: str | None, optimize: bool, thread: int, robot_data=None) -> _Context:
    return _Context(urdf_text, optimize, robot_data)


def _prepare(spec: SweepSpec, index: int) -> None:
    """Build (and on first use compile, docs/optimizer.md) the optimiser's problem here, before
    the workers start: local worker processes are forked from this one and inherit it, instead
    of each compiling the same functions at once."""
    try:
        p = GaitParams(**{**spec.base, **spec.point(index)})
    except ParameterError:
        return  # that point becomes its own error row
    ctx = _context(spec.urdf_text, True, spec.robot_data)
    assert ctx.optimizer is not None
    ctx.optimizer.prepare(p, (spec.optimize or {}).get("objective", "margin"))


def evaluate_point(spec: SweepSpec, index: int) -> SweepResult:
    """The result of grid point ``index`` (never raises for the point's own failures)."""
    values = spec.point(index)

    def not_planned(status: Status, e: Exception) -> SweepResult:
        return SweepResult(index, values, status, str(e))

    try:
        p = GaitParams(**{**spec.base, **values})
    except ParameterError as e:
        return not_planned(Status.INVALID, e)
    ctx = _context(spec.urdf_text, spec.optimize is not None, spec.robot_data)
    try:
        if ctx.optimizer is not None:
            r = ctx.optimizer.solve(p, warm=False, **(spec.optimize or {}))
            table, ev = r.table, r.evaluation
        else:
            table, ev = planner.plan_evaluated(p, ctx.robot)
    except OutOfReach as e:
        return not_planned(Status.UNREACHABLE, e)
    except OptimizationError as e:
        return not_planned(Status.NOT_OPTIMISED, e)
    except RobonovaError as e:
        return not_planned(Status.NOT_PLANNED, e)
    report = judge(ev, spec.thresholds)
    return SweepResult(
        index, values, Status.PASS if report.ok else Status.FAIL,
        margins={"zmp": report.min_zmp_margin.value, "joint_limit": report.min_joint_limit_margin.value,
                 "singular": report.min_singular_margin.value, "peak_joint_speed": report.peak_joint_speed.value,
                 "peak_torque_ratio": report.peak_torque_ratio.value},
        bus_fits=report.bus.fits, failures=tuple(asdict(f) for f in report.failures or ()),
        simulation=_simulate(table, spec, index, ctx) if spec.simulate_runs else None)


def point_seed(seed: int, index: int) -> int:
    """The robustness seed of grid point ``index``: from (seed, index), whoever runs it."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def _simulate(table, spec: SweepSpec, index: int, ctx: _Context) -> dict:
    rb = run_many(table, spec.simulate_runs, point_seed(spec.seed, index), urdf_text=ctx.robot.urdf_text,
                  robot_data=ctx.robot.robot_data)
    worst = rb.worst
    if worst is None:  # not one run could be computed
        i, why = rb.errors[0]
        return {"runs": len(rb.runs), "share_walked": 0.0, "share_flat": 0.0, "worst_run": i,
                "worst": f"failed: {why}", "failed_runs": len(rb.errors)}
    return {"runs": len(rb.runs), "share_walked": rb.share_walked, "share_flat": rb.share_flat,
            "worst_run": rb.worst_index, "failed_runs": len(rb.errors),
            "worst": "; ".join(worst.reasons) or f"walked, peak tilt {math.degrees(worst.peak_tilt):.1f} deg"}


# --- the grid ------------------------------------------------------------------------------

def error_row(spec: SweepSpec, index: int, reason: str) -> SweepResult:
    """The result of a point whose evaluation itself failed (a worker died, a bug): ``failed``."""
    return SweepResult(index, spec.point(index), Status.FAILED, reason)


def run(spec: SweepSpec, executor: Executor | None = None, done: Iterable[int] = (),
        on_result: Callable[[SweepResult], None] | None = None,
        point: Callable[[SweepSpec, int], SweepResult] | None = None,
        retries: int = RETRIES) -> list[SweepResult]:
    """Every point not in ``done``, as results (in the order they finish; each also passed to
    ``on_result`` as it arrives). Without an executor the points run here, one after another.
    A point that raises, or whose worker dies (``retries`` times, ``robonova.parallel``),
    becomes an error row naming it. ``point`` is what computes one (``evaluate_point``)."""
    skip = set(done)
    todo = [i for i in range(spec.size) if i not in skip]
    out: list[SweepResult] = []
    if spec.optimize is not None and todo and isinstance(executor, Processes):
        _prepare(spec, todo[0])

    def deliver(i, r, error):
        if error is not None:
            r = error_row(spec, i, error)
        out.append(r)
        if on_result is not None:
            on_result(r)

    run_all(point or evaluate_point, ((i, (spec, i)) for i in todo), executor, deliver, retries)
    return out


# --- rows -----------------------------------------------------------------------------------

def header(spec: SweepSpec) -> list[str]:
    return ["point", *[a.name for a in spec.axes], *RESULT_COLUMNS]


def csv_row(spec: SweepSpec, r: SweepResult) -> list[str]:
    """``r``'s CSV form under ``header(spec)``."""
    return r.csv_row([a.name for a in spec.axes])


__all__ = ["Axis", "MAX_POINTS", "RESULT_COLUMNS", "Status", "SweepResult", "SweepSpec", "check_points", "check_size",
           "counts", "csv_row", "error_row", "evaluate_point", "grid_size", "header", "parse_axis", "point_seed", "run"]
