"""The one reduction of a walk's worst values: a typed ``Report``.

``robonova.verdict.check.judge`` makes it from an ``Evaluation``; it is the planner's summary in
the table's sidecar (``walk.json``'s ``"summary"``), each table of ``robonova check --json``, what
``sweep``, ``tune`` and the optimiser's verification read, and what ``send``'s gate filters.
JSON form (``Report.to_json``, ``Report.from_json``): docs/schemas.md.
"""

from __future__ import annotations

from dataclasses import MISSING, asdict, dataclass, fields
from typing import Any

from ..errors import TableError


@dataclass(frozen=True)
class Extreme:
    """The worst value of one figure over a table, and when (s)."""

    value: float | None
    t: float


@dataclass(frozen=True)
class JointExtreme:
    value: float
    joint: str
    t: float


@dataclass(frozen=True)
class LimbExtreme:
    value: float
    limb: str
    t: float
    limbs: tuple[str, ...]  # the limbs judged (the moving ones)
    condition: str  # the analytic singular condition nearest to holding (docs/model.md)


@dataclass(frozen=True)
class SpeedPeak:
    value: float  # rad/s
    joint: str
    t: float
    limit: float  # rad/s


@dataclass(frozen=True)
class TorquePeak:
    """The largest ratio of a joint's torque to what its servo has at that instant's speed. A
    joint that turns at or past its servo's no-load speed, needing torque that way, has no
    torque left there: no ratio (``value`` None) but the speed it needs and the servo's."""

    value: float | None  # |torque| / available (None: past the no-load speed, see ``speed``)
    joint: str
    t: float
    torque: float  # N·m, signed
    available: float  # N·m, at that speed, in that direction (docs/torque.md)
    stall: float  # N·m, the servo's stall torque at the supply voltage
    speed: float | None = None  # rad/s the joint turns at there, when ``value`` is None
    no_load_speed: float | None = None  # rad/s, the servo's (None in a version-2 sidecar)

    @property
    def ratio(self) -> float:
        """The ratio for comparisons: infinite past the no-load speed."""
        return float("inf") if self.value is None else self.value

    def text(self) -> str:
        """The peak as a user reads it."""
        if self.value is None:
            return (f"{self.joint} needs {self.speed:.2f} rad/s at t = {self.t:.3f} s; the servo does "
                    f"{self.no_load_speed:.2f} unloaded")
        return f"{self.value:.2f} of what the servo has ({self.joint} at t = {self.t:.3f} s)"


@dataclass(frozen=True)
class BusFit:
    commands_per_s_needed: float
    commands_per_s_available: float
    moving_joints: int
    sample_period: float  # s
    fits: bool


@dataclass(frozen=True)
class Failure:
    check: str  # joint_limit, singular, zmp, speed, torque, bus, fk, targets, contact, feet
    name: str  # the joint, the limb, or the check's own name
    t: float  # s
    value: float
    threshold: float
    message: str


@dataclass(frozen=True)
class JointReport:
    min_limit_margin: float  # rad
    t: float
    peak_speed: float  # rad/s
    t_peak_speed: float
    peak_torque: float  # N·m, |torque|
    peak_torque_ratio: float | None  # |torque| / available (None: past the speed where the servo has no torque left)
    t_peak_torque_ratio: float
    speed_without_torque: float | None  # rad/s the joint needs there, or None


@dataclass(frozen=True)
class LimbReport:
    min_singular_margin: float  # m/rad
    t: float
    condition: str
    moving: bool
    joints: tuple[str, ...]


@dataclass(frozen=True)
class Report:
    """What a table is worth: its worst values, per joint and limb, and what failed against the
    thresholds it was judged with. A version-2 sidecar's summary reads with ``failures`` None
    (not judged) and no joints or limbs."""

    duration: float  # s
    distance: float | None  # m, the torso's advance (None: not a planned walk)
    steps: int | None
    min_zmp_margin: Extreme  # m, positive inside the support polygon (value None: no foot on the ground)
    min_joint_limit_margin: JointExtreme  # rad
    min_singular_margin: LimbExtreme  # m/rad
    peak_joint_speed: SpeedPeak
    peak_torque_ratio: TorquePeak
    bus: BusFit
    fk_error_m: float
    failures: tuple[Failure, ...] | None = None
    joints: dict[str, JointReport] | None = None
    limbs: dict[str, LimbReport] | None = None
    min_feet_clearance: Extreme | None = None  # m, the soles' smallest gap (negative: they overlap)

    @property
    def ok(self) -> bool:
        """No failure (a report that was not judged, from a version-2 sidecar, is not ok)."""
        return self.failures is not None and not self.failures

    def failed_checks(self) -> list[str]:
        return sorted({f.check for f in self.failures or ()})

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["min_singular_margin"]["limbs"] = list(self.min_singular_margin.limbs)
        if self.failures is not None:
            out["failures"] = list(out["failures"])
        for v in (out["limbs"] or {}).values():
            v["joints"] = list(v["joints"])
        return out

    @classmethod
    def from_json(cls, d: Any, where: str = "summary") -> Report:
        """The report of a sidecar; ``TableError`` names the first field that is not as written."""
        return _from_json(cls, d, where)


#: the sidecar's summary before there was one Report (the name the table reader uses)
Summary = Report

_NESTED = {"min_zmp_margin": Extreme, "min_joint_limit_margin": JointExtreme, "min_singular_margin": LimbExtreme,
           "peak_joint_speed": SpeedPeak, "peak_torque_ratio": TorquePeak, "bus": BusFit,
           "min_feet_clearance": Extreme}
_COLLECTIONS = {"failures": (list, Failure), "joints": (dict, JointReport), "limbs": (dict, LimbReport)}


def _from_json(cls, d, where):
    if not isinstance(d, dict):
        raise TableError(where, f"must be an object, not {type(d).__name__}")
    values = {}
    for f in fields(cls):
        if f.name not in d and f.default is not MISSING:  # added since: an older sidecar has none
            continue
        if f.name not in d:
            raise TableError(where, f"missing {f.name!r}")
        v = d[f.name]
        kind = _NESTED.get(f.name) if cls is Report else None
        if kind is not None and v is None and f.default is None:
            values[f.name] = None
            continue
        if kind is not None:
            values[f.name] = _from_json(kind, v, f"{where}.{f.name}")
            continue
        if cls is Report and f.name in _COLLECTIONS and v is not None:
            container, item = _COLLECTIONS[f.name]
            if not isinstance(v, container):
                raise TableError(where, f"{f.name} must be a {container.__name__}, not {type(v).__name__}")
            if container is list:
                values[f.name] = tuple(_from_json(item, x, f"{where}.{f.name}[{i}]") for i, x in enumerate(v))
            else:
                values[f.name] = {str(k): _from_json(item, x, f"{where}.{f.name}.{k}") for k, x in v.items()}
            continue
        t = str(f.type)
        ok = (v is None and "None" in t) or (
            isinstance(v, bool) if t == "bool" else
            isinstance(v, str) if t == "str" else
            isinstance(v, list) and all(isinstance(x, str) for x in v) if t.startswith("tuple") else
            isinstance(v, int) and not isinstance(v, bool) if t.startswith("int") else
            isinstance(v, (int, float)) and not isinstance(v, bool))
        if not ok:
            raise TableError(where, f"{f.name} = {v!r} is not a {t}")
        values[f.name] = tuple(v) if t.startswith("tuple") and v is not None else v
    return cls(**values)
