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

The legs have no hip yaw, so a sole cannot turn relative to the torso: ``dtheta`` (rad) is
part of a step's description but must be 0 (docs/gait.md, "Turning").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .. import datafile
from ..errors import ConfigError, ParameterError

SIGN = {"left": 1, "right": -1}
STEP_KEYS = ("dx", "dy", "dtheta", "step_time", "double_support_time")
#: the most steps a plan may hold (bounded before anything is planned)
MAX_STEPS = 1000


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
        """Lands the feet side by side."""
        return self.dx == 0 and self.dy == 0 and self.dtheta == 0


@dataclass(frozen=True)
class Placed:
    """One step placed in the world: its support and swing sides, the support sole's world
    position, the swing sole's start and landing relative to it (m), its start time and timing (s)."""

    support: str
    swing: str
    t0: float
    step_time: float
    double_support_time: float
    support_xy: tuple[float, float]
    start: tuple[float, float]  # the swing sole at lift-off, relative to the support sole
    land: tuple[float, float]  # the swing sole at touch-down, relative to the support sole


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
        """Each step in the world, for the gait parameters ``p`` (hip_half_width, timing)."""
        lc = p.hip_half_width
        feet = {"left": (0.0, lc), "right": (0.0, -lc)}
        swing = self.first_foot
        t0 = 0.0
        out = []
        for s in self.closed().steps:
            support = "right" if swing == "left" else "left"
            sx, sy = feet[support]
            start = (feet[swing][0] - sx, feet[swing][1] - sy)
            land = (s.dx, -SIGN[support] * 2 * lc + s.dy)
            tp = p.step_time if s.step_time is None else s.step_time
            tds = p.double_support_time if s.double_support_time is None else s.double_support_time
            out.append(Placed(support, swing, t0, tp, tds, (sx, sy), start, land))
            feet[swing] = (sx + land[0], sy + land[1])
            t0 += tp
            swing = support
        return out

    def duration(self, p) -> float:
        return sum(s.step_time for s in self.place(p))

    def displacement(self, p) -> tuple[float, float]:
        """The feet's midpoint at the end minus at the start (m): where the torso goes."""
        last = self.place(p)[-1]
        x = last.support_xy[0] + last.land[0] / 2
        y = last.support_xy[1] + last.land[1] / 2
        return (x, y)

    def as_list(self) -> list[dict]:
        """The steps as the sidecar records them (``meta["footsteps"]``)."""
        return [{k: v for k, v in (("dx", s.dx), ("dy", s.dy), ("dtheta", s.dtheta), ("step_time", s.step_time),
                                   ("double_support_time", s.double_support_time)) if v is not None}
                for s in self.closed().steps]


def from_params(p) -> FootstepPlan:
    """The parametrized walk as a footstep plan: ``steps + 1`` steps of ``step_length`` (the
    foot on ``side_step``'s side landing 2 |side_step| out, the other closing up beside it)
    and the closing step."""
    m = getattr(p, "side_step", 0.0)
    out = []
    swing = p.first_foot
    for _ in range(p.steps + 1):
        lead = m != 0 and SIGN[swing] == (1 if m > 0 else -1)
        out.append(Step(dx=p.step_length, dy=2 * m if lead else 0.0))
        swing = "right" if swing == "left" else "left"
    return FootstepPlan(tuple(out), p.first_foot).closed()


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
        if s.dtheta != 0:
            raise ParameterError(f"{where} dtheta", s.dtheta,
                                 "0: the legs have no hip yaw, a sole cannot turn relative to the torso "
                                 "(docs/gait.md, \"Turning\")")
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
