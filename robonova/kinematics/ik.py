"""Analytic inverse kinematics of the arms and legs (Paul's method, docs/model.md).

The formulas are written once over ``robonova.kinematics.backend``: ``leg_ik``/``arm_ik`` evaluate
them with numpy on any number of targets at once (no Python loop over points) and check
reach; ``leg_ik_expr``/``arm_ik_expr`` build the same formulas as CasADi expressions for
the optimiser. All inputs and outputs are SI: metres in the torso frame, radians.

Leg: the target is the sole point (foot frame 10) with the sole flat (sole frame parallel
to the torso frame). Only the knee-forward branch (θ6 >= 0) is returned: it is the one
the robot's knee can take. Arm: the target is the hand end point; two elbow branches.
"""

from __future__ import annotations

import numpy as np

from .. import joints
from ..errors import InvalidInput, Unreachable
from ..robot.kk import LENGTHS, SIDE_SIGN
from ..robot.limits import joint_limits
from .backend import NUMPY, Backend, casadi
from .jet import JET, Jet

#: one leg's and one arm's joints, in the order the IK returns them (``robonova.joints``)
LEG_JOINTS = joints.LEG
ARM_JOINTS = joints.ARM

_L = LENGTHS


def _sign(side: str) -> int:
    if not isinstance(side, str) or side not in SIDE_SIGN:
        raise InvalidInput(f"side must be 'left' or 'right', not {side!r}")
    return SIDE_SIGN[side]


# --- the formulas, backend-agnostic ------------------------------------------------------

def leg_formulas(s: int, px, py, pz, B: Backend):
    """θ4..θ8 and the knee's cosine for a flat sole at (px, py, pz) (docs/model.md, B.2.1).

    With the sole flat, Paul's general solution reduces to: θ4 from the roll plane,
    θ8 = -θ4, a planar two-link problem (l8, l9) for θ5, θ6, and θ7 = -θ5 - θ6.
    """
    l6, l7, l8, l9, l10, l11 = (_L[k] for k in ("l6", "l7", "l8", "l9", "l10", "l11"))
    ry = py - s * l6  # ankle-roll axis point relative to the hip-roll axis, roll plane
    rz = pz + l11
    t4 = B.atan2(ry, -rz)
    c4, s4 = B.cos(t4), B.sin(t4)
    r1 = ry * s4 - rz * c4 - l7 - l10  # hip pitch to ankle pitch, along the leg
    r2 = -px  # ... and across it (backwards positive)
    c6 = (r1 * r1 + r2 * r2 - l8 * l8 - l9 * l9) / (2 * l8 * l9)
    return t4, r1, r2, c6


def leg_from_c6(t4, r1, r2, c6, B: Backend):
    l8, l9 = _L["l8"], _L["l9"]
    s6 = B.root(1 - c6 * c6)  # knee forward: θ6 in [0, π]
    t6 = B.atan2(s6, c6)
    b1 = l8 + l9 * c6
    b2 = l9 * s6
    t5 = B.atan2(b1 * r2 - b2 * r1, b1 * r1 + b2 * r2)
    t7 = -t5 - t6
    t8 = -t4
    return t4, t5, t6, t7, t8


def arm_formulas(s: int, px, py, pz, B: Backend):
    """θ1 and cos θ3 of the arm (docs/model.md; l3 where the thesis's eq. 2.13/2.20 print l1)."""
    l2, l3, l4, l5 = _L["l2"], _L["l3"], _L["l4"], _L["l5"]
    t1 = B.atan2(-px, l3 - pz)
    c3 = (px * px + py * py + (pz - l3) ** 2 - 2 * s * l2 * py + l2 * l2 - l4 * l4 - l5 * l5) / (
        2 * l4 * l5
    )
    return t1, c3


def arm_from_c3(s: int, px, py, pz, t1, c3, elbow_sign, B: Backend):
    l2, l3, l4, l5 = _L["l2"], _L["l3"], _L["l4"], _L["l5"]
    s3 = elbow_sign * B.root(1 - c3 * c3)
    t3 = B.atan2(s3, c3)
    b1 = l4 + l5 * c3
    b2 = l5 * s3
    r1 = (l3 - pz) * B.cos(t1) - px * B.sin(t1)
    r2 = py - s * l2
    t2 = B.atan2(b1 * r2 - b2 * r1, b1 * r1 + b2 * r2)
    return t1, t2, t3


