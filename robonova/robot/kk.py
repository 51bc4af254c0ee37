"""The robot's Khalil-Kleinfinger (K-K) table: the one source of its geometry.

One joint (docs/model.md, eq. 2.6)::

    ^{j-1}T_j = Rz(beta) Tz(b) Rx(alpha) Tx(d) Rz(theta) Tz(r),   theta = q + theta0

``KK_TABLE`` below is the corrected table of docs/model.md, written once. Arm and leg rows use the
side sign s (+1 left, -1 right) and the prefix ``{p}`` ("l" or "r"). The URDF
(``robonova.robot.urdf_writer``), the numeric FK here and the CasADi FK
(``robonova.kinematics.fk``) all come from it. Joint names come from ``robonova.joints``.
Lengths are in metres (Table 2.1), angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import pi

import numpy as np

from .. import joints as J

#: Link lengths of Table 2.1, in metres.
LENGTHS: dict[str, float] = {
    "l1": 0.080,  # base to head yaw axis (vertical)
    "l2": 0.073,  # base to shoulder (lateral)
    "l3": 0.0655,  # base to shoulder (vertical)
    "l4": 0.048,  # upper arm
    "l5": 0.0898,  # forearm to hand end point
    "l6": 0.028,  # base to hip (lateral)
    "l7": 0.040,  # hip roll axis to hip pitch axis
    "l8": 0.0584,  # thigh
    "l9": 0.048,  # shank
    "l10": 0.040,  # ankle pitch axis to ankle roll axis
    "l11": 0.012,  # ankle roll axis to sole
}

SIDES = J.SIDES
SIDE_SIGN = J.SIGN
SIDE_PREFIX = J.PREFIX
_H, _A, _L = J.HEAD, ["{p}_" + j for j in J.ARM], ["{p}_" + j for j in J.LEG]


@dataclass(frozen=True)
class Len:
    """A length entry of the table: ``LENGTHS[symbol]``, times s when ``sided``."""

    symbol: str
    sided: bool = False

    def value(self, s: int) -> float:
        return LENGTHS[self.symbol] * (s if self.sided else 1)


@dataclass(frozen=True)
class KKRow:
    """One row of the K-K table: the frame ``frame`` placed in its parent's frame.

    ``joint`` is the revolute joint's name (None for a fixed frame). ``post_ry`` is an extra
    rotation about y applied after the row (used only to turn foot frame 10 into a z-up sole).
    """

    chain: str
    frame: str
    parent: str
    joint: str | None
    beta: float
    b: Len | None
    alpha: float
    d: Len | None
    theta0: float
    r: Len | None
    post_ry: float = 0.0

    def resolve(self, side: str | None) -> ResolvedRow:
        """The row with its prefix and side sign applied (lengths become floats)."""
        s = 1 if side is None else SIDE_SIGN[side]
        p = "" if side is None else SIDE_PREFIX[side]
        val = lambda x: 0.0 if x is None else x.value(s)
        return ResolvedRow(
            chain=self.chain, side=side, frame=self.frame.format(p=p), parent=self.parent.format(p=p),
            joint=None if self.joint is None else self.joint.format(p=p), beta=self.beta, b=val(self.b), alpha=self.alpha,
            d=val(self.d), theta0=self.theta0, r=val(self.r), post_ry=self.post_ry,
        )


@dataclass(frozen=True)
class ResolvedRow:
    chain: str
    side: str | None
    frame: str
    parent: str
    joint: str | None
    beta: float
    b: float
    alpha: float
    d: float
    theta0: float
    r: float
    post_ry: float


_D90 = pi / 2

#: docs/model.md, corrected. Columns: beta, b, alpha, d, theta0 (theta = q + theta0), r.
KK_TABLE: tuple[KKRow, ...] = (
    # head: θ1h yaw, θ2h pitch; the camera frame is the head's last frame
    KKRow("head", "neck", "torso", _H[0], 0, None, 0, None, 0, Len("l1")),
    KKRow("head", "head", "neck", _H[1], 0, None, _D90, None, _D90, None),
    KKRow("head", "camera", "head", None, 0, None, 0, None, 0, None),
    # each arm: θ1 shoulder pitch, θ2 shoulder roll, θ3 elbow, hand end point
    KKRow("arm", "{p}_shoulder", "torso", _A[0], 0, Len("l3"), -_D90, None, _D90,
          Len("l2", sided=True)),
    KKRow("arm", "{p}_upper_arm", "{p}_shoulder", _A[1], 0, None, _D90, None, 0, None),
    KKRow("arm", "{p}_forearm", "{p}_upper_arm", _A[2], 0, None, 0, Len("l4"), 0, None),
    KKRow("arm", "{p}_hand", "{p}_forearm", None, 0, None, 0, Len("l5"), 0, None),
    # each leg: θ4 hip roll, θ5 hip pitch, θ6 knee, θ7 ankle pitch, θ8 ankle roll, sole
    KKRow("leg", "{p}_hip", "torso", _L[0], _D90, None, _D90, Len("l6", sided=True), -_D90,
          None),
    KKRow("leg", "{p}_thigh", "{p}_hip", _L[1], 0, None, -_D90, Len("l7"), 0, None),
    KKRow("leg", "{p}_shank", "{p}_thigh", _L[2], 0, None, 0, Len("l8"), 0, None),
    KKRow("leg", "{p}_ankle", "{p}_shank", _L[3], 0, None, 0, Len("l9"), 0, None),
    KKRow("leg", "{p}_foot", "{p}_ankle", _L[4], 0, None, _D90, Len("l10"), 0, None),
    # foot frame 10 (l11 below the ankle roll axis), turned z-up: R10 · Ry(-90°)
    KKRow("leg", "{p}_sole", "{p}_foot", None, 0, None, 0, Len("l11"), 0, None, post_ry=-_D90),
)


def rows(chain: str | None = None, side: str | None = None) -> list[ResolvedRow]:
    """Resolved rows in table order; arm and leg rows are expanded for both sides.

    ``chain`` ("head", "arm", "leg") and ``side`` ("left", "right") filter the result.
    """
    out = []
    for row in KK_TABLE:
        if chain is not None and row.chain != chain:
            continue
        sides = (None,) if row.chain == "head" else SIDES
        for sd in sides:
            if side is not None and sd is not None and sd != side:
                continue
            out.append(row.resolve(sd))
    return out


def joint_transform(row: ResolvedRow, q=0.0) -> np.ndarray:
    """^{parent}T_{frame} of one row at joint value(s) ``q`` (array: (..., 4, 4))."""
    return _joint_transform_np(row, q)


def constant_part(row: ResolvedRow) -> np.ndarray:
    """C = Rz(beta) Tz(b) Rx(alpha) Tx(d) (4x4): the row's transform is C Rz(theta) Tz(r)."""
    cb, sb, ca_, sa = np.cos(row.beta), np.sin(row.beta), np.cos(row.alpha), np.sin(row.alpha)
    return np.array([[cb, -sb * ca_, sb * sa, cb * row.d],
                     [sb, cb * ca_, -cb * sa, sb * row.d],
                     [0.0, sa, ca_, row.b],
                     [0.0, 0.0, 0.0, 1.0]])


