"""Gait parameters (SI, with the thesis's symbols) and the shipped presets (TOML)."""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields, replace
from pathlib import Path

from .. import datafile
from ..errors import ConfigError, ParameterError

PRESET_DIR = datafile.data_path("presets")


@dataclass(frozen=True)
class GaitParams:
    """The parametrized walk's parameters (chapter 4). Metres, seconds.

    step_length          L_p: the swing foot starts L_p behind the support foot and lands
                         L_p ahead of it (step distance D_p = 2 L_p); the body advances L_p
                         a step.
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
    weight_shift_time    t_w: the torso's sideways shift over the support foot takes t_w,
                         holds, and returns over the last t_w of the step. None: t_p / 2,
                         the thesis's eq. 4.24. Shape freedom for the optimiser.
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

    def __post_init__(self):
        validate(self)

    def replace(self, **changes) -> GaitParams:
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return asdict(self)

    @property
    def segments(self) -> int:
        """The first half step, ``steps`` full steps, the last half step."""
        return self.steps + 2

    @property
    def duration(self) -> float:
        return self.segments * self.step_time

    @property
    def distance(self) -> float:
        """How far the torso (and each foot) advances over the walk, m."""
        return (self.steps + 1) * self.step_length


FLOAT_FIELDS = tuple(f.name for f in fields(GaitParams) if f.type in ("float", float))  # always set
DEFAULT_PRESET = "default"
NAMES = tuple(f.name for f in fields(GaitParams))
REQUIRED = tuple(f.name for f in fields(GaitParams) if f.default is MISSING)


def _positive(p, name):
    v = getattr(p, name)
    if not v > 0:
        raise ParameterError(name, v, "> 0")


def validate(p: GaitParams) -> None:
    """Refuse parameters no walk can be planned from, naming the parameter and its bound."""
    for name in FLOAT_FIELDS:
        v = getattr(p, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ParameterError(name, v, "a finite number (SI units)")
    if isinstance(p.steps, bool) or not isinstance(p.steps, int) or p.steps < 0:
        raise ParameterError("steps", p.steps, "a whole number >= 0")
    if p.first_foot not in ("left", "right"):
        raise ParameterError("first_foot", p.first_foot, "'left' or 'right'")
    for name in ("step_time", "sample_period", "body_height", "hip_half_width"):
        _positive(p, name)
    for name in ("step_length", "double_support_time", "hip_rise", "foot_height", "foot_separation"):
        if getattr(p, name) < 0:
            raise ParameterError(name, getattr(p, name), ">= 0")
    if p.double_support_time >= p.step_time:
        raise ParameterError("double_support_time", p.double_support_time,
                             f"< step_time = {p.step_time} s")
    if p.sample_period > p.step_time / 4:
        raise ParameterError("sample_period", p.sample_period, f"<= step_time / 4 = {p.step_time / 4} s")
    n = p.step_time / p.sample_period
    if abs(n - round(n)) > 1e-9 * n:
        raise ParameterError("sample_period", p.sample_period,
                             f"a whole fraction of step_time = {p.step_time} s (e.g. {p.step_time / max(1, round(n))} s)")
    if p.weight_shift_time is not None:
        w = p.weight_shift_time
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not 0 < w <= p.step_time / 2:
            raise ParameterError("weight_shift_time", w, f"in (0, step_time / 2 = {p.step_time / 2}] s (or unset)")
    if p.foot_separation > 2 * p.hip_half_width + 0.1:
        raise ParameterError("foot_separation", p.foot_separation, "<= 2 hip_half_width + 0.1 m")
    from .reach import check_reach  # geometric bounds of the legs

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
