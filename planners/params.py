"""Gait parameters (SI, with the thesis's symbols) and the shipped presets (TOML)."""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields, replace
from pathlib import Path

from .. import datafile
from ..errors import ConfigError, ParameterError
from ..table import MAX_SAMPLES
from .footsteps import from_params
from .reach import check_reach

PRESET_DIR = datafile.data_path("presets")


@dataclass(frozen=True)
class GaitParams:
    """The parametrized walk's parameters (chapter 4). Metres, seconds.

    step_length          L_p: the swing foot starts L_p behind the support foot and lands
                         L_p ahead of it (step distance D_p = 2 L_p); the body advances L_p
                         a step. Negative: backward.
    step_time            t_p = T_c / 2: one step.
    double_support_time  t_ds: split evenly at the start and the end of each step.
    body_height          h: lowest torso-origin height above the support sole.
    hip_rise             h_b: the torso rises by this much at mid-step ("rizo de cadera").
    foot_height          h_p: the swing foot's highest point above the ground.
    foot_separation      d_p: lateral distance between the feet at mid-swing.
    body_overshoot       d_b: how far the torso goes beyond the support foot, sideways.
    hip_half_width       l_c: half the lateral distance between the feet (l6 in the presets).
    sample_period        the gait table's uniform time step.
    steps                full steps between the first and the last half step.
    first_foot           "left" or "right": the foot that moves first.
    weight_shift_time    t_w: the torso's sideways shift over the support foot takes t_w (a
                         smooth step: acceleration and jerk continuous),
                         holds, and returns over the last t_w of the step. None: t_p / 2,
                         the thesis's eq. 4.24. Shape freedom for the optimiser.
    side_step            how far sideways the torso moves a step (+ = left): the foot on that
                         side lands 2 side_step out, the other closes up beside it
                         (planners/footsteps.py).
    turn                 how far the robot turns a step (rad, + = counter-clockwise seen from
                         above), by a scissor of the soles in double support (docs/gait.md,
                         "Turning"); the CLI's --turn takes degrees.
    slip_ratio           the share of a scissor's rigid turn the soles' slip on the floor
                         realises, measured in the simulator (docs/gait.md, "Turning").
    scissor_time         how long a turning step's scissor takes: a double support of its own
                         before the step, the torso midway between the feet.
    """

    step_length: float
    step_time: float
    double_support_time: float
    body_height: float
    hip_rise: float
    foot_height: float
    foot_separation: float
    body_overshoot: float
    hip_half_width: float
    sample_period: float
    steps: int
    first_foot: str
    weight_shift_time: float | None = None
    side_step: float = 0.0
    turn: float = 0.0
    slip_ratio: float = 0.372
    scissor_time: float = 1.0

    def __post_init__(self):
        validate(self)

    def replace(self, **changes) -> GaitParams:
        unknown = sorted(set(changes) - set(NAMES))
        if unknown:
            raise ParameterError(unknown[0], changes[unknown[0]], f"one of the gait parameters ({', '.join(NAMES)})",
                                 "" if len(unknown) == 1 else f" (also unknown: {', '.join(unknown[1:])})")
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def segments(self) -> int:
        """The first half step, ``steps`` full steps, the last half step."""
        return self.steps + 2

    @property
    def duration(self) -> float:
        """The walk's duration (s): its steps' times, a turning step's scissor included."""
        return from_params(self).duration(self)

    @property
    def displacement(self) -> tuple[float, float]:
        """Where the torso ends relative to where it starts (x, y), m."""

        return from_params(self).displacement(self)

    @property
    def distance(self) -> float:
        """How far the torso travels over the walk (the length of its displacement), m."""
        return float(math.hypot(*self.displacement))


@dataclass(frozen=True)
class ParamInfo:
    """What one gait parameter is: for flags' help, validation and the tuner's sliders."""

    name: str
    symbol: str  # the thesis's symbol ("" when it has none)
    unit: str  # "m", "s", "" (a count) or "side"
    meaning: str
    lo: float | None = None  # the range every walk keeps (a bound on its own; relations below)
    hi: float | None = None
    slider: tuple[float, float] | None = None  # the useful range, for sliders


