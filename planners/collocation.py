"""The walk's modelled steps and their collocation instants: what the optimiser's graph holds
of a walk (docs/optimizer.md, "Collocation instants", "Walks in every direction").

A step that is the same motion relative to its support foot as an earlier one (its support side,
lift-off, landing and own times) repeats it, so each new step is modelled once (``segments``),
around its own support foot at the origin; its collocation instants sit at fixed fractions of
every phase (an instant's phase, hence its support polygon, does not change with the
parameters), a turning step's scissor (its double support before the step proper, ``pre`` s) one
more phase of ``SCISSOR_POINTS`` instants (docs/optimizer.md, "Turning walks"). The parametrized
walk's x offsets are kept as multiples of step_length, which stays an input of the graph; a
footstep plan's are its own numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from . import footsteps as fs

#: collocation instants per phase: (double, single, double)
POINTS = (3, 10, 3)
#: collocation instants in a turning step's scissor (a double support where the yaw rate peaks)
SCISSOR_POINTS = 5
SCISSOR = -1  # the scissor's phase index
EDGE = 1e-3  # fraction of a phase kept away from its ends (accelerations jump there)
#: (start, length) of each phase of a segment, as coefficients of (scissor time, step time, double
#: support): (start's, start's, start's, length's, length's, length's); the step proper after the scissor
_PHASE = {SCISSOR: (0, 0, 0, 1, 0, 0), 0: (1, 0, 0, 0, 0, 0.5), 1: (1, 0, 0.5, 0, 1, -1), 2: (1, 1, -0.5, 0, 0, 0.5)}


def phase_instants(scissor: bool = False) -> list[tuple[int, float]]:
    """(phase index, fraction in the phase) of every collocation instant of a segment: the
    scissor's (``SCISSOR``, a turning step's), then the step proper's phases 0/1/2."""
    out = []
    for ph, n in ([(SCISSOR, SCISSOR_POINTS)] if scissor else []) + list(enumerate(POINTS)):
        out += [(ph, EDGE + (1 - 2 * EDGE) * k / (n - 1)) for k in range(n)]
    return out


class _UnitStep:
    """The gait parameters with a step length of 1 m: the parametrized walk's steps placed in
    units of step_length (each x offset is a multiple of it)."""

    step_length = 1.0

    def __init__(self, p):
        self._p = p

    def __getattr__(self, name):
        return getattr(self._p, name)


@dataclass(frozen=True)
class Modelled:
    """One modelled step: a step of the walk, and every later step that is the same motion
    relative to its support foot. ``index``: the first step of the walk it stands for;
    ``start``, ``land``: the swing sole's (x, x per step_length, y) at lift-off and touch-down
    relative to the support sole (m, m/m, m); its own step and double-support times (s; None:
    the parameters', variables of the solver), the step proper's (without the scissor); its turn
    (rad), its scissor per hip_half_width (``footsteps.scissor`` / l_c: held, with l_c free) and
    the scissor's time (s; 0: the step does not turn)."""

    support: str
    index: int
    start: tuple[float, float, float]
    land: tuple[float, float, float]
    step_time: float | None = None
    double_support_time: float | None = None
    turn: float = 0.0
    cut_per_width: float = 0.0
    pre: float = 0.0

    @property
    def motion(self) -> tuple:
        """What the graph holds of it: all but ``index`` (where in the walk it first comes)."""
        return (self.support, self.start, self.land, self.step_time, self.double_support_time, self.turn,
                self.cut_per_width, self.pre)


def _m(v: float) -> float:
    """A placed offset rounded to 1e-12 m: the same step placed after others compares equal."""
    return round(float(v), 12) + 0.0


def segments(p0, footsteps=None) -> list[Modelled]:
    """The modelled steps of the walk of ``footsteps`` (a ``footsteps.FootstepPlan``; None: the
    parametrized walk of ``p0``, ``footsteps.from_params``), each once: every step that is the
    same motion relative to its support foot as an earlier one (its side, lift-off, landing and
    timing) repeats it. Each is modelled around its own support foot at the origin: margins,
    limits and speeds do not change with where on the floor a step is taken. The parametrized
    walk's x offsets are multiples of step_length (an input of the graph: one problem serves
    every step length); a footstep plan's are its own."""
    if footsteps is None:
        plan, per_length = fs.from_params(p0), True
        placed = fs.from_params(_UnitStep(p0)).place(p0)
    else:
        plan, per_length = footsteps.closed(), False
        placed = plan.place(p0)
    out, seen = [], set()
    for i, (s, step) in enumerate(zip(placed, plan.closed().steps)):
        def offset(xy):
            return (0.0, _m(xy[0]), _m(xy[1])) if per_length else (_m(xy[0]), 0.0, _m(xy[1]))

        cut = _m(fs.scissor(step.dtheta, s.swing, p0) / p0.hip_half_width)
        m = Modelled(s.support, i, offset(s.start), offset(s.land), step.step_time, step.double_support_time,
                     float(step.dtheta), cut, float(s.pre))
        if m.motion not in seen:
            seen.add(m.motion)
            out.append(m)
    return out


