"""Joint-limit and singularity margins, vectorised over many configurations.

Joint-limit margin: per joint, the distance (rad) from the value to the nearer limit;
negative outside the limits.

Singularity margin: per limb, the smallest singular value of the limb's Jacobian, from
the K-K chain (docs/model.md, eq. 2.64), computed for all samples at once.

- Leg (5 joints, sole pose): the 6x5 Jacobian of the sole frame with its angular rows
  scaled by ``LEG_SCALE`` = l8 + l9 (m), so that sigma is in m/rad for every column:
  a unit joint rate moves the sole by sigma metres per second at least. Falls to 0 with
  the knee straight (sin θ6 = 0).
- Arm (3 joints, hand point): the 3x3 position Jacobian of the hand end point, in m/rad
  (the arm's IK is position only). Falls to 0 with the elbow straight (sin θ3 = 0) or the
  hand on the shoulder-pitch axis (eq. 2.70, 2.82).

``explain`` names the analytic condition of docs/model.md, "Singularities", closest to holding for each sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import joints
from ..errors import InvalidInput
from ..robot.kk import LENGTHS, SIDE_PREFIX, chain_transforms

JOINT_NAMES = joints.NAMES

LEG_SCALE = LENGTHS["l8"] + LENGTHS["l9"]
LIMBS = joints.LIMBS
_END = {"leg": "{p}_sole", "arm": "{p}_hand"}


def _joint_matrix(q) -> np.ndarray:
    try:
        q = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"joint values must be numbers of shape (..., {len(JOINT_NAMES)})") from None
    if q.ndim == 0 or q.shape[-1] != len(JOINT_NAMES):
        raise InvalidInput(f"expected joint values of shape (..., {len(JOINT_NAMES)}), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InvalidInput(f"joint values must be finite (first non-finite at index {int(np.argmin(np.isfinite(q).ravel()))})")
    return np.atleast_2d(q)


def joint_limit_margin(q, lower, upper) -> np.ndarray:
    """(N, 18) distance to the nearer limit, rad (negative outside)."""
    q = _joint_matrix(q)
    return np.minimum(q - np.asarray(lower), np.asarray(upper) - q)


def limb_joint_names(limb: str) -> list[str]:
    """The joints of a limb (``robonova.joints.limb_joints``), as a list."""
    return list(joints.limb_joints(limb))


def limb_jacobian(limb: str, q) -> np.ndarray:
    """(N, 6, n) geometric Jacobian of the limb's end frame in the torso frame, from K-K.

    Columns [z_j x (o_end - o_j); z_j] (eq. 2.64), linear rows first (the same convention
    as Pinocchio's LOCAL_WORLD_ALIGNED).
    """
    side, kind = limb.split("_")
    q = _joint_matrix(q)
    names = limb_joint_names(limb)
    idx = [JOINT_NAMES.index(j) for j in names]
    Ts = chain_transforms(_END[kind].format(p=SIDE_PREFIX[side]), {j: q[:, i] for j, i in zip(names, idx)})
    o_end = Ts[-1][:, :3, 3]
    cols = []
    for T in Ts[: len(names)]:
        z, o = T[:, :3, 2], T[:, :3, 3]
        cols.append(np.concatenate([np.cross(z, o_end - o), z], axis=-1))
    return np.stack(cols, axis=-1)


def singular_margin(limb: str, q) -> np.ndarray:
    """(N,) smallest singular value (m/rad) of the limb's Jacobian, scaled as documented."""
    q = _joint_matrix(q)
    cols = [JOINT_NAMES.index(j) for j in limb_joint_names(limb)]
    if len(q) > 1 and not np.ptp(q[:, cols], axis=0).any():  # a limb held still: one solve
        return np.repeat(singular_margin(limb, q[:1]), len(q))
    J = limb_jacobian(limb, q)
    if limb.endswith("leg"):
        J = np.concatenate([J[:, :3], LEG_SCALE * J[:, 3:]], axis=1)
    else:
        J = J[:, :3]
    G = np.swapaxes(J, 1, 2) @ J
    return np.sqrt(np.clip(np.linalg.eigvalsh(G)[:, 0], 0.0, None))


def explain(limb: str, q) -> tuple[np.ndarray, np.ndarray]:
    """(labels, measures): the condition (docs/model.md, "Singularities") nearest to holding per sample.

    Measures are dimensionless, 0 when the condition holds: |sin θ6| (knee straight) for a
    leg; |sin θ3| (elbow straight) or the hand's distance to the shoulder-pitch axis over
    l4 + l5 (end point on the first joint's axis) for an arm.
    """
    q = _joint_matrix(q)
    names = limb_joint_names(limb)
    cols = [JOINT_NAMES.index(j) for j in names]
    if len(q) > 1 and not np.ptp(q[:, cols], axis=0).any():  # a limb held still
        labels, m = explain(limb, q[:1])
        return np.repeat(labels, len(q)), np.repeat(m, len(q))
    if limb.endswith("leg"):
        m = np.abs(np.sin(q[:, JOINT_NAMES.index(names[2])]))
        return np.full(len(q), "knee straight", dtype=object), m
    elbow = np.abs(np.sin(q[:, JOINT_NAMES.index(names[2])]))
    side = limb.split("_")[0]
    Ts = chain_transforms(f"{SIDE_PREFIX[side]}_hand",
                          {j: q[:, JOINT_NAMES.index(j)] for j in names})
    z1, o1, p = Ts[0][:, :3, 2], Ts[0][:, :3, 3], Ts[-1][:, :3, 3]
    axis = np.linalg.norm(np.cross(z1, p - o1), axis=-1) / (LENGTHS["l4"] + LENGTHS["l5"])
    labels = np.where(elbow <= axis, "elbow straight", "end point on the first joint's axis").astype(object)
    return labels, np.minimum(elbow, axis)


@dataclass(frozen=True)
class Margins:
    """Margins of many configurations (rows = samples)."""

    joint_limit: np.ndarray  # (N, 18) rad
    singular: dict  # limb -> (N,) m/rad

    def min_singular(self, limbs=LIMBS) -> float:
        return float(min(self.singular[k].min() for k in limbs))


def margins(q, lower, upper, limbs=LIMBS) -> Margins:
    """All margins of configurations ``q`` (N, 18) against limits ``lower``/``upper``."""
    q = _joint_matrix(q)
    return Margins(joint_limit_margin(q, lower, upper), {k: singular_margin(k, q) for k in limbs})
