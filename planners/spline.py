"""The thesis's cubic segment ISC (eq. 4.17), vectorised, with its derivatives."""

from __future__ import annotations

import numpy as np

from ..kinematics.backend import NUMPY


def isc(t, T, x0, xf, v0=0.0, vf=0.0, derivative: int = 0, ops=NUMPY):
    """Cubic from ``x0`` (speed ``v0``) at t = 0 to ``xf`` (speed ``vf``) at t = T (eq. 4.17).

    x(t) = x0 + v0 t + (3(xf - x0) - T(2 v0 + vf))/T² t² + (2(x0 - xf) + T(v0 + vf))/T³ t³

    ``t`` is clamped to [0, T]: before the segment the value is x0, after it xf (the
    thesis's piecewise definitions hold the end values). ``derivative`` 0, 1 or 2 gives the
    position, velocity or acceleration (0 outside the segment for a zero-speed cubic).
    ``ops`` evaluates the same formula on CasADi symbols (``robonova.kinematics.backend.casadi()``).
    """
    if ops is NUMPY:
        t = np.asarray(t, dtype=float)
        T = np.asarray(T, dtype=float)
    tc = ops.clip(t, 0.0, T)
    c = (3 * (xf - x0) - T * (2 * v0 + vf)) / T**2
    d = (2 * (x0 - xf) + T * (v0 + vf)) / T**3
    inside = lambda a, before, after: ops.where(t < 0, before, ops.where(t > T, after, a))  # noqa: E731
    if derivative == 0:  # the end values exactly, from the ends on
        return ops.where(t <= 0, x0 + 0 * tc, ops.where(t >= T, xf + 0 * tc, x0 + v0 * tc + c * tc**2 + d * tc**3))
    if derivative == 1:
        return inside(v0 + 2 * c * tc + 3 * d * tc**2, v0 + 0 * tc, vf + 0 * tc)
    if derivative == 2:
        return inside(2 * c + 6 * d * tc, 0 * tc, 0 * tc)
    raise ValueError("derivative must be 0, 1 or 2")


def smooth_step(t, T, x0, xf, derivative: int = 0, ops=NUMPY):
    """Segment from ``x0`` to ``xf`` over [0, T] with zero speed, acceleration and jerk at both
    ends: x0 + (xf - x0) s⁴ (35 - 84 s + 70 s² - 20 s³), s = t / T (clamped to [0, 1]).

    Where it meets a held value its acceleration and jerk are continuous, unlike ``isc``'s: the
    walk uses it for the torso's sideways shift when the shift's duration is shape freedom
    (``weight_shift_time``), so that moving that duration moves neither an acceleration step
    nor a jerk step across a collocation instant (the optimiser's ZMP and torques, functions of
    the accelerations, keep continuous derivatives in the parameters).
    """
    if ops is NUMPY:
        t = np.asarray(t, dtype=float)
        T = np.asarray(T, dtype=float)
    s = ops.clip(t, 0.0, T) / T
    dx = xf - x0
    if derivative == 0:
        return x0 + dx * s**4 * (35 - 84 * s + 70 * s**2 - 20 * s**3)
    if derivative == 1:
        return dx * 140 * s**3 * (1 - s) ** 3 / T
    if derivative == 2:
        return dx * 420 * s**2 * (1 - s) ** 2 * (1 - 2 * s) / T**2
    raise ValueError("derivative must be 0, 1 or 2")
