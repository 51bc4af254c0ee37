"""A walk's motion: what the ZMP, the torques and the servo targets are computed from.

``Motion`` holds, per sample, the torso's position and its first two time derivatives, the 18
joints and theirs, the phase and the soles (SI, world frame, ``robonova.joints.NAMES`` order).
The planner makes it from its own splines, with exact derivatives
(``robonova.planners.plan.joint_motion``); a gait table read from a file has only its samples,
and ``Motion.from_samples`` (``GaitTable.motion()``) takes the rates and accelerations of the
clamped cubic spline through them (``robonova.interp``), the curve ``robonova send`` resamples a
table with. docs/torque.md, "The motion".

Its fields are keyword-only. ``yaw`` is the torso's and the soles' yaw (one: the legs have no
hip yaw; docs/gait.md, "Turning"), with its rates; it defaults to 0 (a walk that does not turn).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .errors import InvalidInput
from .interp import ClampedCubic
from .joints import COUNT

PHASES = ("double", "left", "right")
YAW_FIELDS = ("yaw", "dyaw", "ddyaw")


def _array(name: str, x, shape: tuple) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != shape or not np.all(np.isfinite(a)):
        raise InvalidInput(f"{name} must be finite numbers of shape {shape}, got shape {a.shape}")
    return a


@dataclass(frozen=True, kw_only=True, eq=False)
class Motion:
    """Samples of an upright-torso motion (N samples; checked when made: shapes, finite values,
    phases). ``dbase``/``ddbase`` and ``dq``/``ddq`` are the first and second time derivatives of
    ``base`` and ``q``; at a sample where an acceleration steps (a phase change) the
    acceleration is the mean of its two sides."""

    t: np.ndarray  # (N,) s
    base: np.ndarray  # (N, 3) m: the torso origin in the world
    dbase: np.ndarray  # (N, 3) m/s
    ddbase: np.ndarray  # (N, 3) m/s²
    q: np.ndarray  # (N, 18) rad, robonova.joints.NAMES order
    dq: np.ndarray  # (N, 18) rad/s
    ddq: np.ndarray  # (N, 18) rad/s²
    phase: np.ndarray  # (N,) "double", "left" or "right" (the foot that alone carries the robot)
    l_sole: np.ndarray  # (N, 3) m: the soles' points in the world
    r_sole: np.ndarray  # (N, 3) m
    # (N,) rad, rad/s, rad/s²: the torso's and the soles' yaw and its rates; None (the default) is
    # 0, made an array of zeros when the motion is made
    yaw: np.ndarray = None  # type: ignore[assignment]
    dyaw: np.ndarray = None  # type: ignore[assignment]
    ddyaw: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self):
        t = np.asarray(self.t, dtype=float).ravel()
        n = len(t)
        object.__setattr__(self, "t", t)
        for f in fields(self):
            if f.name in ("t", "phase"):
                continue
            if f.name in YAW_FIELDS:
                v = getattr(self, f.name)
                object.__setattr__(self, f.name, np.zeros(n) if v is None else _array(f.name, v, (n,)))
                continue
            shape = (n, COUNT) if f.name in ("q", "dq", "ddq") else (n, 3)
            object.__setattr__(self, f.name, _array(f.name, getattr(self, f.name), shape))
        phase = np.asarray(self.phase).astype(str)
        if phase.shape != (n,) or not np.all(np.isin(phase, PHASES)):
            raise InvalidInput(f"phase must be {n} values among double, left, right")
        object.__setattr__(self, "phase", phase)

    def __len__(self) -> int:
        return len(self.t)

    def __eq__(self, other) -> bool:
        """Equal samples, field by field (the generated ``==`` would compare arrays as truth
        values and raise)."""
        if not isinstance(other, Motion):
            return NotImplemented
        return all(np.array_equal(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None  # type: ignore[assignment]  # arrays: not hashable

    def sole(self, side: str) -> np.ndarray:
        return self.l_sole if side == "left" else self.r_sole

    @classmethod
    def from_samples(cls, t, base, q, phase, l_sole, r_sole, yaw=None) -> Motion:
        """The motion through a table's samples: rates and accelerations of the clamped cubic
        spline through them (at rest at both ends; ``robonova.interp.ClampedCubic``), the
        curve ``robonova send`` resamples a table with."""
        base, q = np.asarray(base, dtype=float), np.asarray(q, dtype=float)
        if base.ndim != 2 or q.ndim != 2 or base.shape[1] != 3 or len(base) != len(q):
            raise InvalidInput(f"base (N, 3) and q (N, {COUNT}) must have one row per sample, got shapes "
                               f"{base.shape} and {q.shape}")
        yaw = np.zeros(len(base)) if yaw is None else np.asarray(yaw, dtype=float).reshape(-1)
        x = np.hstack([base, q, yaw[:, None]])  # one spline for all: each column is fitted on its own
        cs = ClampedCubic(t, x)
        d1, d2 = cs(cs.t, 1), cs(cs.t, 2)
        return cls(t=t, base=base, dbase=d1[:, :3], ddbase=d2[:, :3], q=q, dq=d1[:, 3:-1], ddq=d2[:, 3:-1],
                   phase=phase, l_sole=l_sole, r_sole=r_sole, yaw=yaw, dyaw=d1[:, -1], ddyaw=d2[:, -1])


def _turn(x: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Each row's (x, y) turned by the angle of cosine ``c`` and sine ``s`` (z kept)."""
    x = np.asarray(x, dtype=float)
    out = x.copy()
    out[:, 0], out[:, 1] = c * x[:, 0] - s * x[:, 1], s * x[:, 0] + c * x[:, 1]
    return out