#: every parameter, in GaitParams order. Ranges on their own come first in ``validate``; the
#: relations between parameters (phases, reach) after, so a message names the one at fault.
INFO: dict[str, ParamInfo] = {i.name: i for i in (
    ParamInfo("step_length", "L_p", "m", "the swing foot travels from L_p behind to L_p ahead of the support foot "
              "(negative: backward)", -0.12, 0.12, (-0.05, 0.08)),
    ParamInfo("step_time", "t_p", "s", "one step", 0.1, 10.0, (0.3, 2.0)),
    ParamInfo("double_support_time", "t_ds", "s", "both feet on the ground, half at each end of a step",
              0.0, 10.0, (0.0, 1.5)),
    ParamInfo("body_height", "h", "m", "the torso origin's lowest height above the support sole",
              0.05, 0.2, (0.12, 0.196)),
    ParamInfo("hip_rise", "h_b", "m", "how much the torso rises at mid-step", 0.0, 0.05, (0.0, 0.02)),
    ParamInfo("foot_height", "h_p", "m", "the swing sole's highest point above the ground", 0.0, 0.1, (0.0, 0.05)),
    ParamInfo("foot_separation", "d_p", "m", "lateral distance between the feet at mid-swing", 0.0, 0.3,
              (0.048, 0.08)),
    ParamInfo("body_overshoot", "d_b", "m", "how far sideways the torso goes beyond the support foot",
              -0.05, 0.05, (-0.01, 0.03)),
    ParamInfo("hip_half_width", "l_c", "m", "half the lateral distance between the feet (the hip offset l6)",
              0.005, 0.1, (0.02, 0.05)),
    ParamInfo("sample_period", "", "s", "the gait table's time step (a whole fraction of step_time)",
              0.001, 2.5, (0.02, 0.1)),
    ParamInfo("steps", "", "", "full steps between the first and the last half step", 0, 100, (0, 10)),
    ParamInfo("first_foot", "", "side", "the foot that moves first: left or right"),
    ParamInfo("weight_shift_time", "t_w", "s",
              "how long the torso's sideways shift over the support foot takes, as a smooth step "
              "(unset: the thesis's cubic over t_p / 2)",
              0.0, 5.0, (0.05, 1.0)),
    ParamInfo("side_step", "", "m", "how far sideways the torso moves a step (+ = left): the foot on that side "
              "lands 2 side_step out, the other closes up beside it", -0.05, 0.05, (-0.03, 0.03)),
    ParamInfo("turn", "", "rad", "how far the robot turns a step (+ = counter-clockwise), by a scissor of the soles "
              "in double support", -math.radians(20.0), math.radians(20.0), (-0.2, 0.2)),
    ParamInfo("slip_ratio", "", "", "the share of a scissor's rigid turn the soles' slip realises (measured in the "
              "simulator)", 0.05, 1.0, (0.1, 0.6)),
    ParamInfo("scissor_time", "", "s", "how long a turning step's scissor of the soles takes, in double support before "
              "the step (a whole multiple of sample_period)", 0.05, 5.0, (0.2, 1.5)),
)}
FLOAT_FIELDS = tuple(f.name for f in fields(GaitParams) if f.type in ("float", float))  # always set
DEFAULT_PRESET = "default"
NAMES = tuple(f.name for f in fields(GaitParams))
REQUIRED = tuple(f.name for f in fields(GaitParams) if f.default is MISSING)


