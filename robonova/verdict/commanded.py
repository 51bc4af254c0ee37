"""The motion a gait table commands, derived from what it commands and nothing else.

A table's verdict (``robonova check``, the planner's summary, ``robonova send``'s gate and
``tune``'s Send) is of the motion its ``target_`` columns make the servos reach from its base,
never of its own ``zmp``, ``phase`` or sole columns (docs/schemas.md, "What is judged"):

- the servo targets (``table.targets``; a table without them is being planned, and is judged
  as planned) are compared with the servo model's targets for the planned joints
  (``dynamics.torque.commanded_targets``: the planned angles plus each servo's sag under its
  torque). Within ``target_tolerance`` the planned joints are the motion judged; otherwise the
  motion judged is the one the servos reach when commanded those targets (``reached``: each
  servo sagging as the servo model says it does for the planned motion), so that a target
  edited away from the planned joints is judged by what it does (and fails check's ``targets``
  test: the joint columns are not what the servos reach);
- the soles are the joints' forward kinematics from the base; a foot is on the ground when its
  sole is within ``CONTACT_HEIGHT`` of the floor and flat (``FLAT``), and the phase follows
  (``double``, ``left``, ``right``, or ``none``: no foot on the ground);
- the ZMP is the multibody ZMP of that motion (``dynamics.zmp``), its rates those of the
  clamped cubic spline through the samples (the curve ``send`` resamples);
- the torques are those of that motion on those contacts (``dynamics.torque``).

The table's sole columns are only compared with the soles derived (the FK test): an edit of
them can fail a table, never pass one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import joints as J
from ..dynamics.torque import TorqueProfile, commanded_targets, torque_profile
from ..dynamics.zmp import com_and_zmp
from ..errors import InvalidInput, PlanningError
from ..interp import ClampedCubic
from ..motion import Motion, turned
from ..robot import Robot, kk

#: a sole within this height of the floor (m) is on it (a planned swing foot is 0.2 mm up or more)
CONTACT_HEIGHT = 1e-5
#: a sole on the floor is flat when its frame's rotation departs from the world's by at most this
FLAT = 1e-6
#: default largest departure of the targets from the servo model's (rad): send's resampling tolerance, 0.5°
TARGET_TOLERANCE = float(np.radians(0.5))


@dataclass(frozen=True)
class CommandedMotion:
    """A table's motion as the verdict judges it (rows = samples, columns = ``joints.NAMES``)."""

    t: np.ndarray
    base: np.ndarray  # (N, 3) m, the table's
    joints: np.ndarray  # (N, 18) rad: the planned joints, or those the targets reach
    dq: np.ndarray
    ddq: np.ndarray
    soles: dict  # side -> (N, 3) m, the joints' FK from the base
    yaw: np.ndarray  # (N,) rad: the torso's (and the soles') yaw, the table's
    phase: np.ndarray  # (N,) double / left / right / none, from the soles' heights
    com: np.ndarray  # (N, 3)
    zmp: np.ndarray  # (N, 2) or NaN where no ZMP exists (the robot would leave the ground)
    torque: TorqueProfile
    targets: np.ndarray  # (N, 18) rad: what the table commands
    model_targets: np.ndarray  # (N, 18) rad: the servo model's targets for the planned joints
    reached: bool  # True: the targets are not the servo model's; ``joints`` are what they reach

    @property
    def target_error(self) -> float:
        """Largest departure (rad) of the commanded targets from the servo model's."""
        return float(np.abs(self.targets - self.model_targets).max())

    def fk_error(self, table) -> float:
        """Largest distance (m) between the table's sole columns and the soles derived."""
        return max(float(np.abs(self.soles[side] - table.sole(side)).max()) for side in J.SIDES)


def speed_limit(robot: Robot, servo=None) -> float:
    """The fastest a joint may turn (rad/s): the servo's no-load speed (robot data), or the
    URDF's velocity limit where that is lower."""
    servo = robot.servo if servo is None else servo
    return float(min(servo.no_load_speed(), float(np.min(robot.velocity_limit))))


def _rates(t, x):
    cs = ClampedCubic(t, x)
    return cs(t, 1), cs(t, 2)


def _soles(base, q, yaw):
    """The soles' world points (the joints' FK from the base, turned by the torso's yaw) and
    whether each is flat relative to the torso (the torso is upright)."""
    qd = {name: q[:, j] for j, name in enumerate(J.NAMES)}
    soles, flat = {}, {}
    for side in J.SIDES:
        T = kk.fk(f"{side[0]}_sole", qd)
        soles[side] = base + turned(T[:, :3, 3], yaw)
        flat[side] = np.abs(T[:, :3, :3] - np.eye(3)).max(axis=(1, 2)) <= FLAT
    return soles, flat


