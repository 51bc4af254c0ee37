"""What a gait table is worth: ZMP margin, joint-limit and singularity margins, speeds, joint
torques against what the servos have at those speeds, bus.

``evaluate`` computes every figure per sample once (an ``Evaluation`` of arrays); from it,
``summarize`` makes the table's typed ``Summary`` (the planner's summary in ``walk.json``, what
the optimiser verifies with) and ``robonova.verdict.check.judge`` makes a check's
``Report``. The bus capacity is a figure of the robot data (``[bus]`` of robot.toml), passed in.
JSON forms: docs/schemas.md.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import joints
from ..dynamics.support import zmp_margin
from ..dynamics.torque import TorqueProfile, torque_profile_from_table
from ..errors import TableError
from ..kinematics import margins as _margins
from ..robot import Robot, kk, robot_data

if TYPE_CHECKING:  # the table's sidecar holds a Summary: table.py imports this module
    from ..table import GaitTable

#: a joint "moves" when it spans more than half a servo pulse (0.1° a pulse)
MOVING = np.radians(0.1) / 2


def bus_capacity() -> float:
    """Commands per second the servo bus carries (the shipped robot data: 249.4)."""
    return robot_data.load().bus.commands_per_s


@dataclass(frozen=True)
class Evaluation:
    """Every figure of a table, per sample (rows = samples, columns = ``joints.NAMES``)."""

    t: np.ndarray
    zmp_margin: np.ndarray  # (N,) m
    joint_limit_margin: np.ndarray  # (N, 18) rad
    singular: dict  # limb -> (N,) m/rad
    explanation: dict  # limb -> (N,) labels
    joint_speed: np.ndarray  # (N, 18) |rad/s|: the step to the next sample over the sample period
    speed_limit: float  # rad/s
    sample_period: float
    moving: np.ndarray  # (18,) bool: joints that move (their servos need commands)
    fk_error: float  # m, joints vs sole columns
    bus_capacity: float  # commands/s the bus carries
    torque: TorqueProfile  # the joint torques, the servos' available torque, their ratio

    @property
    def moving_joints(self) -> int:
        return int(self.moving.sum())

    def moving_limbs(self) -> list[str]:
        """Limbs whose joints move: a held limb's singular margin is reported, not judged."""
        return [k for k in self.singular if any(self.moving[joints.columns(joints.limb_joints(k))])]

    @property
    def bus_rate_needed(self) -> float:
        """Commands per second to send every moving joint at every sample."""
        return self.moving_joints / self.sample_period

    def bus(self) -> BusFit:
        """Whether the table's sample rate fits the bus (every moving servo, every sample)."""
        return BusFit(self.bus_rate_needed, self.bus_capacity, self.moving_joints, self.sample_period,
                      bool(self.bus_rate_needed <= self.bus_capacity))


# --- the typed summary --------------------------------------------------------------------

@dataclass(frozen=True)
class Extreme:
    """The worst value of one figure over a table, and when (s)."""

    value: float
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
    """The largest ratio of a joint's torque to what its servo has at that instant's speed."""

    value: float  # |torque| / available
    joint: str
    t: float
    torque: float  # N·m, signed
    available: float  # N·m, at that speed, in that direction (docs/torque.md)
    stall: float  # N·m, the servo's stall torque at the supply voltage


@dataclass(frozen=True)
class BusFit:
    commands_per_s_needed: float
    commands_per_s_available: float
    moving_joints: int
    sample_period: float  # s
    fits: bool


@dataclass(frozen=True)
class Summary:
    """What a table is worth, as ``walk.json`` records it (docs/schemas.md)."""

    duration: float  # s
    distance: float | None  # m, the torso's advance (None: not a planned walk)
    steps: int | None
    min_zmp_margin: Extreme  # m, positive inside the support polygon
    min_joint_limit_margin: JointExtreme  # rad
    min_singular_margin: LimbExtreme  # m/rad
    peak_joint_speed: SpeedPeak
    peak_torque_ratio: TorquePeak
    bus: BusFit
    fk_error_m: float

    def to_json(self) -> dict[str, Any]:
        out = asdict(self)
        out["min_singular_margin"]["limbs"] = list(self.min_singular_margin.limbs)
        return out

    @classmethod
    def from_json(cls, d: Any, where: str = "summary") -> Summary:
        """The summary of a sidecar; ``TableError`` names the first field that is not as written."""
        return _from_json(cls, d, where)


