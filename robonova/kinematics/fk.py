"""Forward kinematics of the K-K chains on any backend (numpy arrays or CasADi symbols).

The numpy path is ``robonova.robot.kk.chain_transforms`` (vectorised over samples); the
CasADi path multiplies the same rows' transforms, written out once here, on symbols. Both are
tested against each other and against Pinocchio on the URDF.
"""

from __future__ import annotations

import numpy as np

from ..robot import kk
from .backend import NUMPY, Backend


def joint_transform(row: kk.ResolvedRow, q, backend: Backend):
    """^{parent}T_{frame} of one row at joint value ``q`` on ``backend`` (eq. 2.6)."""
    if backend is NUMPY:
        return kk.joint_transform(row, q)
    B = backend
    one = B.ones_like(q)
    zero = B.zeros_like(q)
    theta = q + row.theta0 if row.joint is not None else zero + row.theta0
    cb, sb = np.cos(row.beta), np.sin(row.beta)
    ca_, sa = np.cos(row.alpha), np.sin(row.alpha)
    ct, st = B.cos(theta), B.sin(theta)
    # Rz(beta) Tz(b) Rx(alpha) Tx(d) Rz(theta) Tz(r), expanded (Khalil & Kleinfinger 1986)
    rows_ = [
        [cb * ct - sb * ca_ * st, -cb * st - sb * ca_ * ct, sb * sa * one,
         cb * row.d + sb * sa * row.r * one],
        [sb * ct + cb * ca_ * st, -sb * st + cb * ca_ * ct, -cb * sa * one,
         sb * row.d - cb * sa * row.r * one],
        [sa * st, sa * ct, ca_ * one, ca_ * row.r + row.b + zero],
        [zero, zero, zero, one],
    ]
    T = B.matrix([[x * one if isinstance(x, float) else x for x in r] for r in rows_])
    if row.post_ry:
        c, s = np.cos(row.post_ry), np.sin(row.post_ry)
        Ry = np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])
        T = B.matmul(T, Ry)
    return T


def chain_transforms(end_frame: str, q: dict, backend: Backend = NUMPY) -> list:
    """[^{torso}T_j for every row of the chain to ``end_frame``], in order. ``q`` maps joint
    names to values (missing joints are 0)."""
    if backend is NUMPY:
        return kk.chain_transforms(end_frame, q)
    out: list = []
    T = None
    for row in kk.chain_rows(end_frame):
        qj = q.get(row.joint, 0.0) if row.joint else 0.0
        Tj = joint_transform(row, qj, backend)
        T = Tj if T is None else backend.matmul(T, Tj)
        out.append(T)
    return out


def fk(end_frame: str, q: dict, backend: Backend = NUMPY):
    """^{torso}T_{end_frame} on ``backend``."""
    return chain_transforms(end_frame, q, backend)[-1]