def _phase(soles, flat) -> np.ndarray:
    on = {s: (np.abs(soles[s][:, 2]) <= CONTACT_HEIGHT) & flat[s] for s in J.SIDES}
    return np.where(on["left"] & on["right"], "double",
                    np.where(on["left"], "left", np.where(on["right"], "right", "none")))


def _dynamics(robot, t, base, db, ddb, q, servo, yaw, rates=None):
    """Rates, soles, phase, CoM, ZMP and torques of joints ``q`` from ``base`` turned by ``yaw``
    (the torso's: (N,) and its two rates); a sample with no foot down (judged a failure by its
    phase) has its torques as if both feet were down. ``rates``: the joints' (dq, ddq) when
    already known."""
    dq, ddq = _rates(t, q) if rates is None else rates
    soles, flat = _soles(base, q, yaw[0])
    phase = _phase(soles, flat)
    motion = Motion(t=t, base=base, dbase=db, ddbase=ddb, q=q, dq=dq, ddq=ddq, phase=_support(phase),
                    l_sole=soles["left"], r_sole=soles["right"], yaw=yaw[0], dyaw=yaw[1], ddyaw=yaw[2])
    try:
        com, zmp = com_and_zmp(robot, motion)
    except PlanningError:  # a sample the ground cannot hold: no ZMP there
        com = base + turned(robot.com(q, base) - base, yaw[0])
        zmp = np.full((len(t), 2), np.nan)
    tau = torque_profile(robot, motion, servo, strict=False)
    return dq, ddq, soles, phase, com, zmp, tau


def _support(phase) -> np.ndarray:
    return np.where(phase == "none", "double", phase)


def derive(robot: Robot, table, servo=None, target_tolerance: float = TARGET_TOLERANCE) -> CommandedMotion:
    """The motion ``table`` commands (see the module)."""
    if not isinstance(robot, Robot) or not robot.free_flyer:
        what = "a Robot without its free flyer" if isinstance(robot, Robot) else type(robot).__name__
        raise InvalidInput(f"robot must be a free-flyer Robot (robonova.load(free_flyer=True)), not {what}")
    for name in ("t", "base", "joints", "targets"):
        if not hasattr(table, name):
            raise InvalidInput(f"table must be a GaitTable, not {type(table).__name__}")
    if isinstance(target_tolerance, bool) or not isinstance(target_tolerance, (int, float)) \
            or not np.isfinite(target_tolerance) or not target_tolerance > 0:
        raise InvalidInput(f"target_tolerance must be a number > 0 (rad), not {target_tolerance!r}")
    servo = robot.servo if servo is None else servo  # the robot's data (docs/model.md, "Robot data")
    t, base, q = np.asarray(table.t, float), np.asarray(table.base, float), np.asarray(table.joints, float)
    psi = np.asarray(getattr(table, "base_yaw", np.zeros(len(t))), float)
    # one spline through the torso, its yaw and the joints (its columns are independent: bit for
    # bit the rates of separate fits, at a fraction of the cost)
    dx, ddx = _rates(t, np.hstack([base, psi[:, None], q]))
    db, ddb = dx[:, :3], ddx[:, :3]
    yaw = (psi, dx[:, 3], ddx[:, 3])
    dq, ddq, soles, phase, com, zmp, tau = _dynamics(robot, t, base, db, ddb, q, servo, yaw, (dx[:, 4:], ddx[:, 4:]))
    model = commanded_targets(tau, q, dq, servo)
    # a table without targets (being planned) is judged as planned; what streams one commands its
    # joints, and gives it them as targets first (``servo.gate``)
    targets = model if table.targets is None else np.asarray(table.targets, float)
    if np.abs(targets - model).max() <= target_tolerance:
        return CommandedMotion(t, base, q, dq, ddq, soles, psi, phase, com, zmp, tau, targets, model, False)
    r = reached(targets, q, model)
    dq, ddq, soles, phase, com, zmp, tau = _dynamics(robot, t, base, db, ddb, r, servo, yaw)
    return CommandedMotion(t, base, r, dq, ddq, soles, psi, phase, com, zmp, tau, targets, model, True)


def reached(targets, planned, model_targets) -> np.ndarray:
    """(N, 18) joints the servos reach when commanded ``targets``, to first order about the
    planned joints: each servo sags by what the servo model gives for the planned motion
    (docs/torque.md, "Servo sag"), q = target - (model_target - planned). The sag's own change
    with a departure d of the targets is about a tenth of d (the load's stiffness over the
    servo's gain); a full solve with the base held where the table puts it is not defined (the
    robot's base would move: ``robonova simulate`` shows that motion)."""
    return np.asarray(targets, float) - (np.asarray(model_targets, float) - np.asarray(planned, float))