_NESTED = {"min_zmp_margin": Extreme, "min_joint_limit_margin": JointExtreme, "min_singular_margin": LimbExtreme,
           "peak_joint_speed": SpeedPeak, "peak_torque_ratio": TorquePeak, "bus": BusFit}


def _from_json(cls, d, where):
    if not isinstance(d, dict):
        raise TableError(where, f"must be an object, not {type(d).__name__}")
    values = {}
    for f in fields(cls):
        if f.name not in d:
            raise TableError(where, f"missing {f.name!r}")
        v = d[f.name]
        kind = _NESTED.get(f.name) if cls is Summary else None
        if kind is not None:
            values[f.name] = _from_json(kind, v, f"{where}.{f.name}")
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
        values[f.name] = tuple(v) if t.startswith("tuple") else v
    return cls(**values)


def summarize(ev: Evaluation, duration: float, distance: float | None = None, steps: int | None = None) -> Summary:
    """The typed summary of an evaluation."""
    (i,), zmp = _argmin(ev.zmp_margin)
    (ij, jj), lim = _argmin(ev.joint_limit_margin)
    limbs = ev.moving_limbs() or list(ev.singular)
    limb = min(limbs, key=lambda k: ev.singular[k].min())
    (isg,), sg = _argmin(ev.singular[limb])
    (isp, jsp), _ = _argmin(-ev.joint_speed)
    return Summary(
        duration=float(duration), distance=None if distance is None else float(distance), steps=steps,
        min_zmp_margin=Extreme(zmp, float(ev.t[i])),
        min_joint_limit_margin=JointExtreme(lim, joints.NAMES[jj], float(ev.t[ij])),
        min_singular_margin=LimbExtreme(sg, limb, float(ev.t[isg]), tuple(limbs), str(ev.explanation[limb][isg])),
        peak_joint_speed=SpeedPeak(float(ev.joint_speed[isp, jsp]), joints.NAMES[jsp], float(ev.t[isp]),
                                   ev.speed_limit),
        peak_torque_ratio=torque_peak(ev.torque), bus=ev.bus(), fk_error_m=ev.fk_error)


def torque_peak(p: TorqueProfile) -> TorquePeak:
    """The worst torque ratio of a profile (an infinite ratio, past the no-load speed, as 1e9)."""
    (k, j), value = _argmin(-p.ratio)
    return TorquePeak(min(-value, 1e9), joints.NAMES[j], float(p.t[k]), float(p.tau[k, j]), float(p.available[k, j]),
                      p.stall)


def _argmin(x):
    i = np.unravel_index(np.argmin(x), x.shape)
    return i, float(x[i])


def sole_fk_error(table: GaitTable) -> float:
    """Largest distance (m) between the joint columns' FK and the sole columns (rel. to base)."""
    err = 0.0
    q = {j: table.joints[:, i] for i, j in enumerate(joints.NAMES)}
    for side, frame in (("left", "l_sole"), ("right", "r_sole")):
        T = kk.fk(frame, q)
        rel = table.sole(side) - table.base
        err = max(err, float(np.abs(T[:, :3, 3] - rel).max()))
    return err


def evaluate(robot: Robot, table: GaitTable, bus_commands_per_s: float | None = None) -> Evaluation:
    """Every figure of ``table`` for ``robot`` (the free-flyer model: the torques need it); the
    bus capacity defaults to the robot data's. Torques come from the table's samples (their
    clamped cubic spline, the curve ``robonova send`` resamples), so ``check`` of a written
    table and the planner's own summary agree."""
    rects = robot.sole_rectangle("left"), robot.sole_rectangle("right")
    zm = zmp_margin(table.zmp, table.phase, table.l_sole[:, :2], table.r_sole[:, :2], *rects)
    m = _margins.margins(table.joints, robot.lower, robot.upper)
    expl = {k: _margins.explain(k, table.joints)[0] for k in _margins.LIMBS}
    # the real step between samples, as send will command it (a forward difference; a central
    # one would halve a one-sample jump); each sample carries the step that leaves it
    step = np.abs(np.diff(table.joints, axis=0)) / table.sample_period
    speed = np.vstack([step, step[-1:]])
    moving = np.ptp(table.joints, axis=0) > MOVING
    capacity = robot.bus.commands_per_s if bus_commands_per_s is None else float(bus_commands_per_s)
    torque = torque_profile_from_table(robot, table, strict=False)  # the FK test judges the sole columns
    return Evaluation(table.t, zm, m.joint_limit, m.singular, expl, speed, float(robot.velocity_limit.min()),
                      table.sample_period, moving, sole_fk_error(table), capacity, torque)
