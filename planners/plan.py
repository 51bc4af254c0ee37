"""Task trajectories -> joint trajectories (analytic IK) -> CoM, ZMP -> gait table."""

from __future__ import annotations

import numpy as np

from .. import joints
from ..dynamics.zmp import com_and_zmp
from ..errors import InvalidInput, OutOfReach, Unreachable
from ..kinematics import ik
from ..motion import Motion
from ..robot import Robot, load
from ..robot.kk import LENGTHS
from ..table import GaitTable
from ..verdict.summary import Evaluation, evaluate, summarize
from . import footsteps as fs
from . import walk
from .params import GaitParams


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

    x, y, _ = (float(v) for v in sole)
    aside = abs(y - (LENGTHS["l6"] if side == "left" else -LENGTHS["l6"]))
    if aside > abs(x) and aside > 0.02:
        return (f"the sole is {aside * 1000:.0f} mm aside of its hip: lower hip_half_width or body_overshoot "
                "(or body_height)")
    if abs(x) > 0.02:
        return f"the sole is {abs(x) * 1000:.0f} mm ahead of or behind its hip: lower step_length (or body_height)"
    return "lower body_height"


def joint_motion(p: GaitParams, t: np.ndarray, footsteps=None) -> Motion:
    """The walk's ``Motion`` at times ``t`` (of the walk of ``footsteps``, a
    ``footsteps.FootstepPlan``; default the parametrized walk of ``p``): task positions, the legs
    from the analytic IK, and their exact rates and accelerations from the walk's splines
    (``walk.evaluate`` with ``d = 1``, ``walk.acceleration``) carried through the IK's formulas
    (``ik.leg_ik_motion``): no finite differences, no spline fitted to the samples."""
    t = np.asarray(t, dtype=float)
    task = walk.evaluate(p, t, footsteps=footsteps)
    rate = walk.evaluate(p, t, 1, footsteps=footsteps)
    acc = walk.acceleration(p, t, footsteps=footsteps)
    turning = bool(np.any(task.yaw != 0))
    # the IK's input, the soles in the torso's frame: the walk unturned (the same as turned, without yaw)
    local = [walk.evaluate(p, t, footsteps=footsteps, world=False), walk.evaluate(p, t, 1, footsteps=footsteps, world=False),
             walk.acceleration(p, t, footsteps=footsteps, world=False)] if turning else [task, rate, acc]
    q, dq, ddq = (np.zeros((len(t), joints.COUNT)) for _ in range(3))
    for side in joints.SIDES:
        rel = [(x.l_sole if side == "left" else x.r_sole) - x.base for x in local]
        cols = joints.LEG_COLUMNS[side]
        try:
            q[:, cols], dq[:, cols], ddq[:, cols] = ik.leg_ik_motion(side, *rel)
        except Unreachable:
            joints_from_task(local[0])  # raises OutOfReach, naming the side, the time and what to lower
            raise
    return Motion(t=t, base=task.base, dbase=rate.base, ddbase=acc.base, q=q, dq=dq, ddq=ddq, phase=task.phase,
                  l_sole=task.l_sole, r_sole=task.r_sole, yaw=task.yaw, dyaw=rate.yaw, ddyaw=acc.yaw)


def build_table(robot_ff: Robot, motion: Motion, meta) -> GaitTable:
    """The gait table of a motion: its samples, CoM and ZMP (``dynamics.zmp.com_and_zmp``)."""
    com, zmp = com_and_zmp(robot_ff, motion)
    m = motion
    return GaitTable(t=m.t, phase=m.phase, base=m.base, l_sole=m.l_sole, r_sole=m.r_sole, com=com, zmp=zmp, joints=m.q,
                     meta=meta, yaw=np.repeat(m.yaw[:, None], 3, axis=1))


def plan_evaluated(p: GaitParams, robot_ff: Robot | None = None,
                   preset: str | None = None, footsteps=None) -> tuple[GaitTable, Evaluation]:
    """Plan the parametrized walk of ``p`` (or, given, the walk of ``footsteps``, a
    ``footsteps.FootstepPlan`` with ``p``'s shape and timing): the gait table (with its summary)
    and the evaluation the summary was made from (evaluated once, the torques computed once)."""

    if not isinstance(p, GaitParams):
        raise InvalidInput(f"p must be GaitParams (robonova.planners.params), not {type(p).__name__}")
    if robot_ff is not None and not (isinstance(robot_ff, Robot) and robot_ff.free_flyer):
        raise InvalidInput("robot_ff must be a free-flyer Robot: robonova.load(free_flyer=True)")
    robot_ff = robot_ff or load(free_flyer=True)
    if footsteps is not None:
        fs.validate(footsteps, p)
    steps = fs.from_params(p) if footsteps is None else footsteps.closed()
    try:
        motion = joint_motion(p, walk.sample_times(p, steps), footsteps=steps)
    except OutOfReach as e:
        if footsteps is None or e.t is None:
            raise
        raise _step_out_of_reach(e, p, steps, len(footsteps.steps)) from None
    meta = {"planner": "parametric", "preset": preset, "parameters": p.as_dict(),
            "urdf_sha256": robot_ff.hash, "robot_data_sha256": robot_ff.robot_data.sha256}
    if footsteps is not None:
        meta["footsteps"] = {"first_foot": steps.first_foot, "steps": steps.as_list()}
    table = build_table(robot_ff, motion, meta)
    # the torques of the table's samples through their clamped spline, the curve send plays and
    # check computes them on (docs/torque.md, "The motion"): computed once, by the verdict
    # (robonova.verdict.commanded), the summary's and the targets'
    ev = evaluate(robot_ff, table)
    distance = float(np.hypot(*steps.displacement(p)))
    count = max(0, len(steps.steps) - 2)  # full steps: all but the first and the closing (p.steps for the parametrized walk)
    return with_targets(table, ev).with_summary(summarize(ev, table.duration, distance, count)), ev


def _step_out_of_reach(e: OutOfReach, p: GaitParams, steps, given: int) -> OutOfReach:
    """``e`` naming the footstep plan's step it happened in (its dx, dy), with a hint for a plan:
    the parameters' step_length plays no part in it."""
    segs = walk.segments(p, steps)
    # on a step boundary the pose is the step's that ends there (where it landed)
    k = max([0] + [i for i, s in enumerate(segs) if s.t0 < e.t - 1e-9])
    s = steps.steps[k]
    which = f"step {k + 1}" if k < given else "the closing step (added: the feet side by side)"
    what = str(e).split("; ")[0]  # the side, the time, the excess and the sole; not the parameters' hint
    return OutOfReach(f"{which} of the footstep plan (dx = {s.dx:g} m, dy = {s.dy:g} m): {what}; plan a smaller dx or dy "
                      "there or before it (or lower body_height)", side=e.side, t=e.t, excess=e.excess)


def with_targets(table: GaitTable, ev: Evaluation) -> GaitTable:
    """The table with its servo targets: the planned joints plus the deflection each position
    servo loses under the evaluation's torques (docs/torque.md, "Servo sag"), the servo model's
    targets of the motion the verdict judged (``robonova.verdict.commanded``)."""
    from dataclasses import replace

    return replace(table, targets=ev.motion.model_targets)


def plan(p: GaitParams, robot_ff: Robot | None = None, preset: str | None = None, footsteps=None) -> GaitTable:
    """Plan the parametrized walk of ``p`` (or the walk of ``footsteps``): a gait table with its ``summary``."""
    return plan_evaluated(p, robot_ff, preset, footsteps)[0]