def turned(x, yaw) -> np.ndarray:
    """(N, 2) or (N, 3) vectors, each row's (x, y) turned counter-clockwise about the vertical by
    its ``yaw`` ((N,) rad, or one for all; z kept): the torso's frame to the world's for a
    vector measured in the torso's (``-yaw``: back)."""
    yaw = np.asarray(yaw, dtype=float)
    return _turn(x, np.cos(yaw), np.sin(yaw))


@dataclass(frozen=True, eq=False)
class YawFrame:
    """A motion seen in each sample's own yaw frame: the world turned by that sample's yaw about
    the vertical (gravity keeps its direction, so the dynamics there are the world's). ``local``
    is the motion with its positions and rates in that frame and no yaw; ``omega`` and
    ``domega`` the torso's angular velocity and acceleration (N, 3; rad/s, rad/s²), and
    ``spatial`` the torso origin's linear acceleration as a free flyer's acceleration holds it
    (the rate of its velocity in the turning frame, a - omega x v). ``to_world`` turns results back."""

    local: Motion
    omega: np.ndarray
    domega: np.ndarray
    spatial: np.ndarray
    cos: np.ndarray
    sin: np.ndarray

    def to_world(self, x: np.ndarray) -> np.ndarray:
        """(N, 2) or (N, 3) vectors (points about the world origin) from the yaw frame to the world."""
        x = np.asarray(x, dtype=float)
        return _turn(x, self.cos, self.sin)


def yaw_frame(m: Motion) -> YawFrame:
    """``m`` in each sample's yaw frame (``YawFrame``); a motion without yaw is itself there."""
    c, s = np.cos(m.yaw), np.sin(m.yaw)

    def back(x):
        return _turn(x, c, -s)

    local = Motion(t=m.t, base=back(m.base), dbase=back(m.dbase), ddbase=back(m.ddbase), q=m.q, dq=m.dq, ddq=m.ddq,
                   phase=m.phase, l_sole=back(m.l_sole), r_sole=back(m.r_sole))
    z = np.zeros(len(m.t))
    omega = np.column_stack([z, z, m.dyaw])
    domega = np.column_stack([z, z, m.ddyaw])
    spatial = local.ddbase - np.cross(omega, local.dbase)
    return YawFrame(local, omega, domega, spatial, c, s)
