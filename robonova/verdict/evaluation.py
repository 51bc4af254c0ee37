"""Every figure of a gait table per sample, computed once: an ``Evaluation`` of arrays.

``evaluate`` judges the motion the table commands (``robonova.verdict.commanded``): ZMP margin,
joint-limit and singularity margins, speeds, joint torques against what the servos have at those
speeds, bus. ``robonova.verdict.check.judge`` reduces it to the one ``Report``. The bus capacity
is a figure of the robot data (``[bus]`` of robot.toml), passed in. docs/schemas.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import joints
from ..dynamics.feet import clearance as feet_clearance
from ..dynamics.support import zmp_margin
from ..dynamics.torque import TorqueProfile
from ..kinematics import margins as _margins
from ..motion import turned
from ..robot import Robot, kk, robot_data
from .commanded import TARGET_TOLERANCE, CommandedMotion, derive, speed_limit
from .report import BusFit, TorquePeak

if TYPE_CHECKING:  # the table's sidecar holds a Report: table.py imports this package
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
    feet_clearance: np.ndarray | None = None  # (N,) m, the gap between the soles (robonova.dynamics.feet)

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


def torque_peak(ev: Evaluation, j: int | None = None) -> TorquePeak:
    """The worst torque ratio of an evaluation (of joint ``j``, or of every joint)."""
    p, j_given = ev.torque, j
    ratio = p.ratio if j is None else p.ratio[:, j:j + 1]
    k, jj = np.unravel_index(np.argmax(ratio), ratio.shape)
    j = int(jj) if j is None else j
    value = float(ratio[k, 0 if ratio.shape[1] == 1 else jj])
    if np.isfinite(value):
        return TorquePeak(value, joints.NAMES[j], float(p.t[k]), float(p.tau[k, j]), float(p.available[k, j]), p.stall,
                          None, ev.no_load_speed)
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
        rel = turned(table.sole(side) - table.base, -table.base_yaw)  # the world's, turned back into the torso's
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
    yaw = np.round(motion.yaw, 12)  # a foot that stands still keeps one support polygon
    zm = zmp_margin(zmp, phase, soles["left"], soles["right"], *rects, yaw=yaw)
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
    capacity = robot.bus.commands_per_s if bus_commands_per_s is None else float(bus_commands_per_s)
    servo = robot.servo  # the robot's data (docs/model.md, "Robot data")
    return Evaluation(table.t, zm, limit, m.singular, expl, speed, speed_limit(robot),
                      table.sample_period, moving, motion.fk_error(table), capacity, motion.torque, unsupported, motion,
                      float(target_tolerance), servo.no_load_speed(),
                      servo.no_load_speed() * (1 - servo.friction_loss / servo.stall_torque()),
                      feet_clearance(motion.soles["left"], motion.soles["right"], *rects, yaw=yaw))