def _joint_transform_np(row: ResolvedRow, q) -> np.ndarray:
    """The numpy path of ``joint_transform``, filled column by column (no stacking)."""
    q = np.asarray(q, dtype=float)
    theta = (q if row.joint is not None else np.zeros_like(q)) + row.theta0
    C = constant_part(row)
    ct, st = np.cos(theta)[..., None], np.sin(theta)[..., None]
    T = np.empty(q.shape + (4, 4))
    T[..., :, 0] = C[:, 0] * ct + C[:, 1] * st
    T[..., :, 1] = C[:, 1] * ct - C[:, 0] * st
    T[..., :, 2] = C[:, 2]
    T[..., :, 3] = C[:, 2] * row.r + C[:, 3]
    if row.post_ry:
        c, s = np.cos(row.post_ry), np.sin(row.post_ry)
        T = T @ np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])
    return T


def chain_rows(end_frame: str) -> list[ResolvedRow]:
    """Rows from the torso down to ``end_frame``, in order."""
    return [row for row, _ in _chain(end_frame, _lengths())]


def _lengths() -> tuple:
    """The link lengths as they are now: what the remembered chains are keyed by besides their
    frame, so that a change to ``LENGTHS`` (the IK reads it live) is never served stale."""
    return tuple(LENGTHS.items())


@lru_cache(maxsize=64)  # a few sets of lengths at the most
def _chain(end_frame: str, lengths: tuple) -> tuple[tuple[ResolvedRow, np.ndarray], ...]:
    """``chain_rows`` with each row's ``constant_part``, computed once per frame and set of
    lengths (read-only)."""
    out = []
    for row in _chain_rows(end_frame):
        C = constant_part(row)
        C.flags.writeable = False
        out.append((row, C))
    return tuple(out)


