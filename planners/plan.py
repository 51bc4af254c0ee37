"""Task trajectories -> joint trajectories (analytic IK) -> CoM, ZMP -> gait table."""

from __future__ import annotations

import numpy as np

from .. import joints
from ..dynamics.torque import commanded_targets, table_motion
from ..dynamics.zmp import com_and_zmp
from ..errors import OutOfReach, Unreachable
from ..kinematics import ik
from ..robot import Robot, load
from ..table import GaitTable
from ..verdict.summary import Evaluation, evaluate, summarize
from . import walk
from .params import GaitParams

#: time step (s) of the central differences that give joint rates and accelerations
DIFF_STEP = 1e-4


def joints_from_task(task: walk.TaskSamples, rest=None) -> np.ndarray:
    """(N, 18) joint values: legs from the analytic IK, the other joints at ``rest`` (zeros)."""
    n = len(task.t)
    q = np.zeros((n, joints.COUNT)) if rest is None else np.tile(rest, (n, 1))
    for side in joints.SIDES:
        sole_in_torso = (task.l_sole if side == "left" else task.r_sole) - task.base
        try:
            q[:, joints.LEG_COLUMNS[side]] = ik.leg_ik(side, sole_in_torso)
        except Unreachable as e:
            i = e.index or 0
            raise OutOfReach(
                f"{side} leg out of reach at t = {task.t[i]:.3f} s by {e.excess * 1000:.1f} mm "
                f"(sole {np.round(sole_in_torso[i], 4).tolist()} m from the torso); {_reach_hint(side, sole_in_torso[i])}",
                side=side, t=float(task.t[i]), excess=e.excess) from e
    return q


def _reach_hint(side: str, sole) -> str:
    """Which parameters to lower for a sole out of reach: those that place it where it is
    farthest from below its hip (forward: step_length; sideways: hip_half_width and
    body_overshoot; down: body_height)."""
    from ..robot.kk import LENGTHS

    x, y, _ = (float(v) for v in sole)
    aside = abs(y - (LENGTHS["l6"] if side == "left" else -LENGTHS["l6"]))
    if aside > abs(x) and aside > 0.02:
        return (f"the sole is {aside * 1000:.0f} mm aside of its hip: lower hip_half_width or body_overshoot "
                "(or body_height)")
    if abs(x) > 0.02:
        return f"the sole is {abs(x) * 1000:.0f} mm ahead of or behind its hip: lower step_length (or body_height)"
    return "lower body_height"


def joint_motion(p: GaitParams, t: np.ndarray, h: float = DIFF_STEP):
    """Task samples and joint values, rates and accelerations at times ``t``.

    Rates come from central differences of the continuous trajectories at ±h (clamped to
    the walk: the robot is at rest before and after), not from the table's coarse samples.
    """
    ts = [np.clip(t + d, 0.0, p.duration) for d in (-h, 0.0, h)]
    tasks = [walk.evaluate(p, x) for x in ts]
    qs = [joints_from_task(x) for x in tasks]
    dq = (qs[2] - qs[0]) / (2 * h)
    ddq = (qs[2] - 2 * qs[1] + qs[0]) / h**2
    b = [x.base for x in tasks]
    db = (b[2] - b[0]) / (2 * h)
    ddb = (b[2] - 2 * b[1] + b[0]) / h**2
    return tasks[1], qs[1], dq, ddq, db, ddb


def build_table(robot_ff: Robot, t, task, q, dq, ddq, db, ddb, meta) -> GaitTable:
    com, zmp = com_and_zmp(robot_ff, task.base, db, ddb, q, dq, ddq)
    return GaitTable(t=t, phase=task.phase, base=task.base, l_sole=task.l_sole, r_sole=task.r_sole,
                     com=com, zmp=zmp, joints=q, meta=meta)


def plan_evaluated(p: GaitParams, robot_ff: Robot | None = None,
                   preset: str | None = None) -> tuple[GaitTable, Evaluation]:
    """Plan the parametrized walk of ``p``: the gait table (with its summary) and the
    evaluation the summary was made from (evaluated once)."""
    from ..errors import InvalidInput

    if not isinstance(p, GaitParams):
        raise InvalidInput(f"p must be GaitParams (robonova.planners.params), not {type(p).__name__}")
    if robot_ff is not None and not (isinstance(robot_ff, Robot) and robot_ff.free_flyer):
        raise InvalidInput("robot_ff must be a free-flyer Robot: robonova.load(free_flyer=True)")
    robot_ff = robot_ff or load(free_flyer=True)
    t = walk.sample_times(p)
    task, q, dq, ddq, db, ddb = joint_motion(p, t)
    meta = {"planner": "parametric", "preset": preset, "parameters": p.as_dict(),
            "urdf_sha256": robot_ff.hash, "robot_data_sha256": robot_ff.robot_data.sha256}
    table = build_table(robot_ff, t, task, q, dq, ddq, db, ddb, meta)
    ev = evaluate(robot_ff, table)
    return with_targets(table, ev).with_summary(summarize(ev, table.duration, p.distance, p.steps)), ev


def with_targets(table: GaitTable, ev: Evaluation) -> GaitTable:
    """The table with its servo targets: the planned joints plus the deflection each position
    servo loses under the evaluation's torques (docs/torque.md, "Servo sag")."""
    from dataclasses import replace

    dq = table_motion(table)[4]
    return replace(table, targets=commanded_targets(ev.torque, table.joints, dq))


def plan(p: GaitParams, robot_ff: Robot | None = None, preset: str | None = None) -> GaitTable:
    """Plan the parametrized walk of ``p``: a gait table with its ``summary``."""
    return plan_evaluated(p, robot_ff, preset)[0]