# --- numpy front ends with checks ----------------------------------------------------------

def _targets(position, what: str) -> np.ndarray:
    try:
        p = np.asarray(position, dtype=float)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{what}: position must be numbers of shape (3,) or (N, 3)") from e
    if p.ndim not in (1, 2) or p.shape[-1] != 3:
        raise InvalidInput(f"{what}: position must have shape (3,) or (N, 3), not {p.shape}")
    bad = ~np.isfinite(p).all(axis=-1)
    if np.any(bad):
        i = int(np.flatnonzero(np.atleast_1d(bad))[0])
        raise InvalidInput(f"{what}: position has a non-finite value (first at index {i})")
    return p


def _raise_unreachable(limb, p, excess, reach, detail):
    excess = np.atleast_1d(excess)
    bad = np.flatnonzero(excess > 0)
    i = int(bad[0])
    pts = np.atleast_2d(p)
    index = None if p.ndim == 1 else i
    raise Unreachable(limb, pts[i], excess[i], np.atleast_1d(reach)[i] if np.ndim(reach) else reach,
                      count=len(bad), index=index, detail=detail)


def leg_ik(side: str, position) -> np.ndarray:
    """Joint angles of one leg that put its sole point at ``position``, sole flat.

    Args:
        side: "left" or "right".
        position: sole point (foot frame 10 origin) in the torso frame, m; shape (3,) or (N, 3).

    Returns:
        radians, shape (5,) or (N, 5): hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll
        (the thesis's θ4..θ8), knee-forward branch.

    Raises:
        Unreachable: a target the hip-pitch-to-ankle-pitch chain (l8 + l9) cannot span,
            naming the side, the first target, and by how much (m).
        InvalidInput: wrong shape, non-finite values, unknown side.
    """
    s = _sign(side)
    p = _targets(position, f"{side} leg")
    t4, r1, r2, c6 = leg_formulas(s, p[..., 0], p[..., 1], p[..., 2], NUMPY)
    if np.any(np.abs(c6) > 1):
        l8, l9 = _L["l8"], _L["l9"]
        dist = np.hypot(r1, r2)
        excess = np.maximum(dist - (l8 + l9), abs(l8 - l9) - dist)
        excess = np.where(np.abs(c6) > 1, np.maximum(excess, 1e-15), 0.0)
        _raise_unreachable(f"{side} leg", p, excess, l8 + l9,
                           f" (hip pitch to ankle pitch {np.atleast_1d(dist)[np.argmax(np.atleast_1d(excess))]:.4f} m,"
                           f" the leg spans {abs(l8 - l9):.4f}..{l8 + l9:.4f} m)")
    return np.stack(leg_from_c6(t4, r1, r2, c6, NUMPY), axis=-1)


