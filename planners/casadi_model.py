"""The walk as one differentiable CasADi graph: parameters -> ZMP, CoM, joints, joint rates.

parameters -> task splines (``planners.walk.relative_step``, the planner's own formulas on
CasADi symbols, for a step of any direction) -> the analytic leg IK (``robonova.ik.leg_ik_expr``, the same formulas as
``robonova.ik``) -> each link's CoM by the K-K chains (``robonova.robot.kk``), with masses and
CoMs read from the robot's URDF (Pinocchio) -> CoM -> its exact time derivatives (forward
mode: the task splines' analytic rates pushed through the kinematics with ``jtimes``) ->
the multibody ZMP of the links as point masses.

Everything at an instant is in that instant's yaw frame (the world turned back by the torso's
yaw): a turning step's scissor turns the whole robot, so the instant model takes the yaw rate
and acceleration and gives each point mass its classical acceleration there (docs/optimizer.md,
"Turning walks").

Approximation inside the solver: the links' own rotational inertia (I ω̇ + ω x I ω) is
left out of the rate of angular momentum; the point masses' part, which dominates for this
robot, is in. Every result is re-verified with Pinocchio's full centroidal dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import joints, optional
from ..kinematics import fk, ik
from ..kinematics.backend import casadi
from ..robot import GRAVITY, kk
from . import walk
from .casadi_torque import leg_torques

JOINT_NAMES = joints.NAMES
#: the legs' joint names, hip roll first (the IK's order)
LEG = {side: list(joints.limb_joints(f"{side}_leg")) for side in joints.SIDES}


def point_masses(robot_ff):
    """[(link frame, mass, CoM in the link frame)] from the Pinocchio model (the URDF)."""
    m = robot_ff.model
    by_joint = {r.joint: r.frame for r in kk.rows() if r.joint}
    out = []
    for jid in range(1, m.njoints):
        name = m.names[jid]
        I = m.inertias[jid]
        if I.mass <= 0:
            continue
        frame = "torso" if name == "root_joint" else by_joint[name]
        out.append((frame, float(I.mass), np.array(I.lever)))
    return out


@dataclass
class SampleModel:
    """CasADi Function of one instant: F(x, xd, xdd, base, base_dd, contact, yaw) ->
    (zmp (2), com (3), q_legs (10), qd_legs (10), knee cosines (2), tau_legs (10)); head and
    arms held at the ``rest`` pose given to ``sample_model``.

    Everything in the instant's yaw frame (the world turned by the torso's yaw, whose axes are
    the torso's: the torso is upright): x = [l_sole - base, r_sole - base] (6, m), xd, xdd their
    time derivatives (in the turning frame); base the torso origin, base_dd its classical
    acceleration (the world's, in the yaw frame); contact (2,) 1 where that foot is on the
    ground; yaw (2,) the yaw rate and acceleration (ψ̇, ψ̈; 0, 0 for a walk that does not turn).
    Each point mass's classical acceleration is then base_dd + p̈ + 2ψ̇ J ṗ + ψ̈ J p − ψ̇² p (p its
    CoM from the torso origin, planar parts; docs/optimizer.md, "Turning walks").
    tau: the leg joints' torques (``planners.casadi_torque.leg_torques``, N·m), the rotors'
    armature included.
    """

    F: Any  # casadi.Function
    mass: float


def sample_model(robot_ff, rest=None, servo=None) -> SampleModel:
    ca = optional.load("casadi")


    servo = servo or robot_ff.servo  # the robot's data
    rest = np.zeros(18) if rest is None else np.asarray(rest, dtype=float)
    x, xd, xdd = ca.SX.sym("x", 6), ca.SX.sym("xd", 6), ca.SX.sym("xdd", 6)
    base, base_dd, contact = ca.SX.sym("base", 3), ca.SX.sym("base_dd", 3), ca.SX.sym("contact", 2)
    yaw = ca.SX.sym("yaw", 2)
    q_rest = {j: float(v) for j, v in zip(JOINT_NAMES, rest)}
    q = dict(q_rest)
    c6 = []
    for k, side in enumerate(("left", "right")):
        px, py, pz = x[3 * k], x[3 * k + 1], x[3 * k + 2]
        q.update(dict(zip(LEG[side], ik.leg_ik_expr(side, px, py, pz))))
        c6.append(ik.leg_knee_cosine_expr(side, px, py, pz))
    q_legs = ca.vertcat(*[q[j] for j in LEG["left"] + LEG["right"]])
    B = casadi()
    # each leg's chain once (symbolic); the held head and arms numerically
    leg_frames = {}
    for p in ("l", "r"):
        rows = kk.chain_rows(f"{p}_foot")
        for row, T in zip(rows, fk.chain_transforms(f"{p}_foot", q, backend=B)):
            leg_frames[row.frame] = T
    rel, masses, frames = [], [], []
    for frame, mass, com in point_masses(robot_ff):
        if frame == "torso":
            c_rel = ca.DM(com)
        elif frame in leg_frames:
            T = leg_frames[frame]
            c_rel = T[:3, :3] @ ca.DM(com) + T[:3, 3]
        else:
            T_rest = kk.fk(frame, q_rest)
            c_rel = ca.DM(T_rest[:3, :3] @ com + T_rest[:3, 3])
        rel.append(c_rel)
        masses.append(mass)
        frames.append(frame)
    P = ca.horzcat(*rel)  # (3, n) link CoMs relative to the torso origin
    Pv = ca.reshape(P, -1, 1)
    Pd = ca.jtimes(Pv, x, xd)
    Pdd = ca.jtimes(Pd, x, xd) + ca.jtimes(Pv, x, xdd)
    Pdd = ca.reshape(Pdd, 3, -1)
    Pd = ca.reshape(Pd, 3, -1)
    m = ca.DM(masses)
    M = float(sum(masses))
    world = P + ca.repmat(base, 1, P.shape[1])
    n = P.shape[1]
    w, dw = yaw[0], yaw[1]
    zero = ca.DM.zeros(1, n)

    def J(a):  # the planar part of each column turned by 90°
        return ca.vertcat(-a[1, :], a[0, :], zero)

    planar = ca.vertcat(P[0, :], P[1, :], zero)
    acc = Pdd + ca.repmat(base_dd, 1, n) + 2 * w * J(Pd) + dw * J(P) - w ** 2 * planar
    fz = acc[2, :] + GRAVITY
    den = ca.mtimes(fz, m)
    zx = ca.mtimes(world[0, :] * fz - world[2, :] * acc[0, :], m) / den
    zy = ca.mtimes(world[1, :] * fz - world[2, :] * acc[1, :], m) / den
    com = ca.mtimes(world, m) / M
    qd_legs = ca.jtimes(q_legs, x, xd)
    qdd_legs = ca.jtimes(qd_legs, x, xd) + ca.jtimes(q_legs, x, xdd)
    rects = {s: robot_ff.sole_rectangle(s) for s in ("left", "right")}
    centres = {s: (r.min(axis=0) + r.max(axis=0)) / 2 for s, r in rects.items()}
    tau = leg_torques(frames, masses, P, acc, leg_frames, x, contact, qdd_legs, servo.armature, centres,
                      servo.stall_torque())
    F = ca.Function("robonova_instant", [x, xd, xdd, base, base_dd, contact, yaw],
                    [ca.vertcat(zx, zy), com, q_legs, qd_legs, ca.vertcat(*c6), tau],
                    ["x", "xd", "xdd", "base", "base_dd", "contact", "yaw"], ["zmp", "com", "q", "qd", "c6", "tau"])
    return SampleModel(F, M)


class SymbolicParams:
    """Gait parameters where some are CasADi symbols (duck-typed like GaitParams)."""

    step_time: Any
    double_support_time: Any

    def __init__(self, base, **symbols):
        self.__dict__.update(base.as_dict())
        self.__dict__.update(symbols)


def _J(v):
    """The planar part of ``v`` (3) turned by 90° counter-clockwise (z x v)."""
    ca = optional.load("casadi")

    return ca.vertcat(-v[1], v[0], 0.0)


def task_at(p, sig, start, land, tau, ops=None, turn=0.0, cut=0.0, pre=0.0):
    """The task of one instant of a step in that instant's yaw frame: [(base, l_sole, r_sole) for
    d = 0, 1, 2], the positions from the support sole at the step's start (the rates those
    positions' own: the soles relative to the torso are the IK's), then the torso's classical
    acceleration there and the yaw rate and acceleration (ψ̇, ψ̈) (``walk.relative_step``, the
    planner's own formulas; docs/optimizer.md, "Turning walks").

    ``sig`` (+1: left support), ``start`` and ``land`` (the swing sole's (x, y) at lift-off and
    touch-down relative to the support sole), ``tau`` (time into the step, its scissor first),
    ``turn`` (rad), ``cut`` (m, ``footsteps.scissor``) and ``pre`` (s, the scissor's time; 0: no
    scissor) may be symbols: one graph then serves every instant of every step; ``p`` gives the
    step proper's timing. With v the torso's un-turned offset from the feet's midpoint at the
    step's start (which stays while the robot turns by ψ = ψ0 + turn u(τ), ``walk.evaluate``),
    the classical acceleration in the yaw frame is v̈ + 2ψ̇ J v̇ + ψ̈ J v − ψ̇² v (planar parts).
    """
    ca = optional.load("casadi")

    ops = ops or casadi()
    out, v = [], []
    for d in (0, 1, 2):
        body, swing = walk.relative_step(tau, sig, p, start, land, d, ops, cut=cut, pre=pre)
        u = walk.scissor_share(tau, pre, d, ops)
        # the support sole from where it was at the step's start: it slides back by half the cut
        sup = ca.vertcat(-cut / 2 * u, 0.0, 0.0)
        left = sig > 0
        out.append((sup + body, ops.where(left, sup, sup + swing), ops.where(left, sup + swing, sup)))
        # the support sole at the step's start is -start/2 from the feet's midpoint
        v.append(sup + body - (ca.vertcat(start[0] / 2, start[1] / 2, 0.0) if d == 0 else 0.0))
        if d:
            v.append(turn * u)
    (v0, v1, w, v2, dw) = v
    return out, classical_acceleration(v0, v1, v2, w, dw), ca.vertcat(w, dw)


def classical_acceleration(v, dv, ddv, w, dw):
    """The classical acceleration, in the yaw frame, of the point m + R(ψ) v (m fixed): v̈ + 2ψ̇ J v̇
    + ψ̈ J v − ψ̇² v (planar parts; ``v``, ``dv``, ``ddv`` (3) the offset and its rates, ``w``, ``dw``
    ψ̇ and ψ̈). In a planned scissor the torso stays over the turning centre m (v's planar part is 0),
    so the turning terms vanish for the torso; they are the point masses' in ``sample_model``."""
    ca = optional.load("casadi")

    return ddv + 2 * w * _J(dv) + dw * _J(v) - w ** 2 * ca.vertcat(v[0], v[1], 0.0)


def support_margins(zmp, double: bool, support: str, feet: dict, rect: dict, margin) -> list:
    """Expressions that are >= 0 when the ZMP is inside the support polygon by ``margin``.

    Single support: the support sole's rectangle (4 edges). Double support: the convex hull
    of both rectangles, a hexagon: the 4 axis-aligned edges of the pair and the 2 edges
    parallel to the line between the soles (each at the farther rectangle corner).
    ``feet`` holds the soles' (x, y), ``rect`` the rectangles' corners in the sole frames.
    """
    ca = optional.load("casadi")

    out = []
    if double:
        (la, lr), (ra, rr) = (feet["left"], rect["left"]), (feet["right"], rect["right"])
        xmax = ca.fmax(la[0] + lr[:, 0].max(), ra[0] + rr[:, 0].max())
        xmin = ca.fmin(la[0] + lr[:, 0].min(), ra[0] + rr[:, 0].min())
        out += [xmax - zmp[0], zmp[0] - xmin]
        out += [la[1] + lr[:, 1].max() - zmp[1], zmp[1] - (ra[1] + rr[:, 1].min())]
        d = ra - la
        n = ca.vertcat(-d[1], d[0]) / ca.sqrt(d[0] ** 2 + d[1] ** 2)
        for nn in (n, -n):
            reach = [nn[0] * (c[0] + r[k, 0]) + nn[1] * (c[1] + r[k, 1]) for c, r in ((la, lr), (ra, rr))
                     for k in range(len(r))]
            farthest = reach[0]
            for v in reach[1:]:
                farthest = ca.fmax(farthest, v)
            out.append(farthest - (nn[0] * zmp[0] + nn[1] * zmp[1]))
    else:
        c, r = feet[support], rect[support]
        out += [c[0] + r[:, 0].max() - zmp[0], zmp[0] - (c[0] + r[:, 0].min()),
                c[1] + r[:, 1].max() - zmp[1], zmp[1] - (c[1] + r[:, 1].min())]
    return [e - margin for e in out]