def own_times(footsteps) -> tuple[tuple[float, bool], ...]:
    """(step time, whether its double support is the parameters') of each distinct step time a
    footstep plan's steps set themselves (the optimiser bounds the timing variables by each)."""
    if footsteps is None:
        return ()
    out = {(s.step_time, s.double_support_time is None) for s in footsteps.closed().steps if s.step_time is not None}
    return tuple(sorted(out))


#: the rows of an instant's coefficients (``walk_instant``'s c): the support side's sign; the
#: swing sole's lift-off and landing (x, x per step_length, y); the step's times as
#: (per parameter, own) pairs; the turn (rad), the scissor per hip_half_width and its time (s);
#: the phase's start and length (coefficients of the scissor, step and double-support times);
#: the fraction in the phase; 1 for the motion ``zmp_lag`` earlier
COEFFICIENTS = ("sig", "start_x", "start_x_per_length", "start_y", "land_x", "land_x_per_length", "land_y",
                "step_time_per", "step_time_own", "double_support_per", "double_support_own",
                "turn", "cut_per_width", "pre", "a_pre", "a0", "a1", "b_pre", "b0", "b1", "frac", "lagged")
_LAGGED = COEFFICIENTS.index("lagged")


@dataclass(frozen=True)
class Instants:
    """The collocation instants of a problem: coefficients (``COEFFICIENTS``, n) of
    ``walk_instant``, each instant's support ("left", "right" or "double") and contact flags
    (2, n), and the footstep plan they are of (None: the parametrized walk)."""

    coefficients: np.ndarray
    support: tuple[str, ...]
    contact: np.ndarray
    footsteps: Any = None

    @property
    def n(self) -> int:
        return len(self.support)


def instants(p0, footsteps=None) -> Instants:
    C, support, contact = [], [], []
    for m in segments(p0, footsteps):
        sig = 1.0 if m.support == "left" else -1.0
        tp = (1.0, 0.0) if m.step_time is None else (0.0, m.step_time)
        tds = (1.0, 0.0) if m.double_support_time is None else (0.0, m.double_support_time)
        for ph, frac in phase_instants(m.pre > 0):
            C.append([sig, *m.start, *m.land, *tp, *tds, m.turn, m.cut_per_width, m.pre, *_PHASE[ph], frac, 0.0])
            support.append(m.support if ph == 1 else "double")
            contact.append([1.0, 1.0] if ph != 1 else [float(m.support == "left"), float(m.support == "right")])
    return Instants(np.array(C).T, tuple(support), np.array(contact).T, footsteps)


def instant_times(p, at: Instants) -> np.ndarray:
    """The table time (s) of every instant of ``at`` for the walk ``p``: the start of the first
    step its modelled step stands for, plus its place in that step (a turning step's scissor first)."""
    placed = (at.footsteps.closed() if at.footsteps is not None else fs.from_params(p)).place(p)
    c = dict(zip(COEFFICIENTS, at.coefficients))
    first = np.concatenate([[m.index] * (sum(POINTS) + (SCISSOR_POINTS if m.pre > 0 else 0))
                            for m in segments(p, at.footsteps)]).astype(int)
    t0 = np.array([placed[i].t0 for i in first])
    pre = np.array([placed[i].pre for i in first])
    tds = np.array([placed[i].double_support_time for i in first])
    tp = np.array([placed[i].step_time for i in first]) - pre
    return t0 + c["a_pre"] * pre + c["a0"] * tp + c["a1"] * tds + c["frac"] * (c["b_pre"] * pre + c["b0"] * tp
                                                                            + c["b1"] * tds)


def instant_time(p, at: Instants, k: int) -> float:
    """The table time (s) of instant ``k`` of ``at`` for the walk ``p`` (``instant_times``)."""
    return float(instant_times(p, at)[k])