def _chain_rows(end_frame: str) -> list[ResolvedRow]:
    by_frame = {r.frame: r for r in rows()}
    if end_frame not in by_frame:
        raise KeyError(f"no K-K frame named {end_frame!r}; frames: {sorted(by_frame)}")
    out = []
    f = end_frame
    while f != "torso":
        out.append(by_frame[f])
        f = by_frame[f].parent
    return out[::-1]


def fk(end_frame: str, q: dict) -> np.ndarray:
    """^{torso}T_{end_frame} as the product of the chain's K-K transforms.

    ``q`` maps joint names to values (arrays broadcast together). Joints of the chain missing
    from ``q`` are taken as 0. The same chain on CasADi symbols: ``robonova.kinematics.fk``.
    """
    return chain_transforms(end_frame, q)[-1]


def _leading(q: dict):
    vals = [np.asarray(v, dtype=float) for v in q.values()]
    return np.broadcast_arrays(*vals)[0] * 0.0 if vals else np.zeros(())


def joint_names() -> list[str]:
    """The 18 joint names in table order (head, left arm, right arm, left leg, right leg)."""
    ordered = []
    for chain in ("head", "arm", "leg"):
        for side in (None,) if chain == "head" else SIDES:
            ordered += [r.joint for r in rows(chain, side) if r.joint]
    return ordered


#: the most samples whose chain transforms are remembered (``_remembered``)
REMEMBER_SAMPLES = 5000


def chain_transforms(end_frame: str, q: dict) -> list:
    """[^{torso}T_j for every row of the chain to ``end_frame``], in order (see ``fk``).

    In structure-of-arrays form: each transform is
    kept as a (3, 4, N) block (N samples contiguous), T_prev @ C_j is 12 weighted sums of
    rows and the joint's Rz(θ) Tz(r) mixes two columns; returned as (N, 4, 4) arrays.
    The last few results are remembered by the chain's joint values (a table's evaluation asks
    for the same legs' chains for its torques, its FK error and its singular margins)."""
    lead = _leading(q)
    if lead.size > REMEMBER_SAMPLES:
        return _chain_transforms(end_frame, q, lead)
    lengths = _lengths()
    values = tuple((row.joint, np.asarray(q.get(row.joint, 0.0), dtype=float)) for row, _ in _chain(end_frame, lengths)
                   if row.joint)
    key = tuple((j, v.shape, v.tobytes()) for j, v in values)
    return [T.copy() for T in _remembered(end_frame, lengths, lead.shape, key)]


@lru_cache(maxsize=8)
def _remembered(end_frame: str, lengths: tuple, shape: tuple, key: tuple) -> tuple:
    q = {j: np.frombuffer(b).reshape(s) for j, s, b in key}
    return tuple(_chain_transforms(end_frame, q, np.zeros(shape)))


def _chain_transforms(end_frame: str, q: dict, lead: np.ndarray) -> list:
    shape = lead.shape
    n = int(np.prod(shape)) if shape else 1
    T = None
    out = []
    bottom = np.zeros((1, 4, n))
    bottom[0, 3] = 1.0
    for row, C in _chain(end_frame, _lengths()):
        if T is None:
            A = np.repeat(C[:3, :, None], n, axis=2)
        else:
            A = np.empty((3, 4, n))
            for k in range(4):
                A[:, k] = T[:, 0] * C[0, k] + T[:, 1] * C[1, k] + T[:, 2] * C[2, k]
            A[:, 3] += T[:, 3]
        qj = q.get(row.joint, 0.0) if row.joint else 0.0
        theta = (np.asarray(qj, dtype=float) + lead).reshape(n) + row.theta0
        c, s = np.cos(theta), np.sin(theta)
        T = np.empty((3, 4, n))
        T[:, 0] = A[:, 0] * c + A[:, 1] * s
        T[:, 1] = A[:, 1] * c - A[:, 0] * s
        T[:, 2] = A[:, 2]
        T[:, 3] = A[:, 2] * row.r + A[:, 3]
        if row.post_ry:
            cy, sy = np.cos(row.post_ry), np.sin(row.post_ry)
            T = np.stack([T[:, 0] * cy - T[:, 2] * sy, T[:, 1], T[:, 0] * sy + T[:, 2] * cy, T[:, 3]], axis=1)
        full = np.concatenate([T, bottom], axis=0)  # (4, 4, n)
        out.append(np.moveaxis(full, 2, 0).reshape(shape + (4, 4)))
    return out
