"""Leg joint torques as CasADi expressions of one instant, for the optimiser's constraints.

From the quantities ``planners.casadi_model.sample_model`` builds (the links' CoMs as point
masses relative to the torso origin, their exact accelerations, the legs' K-K frames, the
leg joints' accelerations), the torque of each leg joint j (axis z_j through o_j) is

    tau_j = I_a qdd_j + z_j . sum_{i beyond j} (p_i - o_j) x F_i  -  B_j w_foot

with F_i = m_i (a_i - g) the force point mass i needs and w_foot the ground's wrench on that
leg's foot (zero for a swing leg, which carries only its own links). The ground's total
wrench is the point masses' (sum F_i, sum p_i x F_i): equivalently the force at the
point-mass ZMP plus the yaw couple there. Single support: the stance foot takes it. Double
support: the least-torque split of ``robonova.dynamics.torque`` without its contact-cone
inequalities (min sum (tau / stall)^2 over the 10 leg joints, the same tie-breaker and
scaling), a 6 x 6 linear solve: smooth, and equal to the full split whenever no cone row is
active, which holds at every double-support sample of the shipped walks.

Left out (as in the ZMP): the links' own rotational inertia. Included: the rotor inertia
I_a = servo.armature. ``sample_model`` calls ``leg_torques``; ``torque_margins`` turns
|tau| <= ratio x available into two smooth rows per joint.
"""

from __future__ import annotations

import numpy as np

from .. import joints, optional
from ..dynamics.contact import MOMENT_SCALE, TIE
from ..robot import GRAVITY, kk
from ..verdict.check import Thresholds

JOINT_NAMES = joints.NAMES
#: the legs' joint names, hip roll first (the IK's order)
LEG = {side: list(joints.limb_joints(f"{side}_leg")) for side in joints.SIDES}

#: the K-K frames of each leg's five joints (z: the joint axis), hip roll first
LEG_FRAMES = {side: [r.frame for r in kk.chain_rows(f"{side[0]}_foot")] for side in ("left", "right")}


def _cross(a, b):
    ca = optional.load("casadi")

    return ca.vertcat(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def leg_torques(frames, masses, P, acc, leg_frames, soles, contact, qdd=None, armature=0.0, centres=None,
                stall=1.0):
    """(10,) SX: the leg joints' torques (N·m), left leg then right, hip roll first.

    frames, masses: each point mass's K-K frame and mass (P's column order); P (3, n): their
    CoMs relative to the torso origin (world axes: the torso is upright); acc (3, n): their
    world accelerations; leg_frames: K-K frame -> ^torso T (4 x 4 SX) of the legs' joints;
    soles (6,): the soles relative to the torso origin (left, right); contact (2,): 1 where
    that foot is on the ground (both: double support); qdd (10,) the leg joints'
    accelerations for the armature term; centres: the sole rectangles' centres in their sole
    frames ({side: (2,)}, default 0); stall: the torque scale of the split's objective.
    """
    ca = optional.load("casadi")

    n = len(masses)
    F = [masses[i] * (acc[:, i] + ca.DM([0.0, 0.0, GRAVITY])) for i in range(n)]
    F_tot = sum(F[1:], F[0])
    M_tot = sum((_cross(P[:, i], F[i]) for i in range(1, n)), _cross(P[:, 0], F[0]))  # about the torso origin
    centres = centres or {}
    c = {s: soles[3 * k:3 * k + 3] + ca.vertcat(*np.r_[centres.get(s, np.zeros(2)), 0.0])
         for k, s in enumerate(("left", "right"))}
    beyond = [{row.joint for row in kk.chain_rows(f) if row.joint} if f != "torso" else set() for f in frames]
    own, B = {}, {}
    for k, side in enumerate(("left", "right")):
        own[side], B[side] = [], []
        for m, (frame, joint) in enumerate(zip(LEG_FRAMES[side], LEG[side])):
            T = leg_frames[frame]
            z, o = T[:3, 2], T[:3, 3]
            moment = sum((_cross(P[:, i] - o, F[i]) for i in range(n) if joint in beyond[i]), ca.DM.zeros(3))
            own[side].append(ca.dot(z, moment) + (0 if qdd is None else armature * qdd[5 * k + m]))
            B[side].append(ca.horzcat(_cross(z, c[side] - o).T, z.T))  # per wrench about the centre
    B = {s: ca.vertcat(*B[s]) for s in B}  # (5, 6)
    W = {s: ca.vertcat(F_tot, M_tot - _cross(c[s], F_tot)) for s in c}  # total wrench about each centre
    u = _least_torque(B["left"], B["right"], ca.vertcat(*own["left"]), ca.vertcat(*own["right"]), W["right"],
                      c["left"] - c["right"], stall)
    r = c["left"] - c["right"]
    u_r = W["right"] - ca.vertcat(u[:3], u[3:] + _cross(r, u[:3]))
    cl, cr = contact[0], contact[1]
    w_l = cl * cr * u + cl * (1 - cr) * W["left"]
    w_r = cl * cr * u_r + cr * (1 - cl) * W["right"]
    return ca.vertcat(ca.vertcat(*own["left"]) - B["left"] @ w_l, ca.vertcat(*own["right"]) - B["right"] @ w_r)


def _least_torque(B_l, B_r, a_l, a_r, W_r, r, stall):
    """w_left (6) minimising sum ((a - B w) / stall)^2 over both legs, w_right = W_r - X w_left,
    as ``robonova.dynamics.contact.least_torque_split`` builds it (moments per MOMENT_SCALE, TIE)."""
    ca = optional.load("casadi")

    S = ca.DM(np.r_[np.ones(3), np.full(3, MOMENT_SCALE)])
    Sd = ca.diag(S)
    rs = r / MOMENT_SCALE
    X = ca.SX.eye(6)
    X[3:, :3] = ca.skew(rs)
    G_l = B_l @ Sd / stall
    G_r = B_r @ Sd @ X / stall
    e_l = a_l / stall
    e_r = (a_r - B_r @ Sd @ (W_r / S)) / stall
    H = G_l.T @ G_l + G_r.T @ G_r + TIE * (ca.SX.eye(6) + X.T @ X)
    g = -G_l.T @ e_l + G_r.T @ e_r - TIE * X.T @ (W_r / S)
    return ca.solve(H, -g) * S


def torque_margins(tau, qd, servo, ratio=Thresholds.max_torque_ratio):
    """(20,) SX, >= 0 iff |tau_j| <= ratio x available_j for every joint, where available is
    ``robonova.dynamics.torque``'s: stall (1 - qd sign(tau) / no-load speed) - friction. Each sign's row
    is the constraint when tau has that sign and slack otherwise, so the pair is exact."""
    ca = optional.load("casadi")

    st, w0, f = servo.stall_torque(), servo.no_load_speed(), servo.friction_loss
    up = ratio * (st * (1 - qd / w0) - f) - tau
    down = ratio * (st * (1 + qd / w0) - f) + tau
    return ca.vertcat(up, down)


def contact_of(phase) -> np.ndarray:
    """(N, 2) contact flags (left, right) of gait-table phases."""
    phase = np.asarray(phase).astype(str)
    return np.stack([phase != "right", phase != "left"], axis=1).astype(float)
