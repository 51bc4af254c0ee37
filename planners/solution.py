"""What the optimiser hands back: the solver's point, one solve, the active constraints, the
verified result (docs/optimizer.md)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..verdict.summary import Evaluation, Summary
from .params import GaitParams
from .problem import SHAPE, TIMING


@dataclass(frozen=True)
class Point:
    """Where a solve ended: the decision variables by name, the smallest ZMP margin of the
    solver's model (m), the constraints' duals (a warm start's) and the objective's value."""

    values: dict
    margin: float
    lam_g: np.ndarray = field(repr=False)
    objective: float


@dataclass(frozen=True)
class Active:
    """A constraint at its bound: its group (``zmp``, ``limits``, ``speed``, ``reach``,
    ``torque``, ``ankle`` or ``bound``), the joint (or variable) it is about, and the table
    time of its worst instant (s; None for a bound on a parameter)."""

    name: str
    joint: str
    t: float | None = None

    def __str__(self) -> str:
        if self.name == "bound":
            return f"bound {self.joint}"
        where = f" {self.joint}" if self.joint else ""
        return f"{self.name}{where} at t = {self.t:.2f} s" if self.t is not None else f"{self.name}{where}"

    def as_dict(self) -> dict:
        return {"name": self.name, "joint": self.joint, "t": self.t}


@dataclass(frozen=True)
class Attempt:
    """One IPOPT solve: whether it converged, its status, iterations and time, the point it
    ended at, and each constraint group's rows there (``GROUPS``, the instants' slacks, the
    margin)."""

    ok: bool
    status: str
    iterations: int
    solve_time: float
    point: Point
    value: dict = field(repr=False)


@dataclass
class Result:
    table: Any  # robonova.table.GaitTable
    params: GaitParams
    initial: GaitParams
    objective: str
    status: str
    success: bool
    iterations: int
    solve_time: float
    model_zmp_margin: float
    evaluation: Evaluation  # the final table's, from which ``verified`` comes
    verified: Summary  # the final table's summary, as robonova check judges it
    active: list = field(default_factory=list)  # Active
    found: Point | None = field(default=None, repr=False)  # the solver's point (warm starts)
    blocking: str = ""  # why it failed, when it did
    tightened: int = 0  # re-solves with the bounds tightened by the verification's shortfall

    def meta(self) -> dict:
        v = self.verified
        verified = {"zmp_margin": v.min_zmp_margin.value, "joint_limit_margin": v.min_joint_limit_margin.value,
                    "singular_margin": v.min_singular_margin.value, "peak_joint_speed": v.peak_joint_speed.value,
                    "peak_torque_ratio": v.peak_torque_ratio.value, "peak_torque_joint": v.peak_torque_ratio.joint,
                    "bus_fits": v.bus.fits}
        return {"objective": self.objective, "status": self.status, "iterations": self.iterations,
                "solve_time_s": self.solve_time, "model_min_zmp_margin": self.model_zmp_margin,
                "optimized": {k: getattr(self.params, k) for k in SHAPE + TIMING},
                "initial": {k: getattr(self.initial, k) for k in SHAPE + TIMING},
                "active_constraints": [a.as_dict() for a in self.active], "verified": verified,
                "tightened": self.tightened, "rotational_inertia_in_solver": False}


class Infeasible(Exception):
    """The solver's point is outside the planner's own bounds (``reason``: which, in one line)."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


class Beaten(Exception):
    """A start's solve did not converge while a verified pass is already kept: it cannot win."""
