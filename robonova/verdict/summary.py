"""What a gait table is worth: ZMP margin, joint-limit and singularity margins, speeds, joint
torques against what the servos have at those speeds, bus.

``evaluate`` computes every figure per sample once (an ``Evaluation`` of arrays); from it,
``summarize`` makes the table's typed ``Summary`` (the planner's summary in ``walk.json``, what
the optimiser verifies with) and ``robonova.verdict.check.judge`` makes a check's
``Report``. The bus capacity is a figure of the robot data (``[bus]`` of robot.toml), passed in.
JSON forms: docs/schemas.md.
"""

from __future__ import annotations

from dataclasses import MISSING, asdict, dataclass, fields
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import joints
from ..dynamics.support import zmp_margin
from ..dynamics.torque import TorqueProfile
from ..errors import PlanningError, TableError
from ..kinematics import margins as _margins
from ..robot import Robot, kk, robot_data
from .commanded import TARGET_TOLERANCE, CommandedMotion, derive, speed_limit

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
    unsupported: np.ndarray  # (N,) bool: no foot on the ground, or no ZMP (zmp_margin NaN there)
    motion: CommandedMotion  # what was judged (the planned joints, or those the targets reach)
    target_tolerance: float = TARGET_TOLERANCE  # rad: the targets' largest departure from the servo model's
    no_load_speed: float = 0.0  # rad/s, the servo's
    no_torque_speed: float = 0.0  # rad/s: past it the servo has no torque left (its friction takes the rest)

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
    no_load_speed: float | None = None  # rad/s, the servo's, when ``value`` is None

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
        if f.name not in d and f.default is not MISSING:  # added since: an older sidecar has none
            continue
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
    if ev.unsupported.all():
        raise PlanningError("no foot stands flat on the ground at any sample: the walk has no support")
    (i,), zmp = _argmin(np.where(ev.unsupported, np.inf, ev.zmp_margin))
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
        peak_torque_ratio=torque_peak(ev), bus=ev.bus(), fk_error_m=ev.fk_error)


def torque_peak(ev: Evaluation, j: int | None = None) -> TorquePeak:
    """The worst torque ratio of an evaluation (of joint ``j``, or of every joint)."""
    p, j_given = ev.torque, j
    ratio = p.ratio if j is None else p.ratio[:, j:j + 1]
    k, jj = np.unravel_index(np.argmax(ratio), ratio.shape)
    j = int(jj) if j is None else j
    value = float(ratio[k, 0 if ratio.shape[1] == 1 else jj])
    if np.isfinite(value):
        return TorquePeak(value, joints.NAMES[j], float(p.t[k]), float(p.tau[k, j]), float(p.available[k, j]), p.stall)
    # no torque left: the sample (of the joint, or of any) where it turns fastest among those
    cols = slice(None) if j_given is None else slice(j, j + 1)
    speed = np.where(np.isfinite(p.ratio[:, cols]), -1.0, np.abs(ev.motion.dq[:, cols]))
    k, jj = np.unravel_index(np.argmax(speed), speed.shape)
    j = int(jj) if j_given is None else j
    return TorquePeak(None, joints.NAMES[j], float(p.t[k]), float(p.tau[k, j]), float(p.available[k, j]), p.stall,
                      float(abs(ev.motion.dq[k, j])), ev.no_load_speed)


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


def evaluate(robot: Robot, table: GaitTable, bus_commands_per_s: float | None = None,
             target_tolerance: float = TARGET_TOLERANCE) -> Evaluation:
    """Every figure of the motion ``table`` commands, for ``robot`` (the free-flyer model: the
    torques need it): the joints its targets make the servos reach from its base, the ZMP,
    phases and soles derived from them (``robonova.verdict.commanded``), never its own zmp,
    phase or sole columns (those are only compared with the derived soles: the FK test). The
    bus capacity defaults to the robot data's. Rates come from the clamped cubic spline through
    the samples (the curve ``robonova send`` resamples), so ``check`` of a written table, the
    planner's own summary and the gate agree."""
    motion = derive(robot, table, target_tolerance=target_tolerance)
    q = motion.joints
    rects = robot.sole_rectangle("left"), robot.sole_rectangle("right")
    unsupported = (motion.phase == "none") | ~np.all(np.isfinite(motion.zmp), axis=1)
    phase = np.where(unsupported, "double", motion.phase)
    # the soles' xy to the nanometre: a foot that stands still keeps one support polygon
    soles = {s: np.round(motion.soles[s][:, :2], 9) for s in joints.SIDES}
    zmp = np.where(unsupported[:, None], 0.0, motion.zmp)
    zm = zmp_margin(zmp, phase, soles["left"], soles["right"], *rects)
    zm = np.where(unsupported, np.nan, zm)
    m = _margins.margins(q, robot.lower, robot.upper)
    # the limit margin of the planned joints and of those judged (the targets' reach), the smaller
    limit = np.minimum(m.joint_limit, _margins.margins(table.joints, robot.lower, robot.upper).joint_limit) \
        if motion.reached else m.joint_limit
    expl = {k: _margins.explain(k, q)[0] for k in _margins.LIMBS}
    # the real step between samples, as send will command it (a forward difference; a central
    # one would halve a one-sample jump); each sample carries the step that leaves it
    step = np.abs(np.diff(q, axis=0)) / table.sample_period
    speed = np.vstack([step, step[-1:]])
    moving = np.ptp(q, axis=0) > MOVING
    capacity = bus_capacity() if bus_commands_per_s is None else float(bus_commands_per_s)
    servo = robot_data.load().servo
    return Evaluation(table.t, zm, limit, m.singular, expl, speed, speed_limit(robot),
                      table.sample_period, moving, motion.fk_error(table), capacity, motion.torque, unsupported, motion,
                      float(target_tolerance), servo.no_load_speed(),
                      servo.no_load_speed() * (1 - servo.friction_loss / servo.stall_torque()))
