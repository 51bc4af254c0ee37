"""The parametrized walk (chapter 4) as world-frame task trajectories.

The walk is a sequence of segments of one step time t_p each: the first half step from
feet side by side (eq. 4.26, 4.28), ``steps`` full steps alternating the support leg
(eq. 4.20-4.25), and the last half step back to feet side by side (eq. 4.27, 4.29). Within
a segment the thesis's equations give the torso and the swing foot relative to the
support foot; here they are placed in the world: z up, x the walking direction, origin on
the ground midway between the feet at the start. Every cubic starts and ends at rest, so
positions and velocities are continuous across every segment and phase boundary (the
support foot of one segment is where the previous segment's swing foot landed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..kinematics.backend import NUMPY
from . import footsteps as fs
from .spline import isc, smooth_step

START, FULL, END = 0, 1, 2
SIGN = {"left": 1, "right": -1}
#: s: how far each side of a sample ``acceleration`` reads an acceleration that steps there
#: (far below a sample period, far above the 1e-9 t_p a sample's segment is rounded by)
SIDE = 1e-7


@dataclass(frozen=True)
class Segment:
    kind: int  # START, FULL or END
    support: str  # "left" or "right"
    t0: float  # s
    support_xy: tuple[float, float]  # the support sole's world position, m
    step_time: float = 0.0  # s, this segment's t_p (0: the parameters')
    double_support_time: float = 0.0  # s, its t_ds
    start: tuple[float, float] = (0.0, 0.0)  # the swing sole at lift-off, relative to the support sole, m
    land: tuple[float, float] = (0.0, 0.0)  # the swing sole at touch-down, relative to the support sole, m
    yaw: float = 0.0  # rad: the soles' and the torso's yaw at the segment's start
    turn: float = 0.0  # rad: the turn the segment's scissor makes
    scissor: float = 0.0  # m: the swing sole's slide relative to the support sole before the step
    pre: float = 0.0  # s: the scissor's time, at the segment's start (step_time includes it)


@dataclass(frozen=True)
class TaskSamples:
    """World-frame task positions at times ``t`` (each (N, 3), m) and the phase per sample."""

    t: np.ndarray
    base: np.ndarray
    l_sole: np.ndarray
    r_sole: np.ndarray
    phase: np.ndarray  # "double", "left" or "right"
    support: np.ndarray  # the segment's support foot: "left" or "right"
    yaw: np.ndarray  # (N,) rad: the torso's and the soles' yaw (or its d-th derivative)


def segments(p, footsteps=None) -> list[Segment]:
    """The walk's segments with their support feet in the world: one per step of ``footsteps``
    (a ``footsteps.FootstepPlan``; default the parametrized walk's, ``footsteps.from_params``)."""

    placed = (footsteps or fs.from_params(p)).place(p)
    out = []
    for k, s in enumerate(placed):
        kind = START if k == 0 else END if k == len(placed) - 1 else FULL
        out.append(Segment(kind, s.support, s.t0, s.support_xy, s.step_time, s.double_support_time, s.start, s.land,
                           s.yaw, s.turn, s.scissor, s.pre))
    return out


def shift_time(p) -> float:
    """t_w: how long the torso takes to shift over the support foot (t_p / 2 in the thesis)."""
    tw = getattr(p, "weight_shift_time", None)
    return p.step_time / 2 if tw is None else tw


def _x_body(tau, kind, p, d=0, ops=NUMPY):
    Lp, tp = p.step_length, p.step_time
    x0 = ops.where(kind == START, 0.0 * Lp, -Lp / 2)  # eq. 4.22, 4.26, 4.27
    xf = ops.where(kind == END, 0.0 * Lp, Lp / 2)
    return isc(tau, tp, x0, xf, derivative=d, ops=ops)


def _x_swing(tau, kind, p, d=0, ops=NUMPY):
    Lp, tp, tds = p.step_length, p.step_time, p.double_support_time
    x0 = ops.where(kind == START, 0.0 * Lp, -Lp)  # eq. 4.20, 4.28, 4.29
    xf = ops.where(kind == END, 0.0 * Lp, Lp)
    return isc(tau - tds / 2, tp - tds, x0, xf, derivative=d, ops=ops)


def _up_down(tau, p, low, high, d=0, ops=NUMPY, end=None):
    """low -> high over the first half of single support, back (to ``end``, default low) over the second."""
    tp, tds = p.step_time, p.double_support_time
    half = (tp - tds) / 2
    up = isc(tau - tds / 2, half, low, high, derivative=d, ops=ops)
    down = isc(tau - tp / 2, half, high, low if end is None else end, derivative=d, ops=ops)
    return ops.where(tau <= tp / 2, up, down)


def _rise_hold_fall(tau, p, low, high, rise, d=0, ops=NUMPY, smooth=False, end=None):
    """low -> high over [0, rise], held, high -> low (``end``, default low) over [t_p - rise, t_p]
    (eq. 4.23, 4.24 with rise = t_p / 2); ``smooth``: ``spline.smooth_step`` segments (continuous
    acceleration and jerk) instead of the thesis's cubics."""
    tp = p.step_time
    seg = smooth_step if smooth else isc
    up = seg(tau, rise, low, high, derivative=d, ops=ops)
    down = seg(tau - (tp - rise), rise, high, low if end is None else end, derivative=d, ops=ops)
    return ops.where(tau <= tp / 2, up, down)


def relative(tau, kind, sig, p, d: int = 0, ops=NUMPY):
    """Torso and swing sole relative to the support sole (m), or their d-th derivatives.

    ``tau`` time into the segment, ``kind`` START/FULL/END and ``sig`` +1 for a left
    support (the thesis's sig), all arrays of one shape (or, with ``ops=CASADI``, scalars
    and symbols; ``p`` may then hold symbols). Returns (body (N, 3), swing (N, 3)).
    The torso's sideways shift takes ``weight_shift_time`` (t_w), as smooth steps (continuous
    acceleration and jerk); unset, the thesis's cubics over t_p / 2.
    """
    lc = p.hip_half_width
    body = ops.stack([
        _x_body(tau, kind, p, d, ops),
        _rise_hold_fall(tau, p, -lc * sig, p.body_overshoot * sig, shift_time(p), d, ops,
                        smooth=getattr(p, "weight_shift_time", None) is not None),  # eq. 4.24
        _rise_hold_fall(tau, p, p.body_height, p.body_height + p.hip_rise, p.step_time / 2, d, ops),  # eq. 4.23
    ])
    swing = ops.stack([
        _x_swing(tau, kind, p, d, ops),
        _up_down(tau, p, -2 * lc * sig, -p.foot_separation * sig, d, ops),  # eq. 4.25
        _up_down(tau, p, 0.0 * lc, p.foot_height, d, ops),  # eq. 4.21
    ])
    return body, swing


class _Timed:
    """The gait parameters with one step's own step and double-support times."""

    def __init__(self, p, step_time: float, double_support_time: float):
        self._p, self.step_time, self.double_support_time = p, step_time, double_support_time

    def __getattr__(self, name):
        return getattr(self._p, name)


#: s: a scissor time below this is no scissor (a CasADi step's ``pre`` is a number of the graph,
#: 0 for a step that does not turn: its share is then 1, done, and its rates 0)
PRE_MIN = 1e-9


def scissor_share(tau, pre, d: int = 0, ops=NUMPY):
    """How much of a step's scissor is done at ``tau`` (0 to 1, or its d-th derivative): a smooth
    step over the ``pre`` s before the step proper (1 from then on; 0 without a scissor).
    ``ops=CASADI``: ``tau`` and ``pre`` may be symbols; without a scissor (``pre`` = 0) the share
    is then 1 (done) from ``tau`` = ``PRE_MIN`` on, and its rates 0 (docs/optimizer.md, "Walks in
    every direction")."""
    if ops is not NUMPY:
        return smooth_step(tau, ops.clip(pre, PRE_MIN, float("inf")), 0.0, 1.0, derivative=d, ops=ops)
    tau = np.asarray(tau, dtype=float)
    if not pre > 0:
        return 0.0 * tau
    return smooth_step(tau, pre, 0.0, 1.0, derivative=d)


def relative_step(tau, sig, p, start, land, d: int = 0, ops=NUMPY, cut: float = 0.0, pre: float = 0.0):
    """``relative`` for one step of any direction: the swing sole from ``start`` to ``land``
    (relative to the support sole, (x, y) m), the torso from midway between the support sole
    and ``start`` to midway between it and ``land`` (docs/gait.md, "Footsteps: walking in every direction"); ``p`` gives
    the step's timing. With start = (-L_p, -2 l_c sig) and land = (L_p, -2 l_c sig) it is the
    thesis's full step (and the half steps with 0 for the start's or the landing's x).
    ``ops=CASADI``: ``tau``, ``sig``, ``start``, ``land`` and ``p``'s fields may be symbols
    (the optimiser's model, docs/optimizer.md); the result is then two column vectors.
    ``cut``: the scissor (m) the swing sole slides forward relative to the support sole over the
    first ``pre`` s (``footsteps.scissor``), the torso midway between them, before the step
    proper starts (from start + cut, over ``p``'s step time). With ``ops=CASADI`` ``cut`` and
    ``pre`` may be symbols too (0 for a step that does not turn; the optimiser's turning steps,
    docs/optimizer.md, "Walks in every direction")."""
    if ops is NUMPY:
        tau = np.asarray(tau, dtype=float)
    stack = (lambda rows: np.stack(rows)) if ops is NUMPY else ops.stack  # noqa: E731
    lift = back = 0.0
    if ops is not NUMPY or cut or pre:
        done = 1.0 if d == 0 and (ops is not NUMPY or pre > 0) else 0.0  # the share once the scissor is over
        u = scissor_share(tau, pre, d, ops) - done
        lift, back = cut * u, cut / 2 * u  # the swing sole's and the torso's x offsets, 0 once the scissor is done
        start = (start[0] + cut, start[1])
        tau = tau - pre
    tp, tds = p.step_time, p.double_support_time
    body = stack([
        isc(tau, tp, start[0] / 2, land[0] / 2, derivative=d, ops=ops) + back,
        _rise_hold_fall(tau, p, start[1] / 2, p.body_overshoot * sig, shift_time(p), d, ops,
                        smooth=getattr(p, "weight_shift_time", None) is not None, end=land[1] / 2),
        _rise_hold_fall(tau, p, p.body_height, p.body_height + p.hip_rise, tp / 2, d, ops),
    ])
    swing = stack([
        isc(tau - tds / 2, tp - tds, start[0], land[0], derivative=d, ops=ops) + lift,
        # the thesis's inward swing to d_p at mid-swing, on top of the sideways travel over single support
        isc(tau - tds / 2, tp - tds, start[1], land[1], derivative=d, ops=ops)
        + _up_down(tau, p, 0.0, (2 * p.hip_half_width - p.foot_separation) * sig, d, ops),
        _up_down(tau, p, 0.0, p.foot_height, d, ops),
    ])
    return body, swing


def duration(p, footsteps=None) -> float:
    """The walk's duration (s): the sum of its steps' times."""
    segs = segments(p, footsteps)
    return segs[-1].t0 + segs[-1].step_time


def sample_times(p, footsteps=None) -> np.ndarray:
    n = int(round(duration(p, footsteps) / p.sample_period))
    return np.arange(n + 1) * p.sample_period


def _turned(v, psi, d: int):
    """The d-th time derivative of R(psi) v (planar rotation of the (N, 3) vector ``v`` about z),
    from ``v``'s and ``psi``'s derivatives 0..d (lists of arrays)."""
    c, s_ = np.cos(psi[0]), np.sin(psi[0])

    def R(x):  # R(psi) x
        return np.stack([c * x[:, 0] - s_ * x[:, 1], s_ * x[:, 0] + c * x[:, 1], x[:, 2]], axis=1)

    def J(x):  # dR/dpsi x, without z
        return np.stack([-s_ * x[:, 0] - c * x[:, 1], c * x[:, 0] - s_ * x[:, 1], 0 * x[:, 2]], axis=1)

    if d == 0:
        return R(v[0])
    w1 = psi[1][:, None]
    if d == 1:
        return R(v[1]) + w1 * J(v[0])
    flat = np.column_stack([v[0][:, :2], 0 * v[0][:, 2]])
    return R(v[2]) + 2 * w1 * J(v[1]) + psi[2][:, None] * J(v[0]) - w1 ** 2 * R(flat)


def evaluate(p, t=None, d: int = 0, footsteps=None, world: bool = True) -> TaskSamples:
    """Task positions (d = 0) or their d-th time derivatives at times ``t`` (default: samples)
    of the walk of ``footsteps`` (default: the parametrized walk of ``p``), with the torso's and
    the soles' yaw (all one: the legs have no hip yaw). A turning step's scissor turns the feet
    about their midpoint, the support sole sliding (docs/gait.md, "Turning"). ``world=False``:
    the positions unturned (each sole minus the torso is then the sole in the torso's frame, the
    IK's input), the yaw as it is."""
    segs = segments(p, footsteps)
    t = sample_times(p, footsteps) if t is None else np.asarray(t, dtype=float)
    t0 = np.array([s.t0 for s in segs])
    k = np.clip(np.searchsorted(t0, t + 1e-9, side="right") - 1, 0, len(segs) - 1)
    # rounded so that a sample on a phase boundary is exactly on it (a resting foot at z = 0)
    tau = np.round(t - t0[k], 12)
    support = np.array([s.support for s in segs])[k]
    n = len(t)
    # world = mid + R(psi) (sup + rel): mid the feet's midpoint at the step's start (it stays while
    # they turn), sup the support sole from it in the support sole's frame, rel what relative_step gives
    mid = np.zeros((n, 3))
    sup = [np.zeros((n, 3)) for _ in range(d + 1)]
    body = [np.zeros((n, 3)) for _ in range(d + 1)]
    swing = [np.zeros((n, 3)) for _ in range(d + 1)]
    psi = [np.zeros(n) for _ in range(d + 1)]
    single = np.zeros(n, dtype=bool)
    for j in np.unique(k):
        s, m = segs[j], k == j
        timed = _Timed(p, s.step_time - s.pre, s.double_support_time)
        start = np.array(s.start)
        c, sn = np.cos(s.yaw), np.sin(s.yaw)
        mid[m, :2] = np.array(s.support_xy) + np.array([c * start[0] - sn * start[1], sn * start[0] + c * start[1]]) / 2
        for e in range(d + 1):
            b, w = relative_step(tau[m], float(SIGN[s.support]), timed, s.start, s.land, e, cut=s.scissor, pre=s.pre)
            body[e][m], swing[e][m] = b.T, w.T
            u = scissor_share(tau[m], s.pre, e)
            sup[e][m, 0] = (-start[0] / 2 if e == 0 else 0.0) - s.scissor / 2 * u
            sup[e][m, 1] = -start[1] / 2 if e == 0 else 0.0
            psi[e][m] = (s.yaw if e == 0 else 0.0) + s.turn * u
        tds2, tn = s.double_support_time / 2, tau[m] - s.pre
        single[m] = (tn > tds2 + 1e-12) & (tn < s.step_time - s.pre - tds2 - 1e-12)
    turn = psi if world else [np.zeros(n) for _ in psi]
    S = _turned(sup, turn, d) + (mid if d == 0 else 0.0)
    base = _turned([sup[e] + body[e] for e in range(d + 1)], turn, d) + (mid if d == 0 else 0.0)
    swing_w = _turned([sup[e] + swing[e] for e in range(d + 1)], turn, d) + (mid if d == 0 else 0.0)
    left_support = (support == "left")[:, None]
    l_sole = np.where(left_support, S, swing_w)
    r_sole = np.where(left_support, swing_w, S)
    phase = np.where(single, support, "double")
    return TaskSamples(t, base, l_sole, r_sole, phase, support, psi[d])


def acceleration(p, t, footsteps=None, world: bool = True) -> TaskSamples:
    """Task accelerations at times ``t``: the splines' second derivatives, and where one steps
    (a phase change, a segment's ends; before the walk and after it the robot is at rest) the
    mean of its two sides, what central differences of the positions give there. ``phase``
    and ``support`` are those just after each time."""
    t = np.asarray(t, dtype=float)
    n = len(t)
    both = evaluate(p, np.concatenate([t - SIDE, t + SIDE]), d=2, footsteps=footsteps, world=world)
    base, l_sole, r_sole, yaw = ((x[:n] + x[n:]) / 2 for x in (both.base, both.l_sole, both.r_sole, both.yaw))
    return TaskSamples(t, base, l_sole, r_sole, both.phase[n:], both.support[n:], yaw)