def _finite(v) -> bool:
    """Whether the number ``v`` is finite (an int too large for a float is not: no OverflowError)."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _checked_init(init):
    """``GaitParams(...)`` refuses a missing or unknown keyword with a ``ParameterError`` naming
    it (the dataclass's own ``__init__`` raises a TypeError)."""
    import functools

    @functools.wraps(init)
    def __init__(self, *args, **kwargs):
        if len(args) > len(NAMES):
            raise ParameterError("(positional)", args, f"at most {len(NAMES)} values, in the order {', '.join(NAMES)}")
        given = set(NAMES[:len(args)])
        unknown = sorted(set(kwargs) - set(NAMES))
        if unknown:
            raise ParameterError(unknown[0], kwargs[unknown[0]], f"one of the gait parameters ({', '.join(NAMES)})",
                                 "" if len(unknown) == 1 else f" (also unknown: {', '.join(unknown[1:])})")
        twice = sorted(given & set(kwargs))
        if twice:
            raise ParameterError(twice[0], kwargs[twice[0]], "given once (it is also given by position)")
        missing = [n for n in REQUIRED if n not in given and n not in kwargs]
        if missing:
            raise ParameterError(missing[0], None, "given: GaitParams needs every parameter but weight_shift_time "
                                 f"(missing: {', '.join(missing)}); start from a preset, load_preset('default')"
                                 ".replace(...)")
        init(self, *args, **kwargs)

    return __init__


GaitParams.__init__ = _checked_init(GaitParams.__init__)  # type: ignore[method-assign]


def _in_range(name: str, v) -> None:
    info = INFO[name]
    unit = f" {info.unit}" if info.unit in ("m", "s") else ""
    if info.lo is not None and info.hi is not None and not info.lo <= v <= info.hi:
        raise ParameterError(name, v, f"in [{info.lo:g}, {info.hi:g}]{unit}")


def validate(p: GaitParams) -> None:
    """Refuse parameters no walk can be planned from, naming the parameter and its bound."""
    for name in FLOAT_FIELDS:
        v = getattr(p, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            raise ParameterError(name, v, "a finite number (SI units)")
        _in_range(name, v)
    if isinstance(p.steps, bool) or not isinstance(p.steps, int):
        raise ParameterError("steps", p.steps, "a whole number")
    _in_range("steps", p.steps)
    if p.first_foot not in ("left", "right"):
        raise ParameterError("first_foot", p.first_foot, "'left' or 'right'")
    if p.weight_shift_time is not None:
        w = p.weight_shift_time
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not _finite(w):
            raise ParameterError("weight_shift_time", w, "a finite number of seconds (or unset)")
    # relations between parameters
    if p.double_support_time >= p.step_time:
        raise ParameterError("double_support_time", p.double_support_time,
                             f"< step_time = {p.step_time} s")
    if p.sample_period > p.step_time / 4:
        raise ParameterError("sample_period", p.sample_period, f"<= step_time / 4 = {p.step_time / 4} s")
    n = p.step_time / p.sample_period
    if abs(n - round(n)) > 1e-9 * n:
        raise ParameterError("sample_period", p.sample_period,
                             f"a whole fraction of step_time = {p.step_time} s (e.g. {p.step_time / max(1, round(n))} s)")
    samples = p.duration / p.sample_period + 1
    if samples > MAX_SAMPLES:
        raise ParameterError("sample_period", p.sample_period,
                             f">= {p.duration / (MAX_SAMPLES - 1):.4g} s: {p.segments} steps of {p.step_time} s would "
                             f"be {samples:.0f} samples, more than a table holds ({MAX_SAMPLES})")
    k = p.scissor_time / p.sample_period
    if p.turn and abs(k - round(k)) > 1e-9 * k:
        raise ParameterError("scissor_time", p.scissor_time,
                             f"a whole multiple of sample_period = {p.sample_period} s (for a walk that turns)")
    if p.weight_shift_time is not None and not 0 < p.weight_shift_time <= p.step_time / 2:
        raise ParameterError("weight_shift_time", p.weight_shift_time,
                             f"in (0, step_time / 2 = {p.step_time / 2}] s (or unset)")
    if p.foot_separation > 2 * p.hip_half_width + 0.1:
        raise ParameterError("foot_separation", p.foot_separation, "<= 2 hip_half_width + 0.1 m")
    check_reach(p)


def presets() -> dict[str, Path]:
    return {f.stem: f for f in sorted(PRESET_DIR.glob("*.toml"))}


def _from_table(path, table: dict, base: dict) -> GaitParams:
    datafile.check_keys(path, table, NAMES + ("description",))
    merged = {**base, **{k: v for k, v in table.items() if k != "description"}}
    missing = [n for n in REQUIRED if n not in merged]
    if missing:
        raise ConfigError(f"{path}: missing {', '.join(missing)}")
    return GaitParams(**merged)


def load_preset(name: str) -> GaitParams:
    table = presets()
    if name not in table:
        raise ConfigError(f"unknown preset {name!r}; shipped presets: {', '.join(table)}")
    return _from_table(table[name], datafile.load(table[name]), {})


def preset_description(name: str) -> str:
    return str(datafile.load(presets()[name]).get("description", ""))


def load_config(path, base: GaitParams) -> GaitParams:
    """A user's gait file: any parameter names, overriding ``base``."""
    return _from_table(path, datafile.load(path), base.as_dict())
