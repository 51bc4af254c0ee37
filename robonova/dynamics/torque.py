"""Joint torques of a walk: free-floating inverse dynamics with the ground reaction split
between the feet, the servo's available torque, and the sag-compensated servo targets.

Inverse dynamics: Pinocchio's RNEA on the free-flyer model, one call per sample, on a copy
of the model whose ``armature`` holds ``servo.armature`` (the rotor's inertia seen at the
joint) for every actuated joint, so the torques include the rotors. Its six base rows are
the ground wrench W the feet must supply (about the torso origin, world axes: the torso is
upright). A foot wrench w (force, moment about the foot's rectangle centre c, world axes:
the soles are flat) takes z_j · ((c - o_j) x f + m) off every joint j of that leg (axis z_j
through o_j): tau = tau_rnea - B w, which is what ``pin.rnea`` with ``fext`` gives.

Split: single support, the stance foot carries W (unique). Double support, the least-torque
split: w_L minimises sum over the 10 leg joints of (tau_j / stall)^2 with w_R = W - X w_L,
so the balance is exact by construction and only the contact inequalities are iterative:
each foot's wrench inside the contact wrench cone of its sole rectangle (Caron, Pham,
Nakamura, ICRA 2015: unilateral, CoP inside the rectangle, friction and yaw friction for
a friction pyramid inscribed in the Coulomb cone of ``mu``). A vectorised (over samples)
primal-dual interior-point method (Mehrotra) solves all double-support samples at once. An
elastic variable sigma >= 0 relaxes every cone row (each scaled to newtons of normal
force): when no split exists (the ZMP outside the support polygon) the result is the
least-violating split (smallest sigma, then least torque) and the sample is flagged.

Available torque (N·m) of joint j at speed qd in the direction of its torque:
``servo.available_torque(qd, sign(tau)) - servo.friction_loss``, i.e.
stall (1 - qd sign(tau) / no-load speed) - friction, friction counted against the servo
in every case. ratio = |tau| / available (inf if available <= 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import joints, optional
from ..errors import InvalidInput, ModelError
from ..files import to_json
from ..motion import Motion, yaw_frame
from ..robot import Robot, kk
from ..robot.robot_data import load
from .contact import DEFAULT_MU, contact_cone, cross, least_torque_split, transport

JOINT_NAMES = joints.NAMES
FRICTION_VELOCITY = 0.01  # rad/s: the friction sign term ramps linearly within ± this speed
SOLE_TOLERANCE = 1e-4  # m: the sole columns against the joints' forward kinematics
SIDES = joints.SIDES
LEG = joints.LEG_COLUMNS



@dataclass(frozen=True)
class TorqueProfile:
    """Joint torques of a motion, JOINT_NAMES order. tau: net torque the servo gives (N·m,
    with the rotors' inertia); available: what it can give then (see the module);
    wrench[side]: the ground's wrench on the foot (N, N·m about the sole point, world axes),
    zero off the ground; cop[side] (N, 2) world; infeasible: no admissible split (the ZMP
    outside the support polygon or too little friction); violation: its size (N)."""

    t: np.ndarray
    phase: np.ndarray
    tau: np.ndarray
    available: np.ndarray
    ratio: np.ndarray
    stall: float
    wrench: dict
    cop: dict
    infeasible: np.ndarray
    violation: np.ndarray
    joint_names: tuple = JOINT_NAMES
    servo: Any = None  # the servo model the torques were judged against (robot_data.Servo)

    def peaks(self) -> dict:
        """Per joint: peak |tau| and when; peak ratio, when, the torque and available then."""
        out = {}
        for j, name in enumerate(self.joint_names):
            i, k = int(np.argmax(np.abs(self.tau[:, j]))), int(np.argmax(self.ratio[:, j]))
            out[name] = {"peak_torque": float(abs(self.tau[i, j])), "t_peak_torque": float(self.t[i]),
                         "peak_stall_ratio": float(abs(self.tau[i, j]) / self.stall),
                         "peak_ratio": float(self.ratio[k, j]), "t_peak_ratio": float(self.t[k]),
                         "torque_at_peak_ratio": float(self.tau[k, j]),
                         "available_at_peak_ratio": float(self.available[k, j]), "phase": str(self.phase[k])}
        return out

    def summary(self) -> dict:
        peaks = self.peaks()
        worst = max(peaks, key=lambda n: peaks[n]["peak_ratio"])
        bad = np.flatnonzero(self.infeasible)
        return {"stall_torque": self.stall, "joints": peaks,
                "worst": {"joint": worst, "ratio": peaks[worst]["peak_ratio"], "t": peaks[worst]["t_peak_ratio"]},
                "infeasible_samples": len(bad),
                "first_infeasible_t": float(self.t[bad[0]]) if len(bad) else None,
                "max_violation_N": float(self.violation.max(initial=0.0))}

    def to_json(self) -> str:
        return to_json(self.summary(), indent=2)


def _servo(servo):
    if servo is None:
        return load().servo
    return servo


def torque_profile(robot: Robot, motion: Motion, servo=None, mu: float = DEFAULT_MU, armature: bool = True,
                   strict: bool = True) -> TorqueProfile:
    """Joint torques of an upright-torso ``Motion`` (SI, world frame); with ``strict`` its soles
    are checked against where its joints put them (FK)."""
    pin = optional.load("pinocchio")

    if not robot.free_flyer:
        raise ModelError("torques need the free-flyer model: robonova.load(free_flyer=True)")
    if not isinstance(motion, Motion):
        raise InvalidInput(f"motion must be a robonova.motion.Motion, not {type(motion).__name__}")
    servo = servo or robot.servo  # the robot's data (docs/model.md, "Robot data")
    if not mu > 0:
        raise InvalidInput(f"the friction coefficient mu must be > 0, not {mu}")
    # in each sample's yaw frame (the torso's yaw rate included); the CoPs turned back to the world
    frame = yaw_frame(motion)
    motion = frame.local
    t, phase, base, q, dq = motion.t, motion.phase, motion.base, motion.q, motion.dq
    n = len(t)
    model = pin.Model(robot.model)  # a copy: the caller's model keeps its armature
    model.armature[:] = 0.0
    if armature:
        model.armature[robot._vidx] = servo.armature
    data = model.createData()
    Q, V, A = robot.q(q, base), robot.v(dq, motion.dbase, frame.omega), robot.v(motion.ddq, frame.spatial, frame.domega)
    tau0 = np.empty((n, model.nv))
    for i in range(n):
        tau0[i] = pin.rnea(model, data, Q[i], V[i], A[i])
    W = tau0[:, :6]  # the ground's total wrench about the torso origin
    tau = tau0[:, robot._vidx].copy()
    qd = {name: q[:, j] for j, name in enumerate(JOINT_NAMES)}
    B, cones, centre, sole = {}, {}, {}, {}
    for side, given in zip(SIDES, (motion.l_sole, motion.r_sole)):
        T = kk.chain_transforms(f"{side[0]}_sole", qd)
        sole[side], R = base + T[-1][:, :3, 3], T[-1][:, :3, :3]
        err = np.linalg.norm(sole[side] - given, axis=1)
        if strict and err.max() > SOLE_TOLERANCE:
            i = int(np.argmax(err))
            raise InvalidInput(f"the {side} sole column is {err[i] * 1000:.2f} mm from where the joints put the "
                               f"{side} sole at t = {t[i]:.3f} s")
        tilt = np.abs(R - np.eye(3)).max(axis=(1, 2))
        if strict and tilt.max() > 1e-6:
            raise InvalidInput(f"the {side} sole is not flat at t = {t[int(np.argmax(tilt))]:.3f} s")
        C, c2 = contact_cone(robot.sole_rectangle(side), mu)
        cones[side] = C
        centre[side] = sole[side] + np.r_[c2, 0.0]
        z = np.stack([Tj[:, :3, 2] for Tj in T[:-1]], axis=1)  # (N, 5, 3) joint axes
        o = base[:, None, :] + np.stack([Tj[:, :3, 3] for Tj in T[:-1]], axis=1)
        B[side] = np.concatenate([cross(z, centre[side][:, None, :] - o), z], axis=2)  # (N, 5, 6)
    w = {s: np.zeros((n, 6)) for s in SIDES}
    for side in SIDES:  # single support: the stance foot takes W
        k = phase == side
        w[side][k] = transport(W[k], base[k] - centre[side][k])
    dbl = np.flatnonzero(phase == "double")
    violation = np.zeros(n)
    if len(dbl):
        wl, wr, violation[dbl], _ = least_torque_split(
            B["left"][dbl], B["right"][dbl], tau[dbl][:, LEG["left"]], tau[dbl][:, LEG["right"]],
            transport(W[dbl], base[dbl] - centre["right"][dbl]), centre["left"][dbl] - centre["right"][dbl],
            cones["left"], cones["right"], servo.stall_torque())
        w["left"][dbl], w["right"][dbl] = wl, wr
    for side in SIDES:
        tau[:, LEG[side]] -= np.einsum("nij,nj->ni", B[side], w[side])
        k = phase == side
        violation[k] = np.maximum(0.0, -(w[side][k] @ cones[side].T).min(axis=1))
    avail = servo.available_torque(dq, np.sign(tau)) - servo.friction_loss
    with np.errstate(divide="ignore"):
        ratio = np.where(avail > 0, np.abs(tau) / np.where(avail > 0, avail, 1.0), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):  # CoP = centre + (-m_y, m_x) / f_z
        cop = {s: frame.to_world(np.where(w[s][:, 2:3] > 0, centre[s][:, :2] + w[s][:, [4, 3]] * [-1, 1] / w[s][:, 2:3],
                                          np.nan)) for s in SIDES}
    at_sole = {s: transport(w[s], centre[s] - sole[s]) for s in SIDES}
    return TorqueProfile(t, phase, tau, avail, ratio, servo.stall_torque(), at_sole, cop,
                         violation > 1e-6, violation, servo=servo)


def table_motion(table) -> Motion:
    """The ``Motion`` of a gait table (what ``GaitTable.motion()`` returns; this layer takes any
    object with a table's columns): the rates and accelerations of the clamped cubic spline
    through its samples (at rest at both ends), the curve ``robonova send`` resamples it with."""
    return table.motion()


def torque_profile_from_table(robot: Robot, table, servo=None, mu: float = DEFAULT_MU,
                              armature: bool = True, strict: bool = True) -> TorqueProfile:
    """``torque_profile`` of a gait table, its rates from ``table_motion``. With
    ``strict=False`` a table whose sole columns are not where its joints put the soles (what
    ``check``'s FK test judges) is taken by its joints."""
    return torque_profile(robot, table_motion(table), servo, mu, armature, strict)


def commanded_targets(profile: TorqueProfile, q, dq, servo=None, friction: bool = True) -> np.ndarray:
    """(N, 18) servo targets (rad) that make position servos reach ``q`` under load.

    The servo model: output = k (target - q) - b qd - f s(qd), k = servo.position_gain,
    b = servo.back_emf_damping() (the torque-speed line's slope), f = servo.friction_loss,
    s(qd) = clip(qd / FRICTION_VELOCITY, -1, 1) (Coulomb friction, a linear ramp through
    rest; left out with ``friction=False``). Output = tau gives
    target = q + (tau + b qd + f s(qd)) / k. The drive saturates where |k (target - q)|
    exceeds the stall torque: there ``profile.ratio`` is above 1 and no target helps.
    """
    servo = _servo(servo or profile.servo)
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    if q.shape != profile.tau.shape or dq.shape != profile.tau.shape:
        raise InvalidInput(f"q and dq must have the profile's shape {profile.tau.shape}, got {q.shape}, {dq.shape}")
    act = profile.tau + servo.back_emf_damping() * dq
    if friction:
        act = act + servo.friction_loss * np.clip(dq / FRICTION_VELOCITY, -1.0, 1.0)
    return q + act / servo.position_gain
