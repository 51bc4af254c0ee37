"""A walk as a sequence of footsteps: where each swing foot lands relative to its support foot.

A ``Step`` is one segment of the walk (one step time): the swing foot lands ``dx`` ahead of
the support foot (negative: behind) and ``dy`` to the left of its place beside it (the
nominal lateral distance 2 l_c; negative: to the right), optionally with its own step and
double-support times. The first step starts from the feet side by side; a plan always ends
with them side by side again (``FootstepPlan.closed`` adds a closing step, dx = dy = 0,
if the last step is not one). The parametrized walk of ``GaitParams`` is one such plan
(``from_params``): ``steps + 1`` equal steps of ``step_length`` and a closing step, the
foot on the side of ``side_step`` stepping out by 2 ``side_step`` and the other closing up
beside it, so the torso moves ``side_step`` a step. ``walk.segments`` places the steps in the
world (docs/gait.md, "Footsteps: walking in every direction"). A plan file is TOML::

    first_foot = "left"            # optional: the parameters' first_foot
    [[step]]
    dx = 0.03                      # m
    [[step]]
    dx = 0.03
    dy = 0.0
    step_time = 1.2                # s, optional: the parameters' step_time
    double_support_time = 0.7      # s, optional

A step's ``dtheta`` (rad, + = counter-clockwise seen from above) turns the robot during the step.
The legs have no hip yaw, so a sole cannot turn relative to the torso: the robot turns by a
**scissor** before the step (``scissor_time`` of double support, the torso midway between the
feet), the swing sole sliding forward and the support sole back (or the reverse), both slipping
on the floor, which turns the robot about the feet's midpoint by ``slip_ratio`` of the rigid
turn the scissor would make (docs/gait.md, "Turning"); the step then lifts the swing foot and
lands it beside the support foot, parallel to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import datafile
from ..errors import ConfigError, ParameterError
from ..motion import turned

SIGN = {"left": 1, "right": -1}
STEP_KEYS = ("dx", "dy", "dtheta", "step_time", "double_support_time")
#: the most steps a plan may hold (bounded before anything is planned)
MAX_STEPS = 1000
#: rad: the largest turn a step may ask for (its scissor must stay within the legs' reach)
MAX_TURN = math.radians(20.0)


@dataclass(frozen=True)
class Step:
    """Where the swing foot lands relative to the support foot (m, rad), and the step's timing
    (s; None: the gait parameters')."""

    dx: float = 0.0
    dy: float = 0.0
    dtheta: float = 0.0
    step_time: float | None = None
    double_support_time: float | None = None

    @property
    def closing(self) -> bool:
        """Lands the feet side by side (a turning step may: it turns before the swing lifts)."""
        return self.dx == 0 and self.dy == 0


@dataclass(frozen=True)
class Placed:
    """One step placed in the world: its support and swing sides, the support sole's world
    position at the step's start, the swing sole's start and landing relative to it (m, in the
    support sole's frame), its start time and timing (s: ``step_time`` includes the scissor's
    ``pre``); the soles' yaw at the start, the turn the step makes (rad) and its scissor (m: how
    far the swing sole slides forward relative to the support sole, in contact, over the first
    ``pre`` s; the support slides back as far)."""

    support: str
    swing: str
    t0: float
    step_time: float
    double_support_time: float
    support_xy: tuple[float, float]
    start: tuple[float, float]  # the swing sole at lift-off, relative to the support sole
    land: tuple[float, float]  # the swing sole at touch-down, relative to the support sole
    yaw: float = 0.0  # rad: the soles' (and the torso's) yaw at the step's start
    turn: float = 0.0  # rad: the step's dtheta
    scissor: float = 0.0  # m: the swing sole's slide relative to the support sole (2 sigma)
    pre: float = 0.0  # s: the scissor's time, before the step proper


@dataclass(frozen=True)
class FootstepPlan:
    steps: tuple[Step, ...]
    first_foot: str  # the first swing foot

    def closed(self) -> FootstepPlan:
        """The plan ending with the feet side by side (a closing step added if needed)."""
        if self.steps and self.steps[-1].closing:
            return self
        return replace(self, steps=self.steps + (Step(),))

    def place(self, p) -> list[Placed]:
        """Each step in the world, for the gait parameters ``p`` (hip_half_width, slip_ratio, timing)."""
        lc = p.hip_half_width
        feet = {"left": np.array([0.0, lc]), "right": np.array([0.0, -lc])}
        yaw = 0.0
        swing = self.first_foot
        t0 = 0.0
        out = []
        for s in self.closed().steps:
            support = "right" if swing == "left" else "left"
            S = feet[support]
            start = rotate(feet[swing] - S, -yaw)
            land = (s.dx, -SIGN[support] * 2 * lc + s.dy)
            tp = p.step_time if s.step_time is None else s.step_time
            tds = p.double_support_time if s.double_support_time is None else s.double_support_time
            cut = scissor(s.dtheta, swing, p)
            pre = p.scissor_time if s.dtheta else 0.0
            tp += pre
            out.append(Placed(support, swing, t0, tp, tds, (float(S[0]), float(S[1])), (float(start[0]), float(start[1])),
                              land, yaw, s.dtheta, cut, pre))
            S1, yaw = support_after(S, start, yaw, s.dtheta, cut)
            feet[support] = S1
            feet[swing] = S1 + rotate(np.array(land), yaw)
            t0 += tp
            swing = support
        return out

    def duration(self, p) -> float:
        return sum(s.step_time for s in self.place(p))

    def displacement(self, p) -> tuple[float, float]:
        """The feet's midpoint at the end minus at the start (m): where the torso goes."""
        last = self.place(p)[-1]
        S1, yaw = support_after(np.array(last.support_xy), np.array(last.start), last.yaw, last.turn, last.scissor)
        mid = S1 + rotate(np.array(last.land), yaw) / 2
        return (float(mid[0]), float(mid[1]))

    def turn(self) -> float:
        """The plan's whole turn (rad, + = counter-clockwise)."""
        return float(sum(s.dtheta for s in self.steps))

    def as_list(self) -> list[dict]:
        """The steps as the sidecar records them (``meta["footsteps"]``)."""
        return [{k: v for k, v in (("dx", s.dx), ("dy", s.dy), ("dtheta", s.dtheta), ("step_time", s.step_time),
                                   ("double_support_time", s.double_support_time)) if v is not None}
                for s in self.closed().steps]


def rotate(v, yaw: float) -> np.ndarray:
    """The planar vector ``v`` turned by ``yaw`` (rad, counter-clockwise)."""
    return turned(np.asarray(v, dtype=float)[None, :2], yaw)[0]


def scissor(dtheta: float, swing: str, p) -> float:
    """How far the swing sole slides forward relative to the support sole (m, 2 sigma) to turn
    the robot by ``dtheta``: the rigid turn of a scissor of the feet ``2 l_c`` apart is
    (x_l - x_r) / (2 l_c), of which the soles' slip realises ``slip_ratio`` (docs/gait.md, "Turning")."""
    if dtheta == 0:
        return 0.0
    return SIGN[swing] * 2 * p.hip_half_width * dtheta / p.slip_ratio


def support_after(S, start, yaw: float, turn: float, cut: float) -> tuple[np.ndarray, float]:
    """The support sole's world position and the soles' yaw after a step's scissor: the feet turn
    by ``turn`` about their midpoint (which stays), the support sliding back by half the cut."""
    mid = np.asarray(S, dtype=float) + rotate(start, yaw) / 2
    rel = -np.asarray(start, dtype=float) / 2 - np.array([cut / 2, 0.0])
    return mid + rotate(rel, yaw + turn), yaw + turn


def from_params(p) -> FootstepPlan:
    """The parametrized walk as a footstep plan: ``steps + 1`` steps of ``step_length`` (the
    foot on ``side_step``'s side landing 2 |side_step| out, the other closing up beside it)
    and the closing step."""
    m = getattr(p, "side_step", 0.0)
    turn = getattr(p, "turn", 0.0)
    out = []
    swing = p.first_foot
    for _ in range(p.steps + 1):
        lead = m != 0 and SIGN[swing] == (1 if m > 0 else -1)
        out.append(Step(dx=p.step_length, dy=2 * m if lead else 0.0, dtheta=turn))
        swing = "right" if swing == "left" else "left"
    if out[-1].closing:  # a turn in place: the closing step turns too
        return FootstepPlan(tuple(out), p.first_foot)
    return FootstepPlan(tuple(out) + (Step(dtheta=turn),), p.first_foot)


def validate(plan: FootstepPlan, p) -> None:
    """Refuse a plan no walk can be planned from, naming the step and its bound."""
    if plan.first_foot not in SIGN:
        raise ParameterError("first_foot", plan.first_foot, "'left' or 'right'")
    if not plan.steps:
        raise ParameterError("footsteps", [], "at least one step")
    if len(plan.steps) > MAX_STEPS:
        raise ParameterError("footsteps", f"{len(plan.steps)} steps", f"at most {MAX_STEPS} steps")
    for i, s in enumerate(plan.steps, 1):
        where = f"step {i}"
        for name in STEP_KEYS:
            v = getattr(s, name)
            if v is None and name in ("step_time", "double_support_time"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ParameterError(f"{where} {name}", v, "a finite number (SI units)")
        if abs(s.dx) > 0.12:
            raise ParameterError(f"{where} dx", s.dx, "in [-0.12, 0.12] m")
        if abs(s.dy) > 0.1:
            raise ParameterError(f"{where} dy", s.dy, "in [-0.1, 0.1] m")
        if s.dtheta:
            k = p.scissor_time / p.sample_period
            if abs(k - round(k)) > 1e-9 * k:
                raise ParameterError(f"{where} dtheta", s.dtheta, f"a scissor_time ({p.scissor_time} s) that is a whole "
                                     f"multiple of sample_period = {p.sample_period} s, for a turning step")
        if abs(s.dtheta) > MAX_TURN:
            raise ParameterError(f"{where} dtheta", s.dtheta, f"in [-{MAX_TURN:.4g}, {MAX_TURN:.4g}] rad "
                                 f"({math.degrees(MAX_TURN):.0f}° a step)")
        tp = p.step_time if s.step_time is None else s.step_time
        tds = p.double_support_time if s.double_support_time is None else s.double_support_time
        if not 0.1 <= tp <= 10:
            raise ParameterError(f"{where} step_time", tp, "in [0.1, 10] s")
        if not 0 <= tds < tp:
            raise ParameterError(f"{where} double_support_time", tds, f"in [0, step_time = {tp}) s")
        n = tp / p.sample_period
        if abs(n - round(n)) > 1e-9 * n or round(n) < 4:
            raise ParameterError(f"{where} step_time", tp,
                                 f"a whole multiple (>= 4) of sample_period = {p.sample_period} s")
        if p.weight_shift_time is not None and p.weight_shift_time > tp / 2:
            raise ParameterError(f"{where} step_time", tp, f">= 2 weight_shift_time = {2 * p.weight_shift_time} s")


def load(path, p) -> FootstepPlan:
    """A footstep plan file (TOML, the module's docstring), for the gait parameters ``p``."""
    raw = datafile.load(path)
    datafile.check_keys(path, raw, ("first_foot", "step", "description"))
    first = raw.get("first_foot", p.first_foot)
    if first not in SIGN:
        raise ConfigError(f"{path}: first_foot must be 'left' or 'right', not {first!r}")
    rows = raw.get("step")
    if not isinstance(rows, list) or not rows or not all(isinstance(r, dict) for r in rows):
        raise ConfigError(f"{path}: expected one [[step]] table per step (dx, dy, dtheta, step_time, "
                          "double_support_time)")
    steps = []
    for i, r in enumerate(rows, 1):
        where = f"step {i}"
        datafile.check_keys(path, r, STEP_KEYS, where)
        values = {k: datafile.number(path, r, k, where) for k in STEP_KEYS if k in r}
        steps.append(Step(**values))
    plan = FootstepPlan(tuple(steps), first)
    try:
        validate(plan, p)
    except ParameterError as e:
        raise ConfigError(f"{path}: {e}") from None
    return plan
