"""Robustness runs: the same table over drawn contact, mass, servo and bus figures.

Run i draws its figures from ``numpy.random.SeedSequence(seed).spawn(runs)[i]`` (per run,
not per worker), and every run is a pure function of (table, its ``SimParams``), so
``jobs=k`` (or any ``concurrent.futures.Executor`` passed in: runs are *submitted* to it)
gives exactly the results of the serial loop.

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
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInput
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
    runs: tuple[RunResult, ...]
    ranges: Ranges

    @property
    def share_walked(self) -> float:
        return sum(r.walked for r in self.runs) / len(self.runs)

    @property
    def share_flat(self) -> float:
        return sum(r.walked and r.feet_flat for r in self.runs) / len(self.runs)

    @property
    def worst_index(self) -> int:
        """Falls first (the earliest), then other failures, then the largest peak tilt."""
        def badness(r: RunResult):
            return (r.walked, math.inf if r.fall_time is None else r.fall_time, -r.peak_tilt)
        return min(range(len(self.runs)), key=lambda i: badness(self.runs[i]))

    @property
    def worst(self) -> RunResult:
        return self.runs[self.worst_index]

    def to_json(self) -> dict:
        return {"seed": self.seed, "runs": len(self.runs), "share_walked": self.share_walked,
                "share_walked_flat": self.share_flat, "worst_run": self.worst_index,
                "ranges": self.ranges.as_dict(), "results": [r.to_json() for r in self.runs]}


def one_run(table, params: SimParams, calib, ideal, targets, urdf_text, servo, criteria) -> RunResult:
    """A single run (a top-level function: picklable for process pools)."""
    from . import simulate

    return simulate(table, params, calib=calib, ideal=ideal, targets=targets, urdf_text=urdf_text,
                    servo=servo, criteria=criteria)


def run_many(table, runs: int, seed: int, base: SimParams | None = None, ranges: Ranges | None = None,
             calib=None, ideal: bool = False, targets=None, urdf_text: str | None = None, servo=None,
             criteria: Criteria | None = None, jobs: int = 1, executor: Executor | None = None,
             progress=None) -> RobustResult:
    """``runs`` runs of ``table``; ``executor`` (or ``jobs`` > 1 processes) runs them in parallel
    with the same results. ``progress(done, total)`` is called as runs finish."""
    from ..model import calibration, robot_data

    servo = servo or robot_data.load().servo
    calib = calib or calibration.load()
    if jobs < 1:
        raise InvalidInput(f"--jobs {jobs}: must be >= 1")
    plist = draws(base or SimParams(), runs, seed, servo, ranges)
    args = [(table, p, calib, ideal, targets, urdf_text, servo, criteria) for p in plist]
    results: list[RunResult | None] = [None] * runs
    own = executor is None and jobs > 1
    pool = ProcessPoolExecutor(max_workers=jobs) if own else executor
    try:
        if pool is None:
            for i, a in enumerate(args):
                results[i] = one_run(*a)
                if progress:
                    progress(i + 1, runs)
        else:
            futures = {pool.submit(one_run, *a): i for i, a in enumerate(args)}
            for done, f in enumerate(as_completed(futures), 1):
                results[futures[f]] = f.result()
                if progress:
                    progress(done, runs)
    finally:
        if own and pool is not None:
            pool.shutdown()
    return RobustResult(int(seed), tuple(r for r in results if r is not None), ranges or Ranges())
