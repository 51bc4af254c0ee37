"""Robustness runs: the same table over drawn contact, mass, servo and bus figures.

Run i draws its figures from ``numpy.random.SeedSequence(seed).spawn(runs)[i]`` (per run,
not per worker), and every run is a pure function of (table, its ``SimParams``), so
``jobs=k`` (or any ``concurrent.futures.Executor`` passed in: runs are *submitted* to it,
e.g. a Dask cluster's, docs/cluster.md) gives exactly the results of the serial loop. A run
that raises, or whose worker process dies again when re-run alone (``robonova.parallel``), is
kept as an error (``RobustResult.errors``) and counts as not walked.

The ranges (``Ranges``), each uniform unless stated:

- floor friction 0.5 .. 1.0
- friction cone: pyramidal or elliptic (even odds); impratio 1 .. 10, log-uniform (MuJoCo
  uses it with elliptic cones only)
- contact time constant solref[0] 5 .. 20 ms, never below 2 × timestep
- torso mass × 0.8 .. 1.2 (its inertia scales with it)
- servo position gain: the servo record's ``position_gain_range``
- supply voltage: the servo record's ``voltage_range`` (stall torque and back-EMF damping
  follow it, as ``Servo.stall_torque(voltage)`` says)
- command latency 0 .. 20 ms (added to every command's arrival)
"""

from __future__ import annotations

import math
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput
from ..parallel import Processes, run_all
from ..robot import calibration
from ..robot import robot_data as _rd
from . import simulate
from .metrics import Criteria, RunResult
from .model import SimParams


@dataclass(frozen=True)
class Ranges:
    friction: tuple[float, float] = (0.5, 1.0)
    cones: tuple[str, ...] = ("pyramidal", "elliptic")
    impratio: tuple[float, float] = (1.0, 10.0)  # log-uniform
    contact_time: tuple[float, float] = (0.005, 0.02)  # s, solref[0]
    torso_mass_scale: tuple[float, float] = (0.8, 1.2)
    position_gain: tuple[float, float] | None = None  # None: servo.position_gain_range
    voltage: tuple[float, float] | None = None  # None: servo.voltage_range
    latency: tuple[float, float] = (0.0, 0.02)  # s

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def draw(base: SimParams, rng: np.random.Generator, servo, ranges: Ranges | None = None) -> SimParams:
    """One run's ``SimParams``: ``base`` with the drawn figures (a fixed order of draws)."""
    r = ranges or Ranges()
    gain = r.position_gain or servo.position_gain_range
    volt = r.voltage or servo.voltage_range
    friction = rng.uniform(*r.friction)
    cone = r.cones[int(rng.integers(len(r.cones)))]
    impratio = math.exp(rng.uniform(math.log(r.impratio[0]), math.log(r.impratio[1])))
    contact = max(rng.uniform(*r.contact_time), 2 * base.timestep)
    mass = rng.uniform(*r.torso_mass_scale)
    kp = rng.uniform(*gain)
    voltage = rng.uniform(*volt)
    latency = rng.uniform(*r.latency)
    return base.replace(friction=float(friction), cone=cone, impratio=float(impratio),
                        solref=(float(contact), base.solref[1]), torso_mass_scale=float(mass),
                        position_gain=float(kp), voltage=float(voltage), latency=float(latency))


def draws(base: SimParams, runs: int, seed: int, servo, ranges: Ranges | None = None) -> list[SimParams]:
    if runs < 1:
        raise InvalidInput(f"--runs {runs}: must be >= 1")
    children = np.random.SeedSequence(seed).spawn(runs)
    return [draw(base, np.random.default_rng(c), servo, ranges) for c in children]


@dataclass(frozen=True)
class RobustResult:
    seed: int
    runs: tuple[RunResult | None, ...]  # None: the run failed (see errors)
    ranges: Ranges
    errors: tuple[tuple[int, str], ...] = ()  # (run, why) of the runs that could not be computed

    @property
    def share_walked(self) -> float:
        return sum(r is not None and r.walked for r in self.runs) / len(self.runs)

    @property
    def share_flat(self) -> float:
        return sum(r is not None and r.walked and r.feet_flat for r in self.runs) / len(self.runs)

    @property
    def worst_index(self) -> int | None:
        """Falls first (the earliest), then other failures, then the largest peak tilt; among
        the runs computed (None: none was)."""
        def badness(i: int):
            r = self.runs[i]
            assert r is not None
            return (r.walked, math.inf if r.fall_time is None else r.fall_time, -r.peak_tilt)
        computed = [i for i, r in enumerate(self.runs) if r is not None]
        return min(computed, key=badness) if computed else None

    @property
    def worst(self) -> RunResult | None:
        i = self.worst_index
        return None if i is None else self.runs[i]

    def to_json(self) -> dict:
        return {"seed": self.seed, "runs": len(self.runs), "share_walked": self.share_walked,
                "share_walked_flat": self.share_flat, "worst_run": self.worst_index,
                "ranges": self.ranges.as_dict(), "results": [None if r is None else r.to_json() for r in self.runs],
                "errors": [{"run": i, "error": e} for i, e in self.errors]}


def one_run(table, params: SimParams, calib, ideal, targets, urdf_text, servo, criteria,
            robot_data=None) -> RunResult:
    """A single run (a top-level function: picklable for process pools)."""

    return simulate(table, params, calib=calib, ideal=ideal, targets=targets, urdf_text=urdf_text,
                    servo=servo, criteria=criteria, robot_data=robot_data)


def run_many(table, runs: int, seed: int, base: SimParams | None = None, ranges: Ranges | None = None,
             calib=None, ideal: bool = False, targets=None, urdf_text: str | None = None, servo=None,
             criteria: Criteria | None = None, jobs: int = 1, executor: Executor | None = None,
             on_run=None, robot_data=None) -> RobustResult:
    """``runs`` runs of ``table``; ``executor`` (or ``jobs`` > 1 processes) runs them in parallel
    with the same results. ``on_run(i, result, error)`` is called as each run finishes (``result``
    None and ``error`` a line when it failed)."""

    data = _rd.load(robot_data)
    servo = servo or data.servo
    calib = calib or calibration.load()
    if jobs < 1:
        raise InvalidInput(f"--jobs {jobs}: must be >= 1")
    plist = draws(base or SimParams(), runs, seed, servo, ranges)
    calls = ((i, (table, p, calib, ideal, targets, urdf_text, servo, criteria, data)) for i, p in enumerate(plist))
    results: list[RunResult | None] = [None] * runs
    errors: dict[int, str] = {}

    def done(i, r, error):
        results[i] = r
        if error is not None:
            errors[i] = error
        if on_run is not None:
            on_run(i, r, error)

    own = executor is None and jobs > 1
    pool = Processes(jobs) if own else executor
    try:
        run_all(one_run, calls, pool, done)
    finally:
        if own and pool is not None:
            pool.shutdown()
    return RobustResult(int(seed), tuple(results), ranges or Ranges(), tuple(sorted(errors.items())))