def leg_ik_motion(side: str, position, velocity, acceleration) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``leg_ik`` along a path of the sole target, with the joints' rates and accelerations: the
    IK's formulas differentiated exactly (``robonova.kinematics.jet``), no finite differences.

    Args: the sole point in the torso frame (m) and its first and second time derivatives
    (m/s, m/s²), each of shape (N, 3). Returns three (N, 5) arrays, rad, rad/s and rad/s², in
    ``leg_ik``'s joint order; the angles are ``leg_ik``'s to the bit. Raises what ``leg_ik`` raises.
    """
    s = _sign(side)
    p = _targets(position, f"{side} leg")
    v, a = (np.broadcast_to(np.asarray(x, dtype=float), p.shape) for x in (velocity, acceleration))
    px, py, pz = (Jet(p[..., i], v[..., i], a[..., i]) for i in range(3))
    t4, r1, r2, c6 = leg_formulas(s, px, py, pz, JET)
    if np.any(np.abs(c6.x) > 1):
        leg_ik(side, p)  # raises Unreachable, naming the first target out of reach
    thetas = leg_from_c6(t4, r1, r2, c6, JET)
    return tuple(np.stack([getattr(th, k) for th in thetas], axis=-1) for k in ("x", "d", "dd"))  # type: ignore[return-value]


def arm_ik(side: str, position, branch: str = "limits", limits=None) -> np.ndarray:
    """Joint angles of one arm that put its hand end point at ``position``.

    Args:
        side: "left" or "right".
        position: hand end point in the torso frame, m; shape (3,) or (N, 3).
        branch: "limits" (default): per target the first solution inside the joint
            limits, trying the elbow-positive branch, the negative one, then both again
            with the shoulder turned over (θ1 + π); "positive" or "negative": that branch
            of sin θ3; "both": an array of shape (2, ..., 3), positive branch first.
        limits: {joint name: (lower, upper)} (rad); default: the robot's joint limits.

    Returns:
        radians, shape (..., 3): shoulder_pitch, shoulder_roll, elbow (θ1, θ2, θ3).

    Raises:
        Unreachable: |cos θ3| > 1 (the thesis's program silently took a complex number's
            real part there), or for branch="limits" no solution inside the limits.
    """
    s = _sign(side)
    p = _targets(position, f"{side} arm")
    px, py, pz = p[..., 0], p[..., 1], p[..., 2]
    t1, c3 = arm_formulas(s, px, py, pz, NUMPY)
    l2, l3, l4, l5 = _L["l2"], _L["l3"], _L["l4"], _L["l5"]
    if np.any(np.abs(c3) > 1):
        dist = np.sqrt(px**2 + (py - s * l2) ** 2 + (pz - l3) ** 2)
        excess = np.where(np.abs(c3) > 1,
                          np.maximum(np.maximum(dist - (l4 + l5), abs(l4 - l5) - dist), 1e-15), 0.0)
        _raise_unreachable(f"{side} arm", p, excess, l4 + l5,
                           f" (the arm spans {abs(l4 - l5):.4f}..{l4 + l5:.4f} m from the shoulder)")
    pos = np.stack(arm_from_c3(s, px, py, pz, t1, c3, 1.0, NUMPY), axis=-1)
    neg = np.stack(arm_from_c3(s, px, py, pz, t1, c3, -1.0, NUMPY), axis=-1)
    if branch == "positive":
        return pos
    if branch == "negative":
        return neg
    if branch == "both":
        return np.stack([pos, neg])
    if branch != "limits":
        raise InvalidInput(f"branch must be 'limits', 'positive', 'negative' or 'both', not {branch!r}")
    if limits is None:
        limits = joint_limits()
    prefix = "l_" if s > 0 else "r_"
    lo = np.array([limits[prefix + j][0] for j in ARM_JOINTS])
    hi = np.array([limits[prefix + j][1] for j in ARM_JOINTS])
    # four candidates: both elbow branches, for θ1 and for θ1 + π (the arm turned over)
    t1b = np.where(t1 > 0, t1 - np.pi, t1 + np.pi)
    candidates = [pos, neg] + [np.stack(arm_from_c3(s, px, py, pz, t1b, c3, e, NUMPY), axis=-1)
                               for e in (1.0, -1.0)]
    out = np.full_like(pos, np.nan)
    for c in candidates[::-1]:  # the first inside the limits wins
        ok = np.all((c >= lo) & (c <= hi), axis=-1)
        out = np.where(ok[..., None], c, out)
    found = ~np.isnan(out[..., 0])
    if not np.all(found):
        _raise_unreachable(f"{side} arm", p, np.where(found, 0.0, 1e-15), l4 + l5,
                           " (within geometric reach, but no elbow branch is inside the joint limits)")
    return out


# --- CasADi twins ---------------------------------------------------------------------------

def leg_ik_expr(side: str, px, py, pz):
    """The leg IK as CasADi expressions (θ4..θ8), from the same formulas as ``leg_ik``.

    No reach check: the optimiser constrains |cos θ6| <= 1 - margin itself (see
    ``leg_knee_cosine_expr``).
    """
    B = casadi()
    t4, r1, r2, c6 = leg_formulas(_sign(side), px, py, pz, B)
    return leg_from_c6(t4, r1, r2, c6, B)


def leg_knee_cosine_expr(side: str, px, py, pz):
    """cos θ6 of the leg IK as a CasADi expression; |cos θ6| <= 1 means reachable."""
    return leg_formulas(_sign(side), px, py, pz, casadi())[3]


def arm_ik_expr(side: str, px, py, pz, elbow_sign: float = 1.0):
    """The arm IK as CasADi expressions (θ1, θ2, θ3), from the same formulas as ``arm_ik``."""
    B = casadi()
    s = _sign(side)
    t1, c3 = arm_formulas(s, px, py, pz, B)
    return arm_from_c3(s, px, py, pz, t1, c3, elbow_sign, B)
