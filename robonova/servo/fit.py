"""Fitting the servo model to one joint's commands and read-backs (``robonova identify``).

The model is the one the planner, the simulator and the physical emulator share
(docs/torque.md, "Servo sag"; docs/identify.md)::

    J q'' = clip(kp (u(t - L) - q), -S, S) - b q' - f s(q') - g(q)

J (the joint's effective inertia about its axis, the URDF's links plus the rotor's armature)
and g(q) (the gravity torque of the hung robot's links beyond the joint) come from the robot
model, S (the stall torque) from the robot data; the fit finds kp, b, f and the dead time L
that make the simulated response closest (least squares) to the positions read back, the
commands applied at the times they were sent. ``response`` is that simulation (2 ms steps;
a command acting inside a step counts for the part of the step it acts in, so the response is
continuous in L).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import RobonovaError
from ..joints import NAMES as JOINT_NAMES
from .physics import FRICTION_VELOCITY
from .physics import joint_load as loads

DT = 0.002  # s: the fit's simulation step (the emulator integrates at 1 ms)
#: the parameters' bounds: kp N·m/rad, b N·m·s/rad, f N·m, L s
BOUNDS = ((0.5, 200.0), (0.002, 2.0), (0.0, 0.3), (0.0, 0.15))
NAMES = ("position_gain", "damping", "friction", "latency")


@dataclass(frozen=True)
class Load:
    """One joint's load: its inertia (kg·m², armature included) and its gravity torque on a grid."""

    inertia: float
    q0: float  # rad, the grid's first point
    step: float  # rad
    torque: tuple  # N·m at q0 + k step

    def gravity(self, q: float) -> float:
        x = (q - self.q0) / self.step
        k = min(max(int(math.floor(x)), 0), len(self.torque) - 2)
        w = min(max(x - k, 0.0), 1.0)
        return self.torque[k] * (1 - w) + self.torque[k + 1] * w


def joint_load(robot, joint: str, pose, armature: float, lo: float, hi: float, n: int = 121) -> Load:
    """``joint``'s ``Load`` on ``robot`` (fixed torso) with the other joints at ``pose`` (18,)."""

    j = JOINT_NAMES.index(joint)
    inertia, gravity = loads(robot, pose)
    grid = np.linspace(lo, hi, n)
    q = np.array(pose, dtype=float)
    torque = []
    for x in grid:
        q[j] = x
        torque.append(float(gravity(q)[j]))
    return Load(float(inertia[j] + armature), float(lo), float(grid[1] - grid[0]), tuple(torque))


@dataclass(frozen=True)
class Record:
    """One joint's experiment: the commands (host times, target rad) and the read-backs."""

    joint: str
    t0: float  # s: the state is at rest at q_start from here
    u0: float  # rad: the target in effect at t0
    q_start: float  # rad
    cmd_t: np.ndarray
    cmd_q: np.ndarray
    read_t: np.ndarray
    read_q: np.ndarray

    def window(self, t_from: float, t_to: float) -> Record:
        """The part from ``t_from`` to ``t_to`` (the state at t_from taken from the read-backs, at rest)."""
        before = self.cmd_t < t_from
        u0 = float(self.cmd_q[before][-1]) if before.any() else self.u0
        c = (self.cmd_t >= t_from) & (self.cmd_t < t_to)
        r = (self.read_t >= t_from) & (self.read_t < t_to)
        first = self.read_q[r][:3].mean() if r.any() else self.q_start
        return Record(self.joint, t_from, u0, float(first), self.cmd_t[c], self.cmd_q[c], self.read_t[r], self.read_q[r])


def response(rec: Record, load: Load, stall: float, kp: float, b: float, f: float, latency: float,
             dt: float = DT) -> np.ndarray:
    """The model's positions (rad) at ``rec.read_t`` for ``rec``'s commands (see the module)."""
    J = load.inertia
    g0, gstep, gt = load.q0, load.step, load.torque
    gmax = len(gt) - 2
    eff = [float(t) + latency for t in rec.cmd_t]
    cmd = [float(x) for x in rec.cmd_q]
    samples = [float(t) for t in rec.read_t]
    out = np.empty(len(samples))
    q, v, t, u = rec.q_start, 0.0, rec.t0, rec.u0
    ci = si = 0
    nc, ns = len(eff), len(samples)
    c = 1.0 + dt * b / J
    h = dt * f / J
    eps = FRICTION_VELOCITY
    while si < ns:
        t_next = t + dt
        if ci < nc and eff[ci] < t_next:  # the target over the step: each command for the part it acts in
            acc, tt = 0.0, t
            while ci < nc and eff[ci] < t_next:
                e = max(eff[ci], t)
                acc += u * (e - tt)
                tt, u = e, cmd[ci]
                ci += 1
            u_step = (acc + u * (t_next - tt)) / dt
        else:
            u_step = u
        drive = kp * (u_step - q)
        drive = stall if drive > stall else -stall if drive < -stall else drive
        x = (q - g0) / gstep
        k = int(x) if x > 0 else 0
        if k > gmax:
            k = gmax
        w = x - k
        w = 0.0 if w < 0 else 1.0 if w > 1 else w
        a = v + dt * (drive - gt[k] - w * (gt[k + 1] - gt[k])) / J
        vn = (a - h) / c if a > 0 else (a + h) / c
        if abs(vn) < eps or (vn > 0) != (a > 0):
            vn = a / (c + h / eps)
        qn = q + dt * vn
        while si < ns and samples[si] < t_next:
            w = (samples[si] - t) / dt
            out[si] = q + (w if w > 0 else 0.0) * (qn - q)
            si += 1
        q, v, t = qn, vn, t_next
    return out


@dataclass(frozen=True)
class Fit:
    """The fitted figures of one record, and how well they fit."""

    position_gain: float  # N·m/rad
    damping: float  # N·m·s/rad
    friction: float  # N·m
    latency: float  # s
    rms: float  # rad: the read-backs against the fitted model
    samples: int

    def values(self) -> dict:
        return {n: getattr(self, n) for n in NAMES}


def fit(rec: Record, load: Load, stall: float, guess: tuple[float, float, float, float]) -> Fit:
    """Least squares over (log kp, log b, f, L), from ``guess`` and a scan of L for the start."""
    from scipy.optimize import least_squares

    if len(rec.read_t) < 10:
        raise RobonovaError(f"{rec.joint}: {len(rec.read_t)} read-backs are too few to fit the servo model")
    kp0, b0, f0, _ = (min(max(g, lo), hi) for g, (lo, hi) in zip(guess, BOUNDS))

    def residual(x):
        kp, b, f, lat = math.exp(x[0]), math.exp(x[1]), x[2], x[3]
        return response(rec, load, stall, kp, b, f, lat) - rec.read_q

    def cost(x):
        r = residual(x)
        return float(r @ r)

    x0 = [math.log(kp0), math.log(b0), f0, 0.0]
    lat0 = min(np.arange(0.0, 0.1001, 0.01), key=lambda lat: cost([x0[0], x0[1], x0[2], lat]))
    lo = [math.log(BOUNDS[0][0]), math.log(BOUNDS[1][0]), BOUNDS[2][0], BOUNDS[3][0]]
    hi = [math.log(BOUNDS[0][1]), math.log(BOUNDS[1][1]), BOUNDS[2][1], BOUNDS[3][1]]
    x = np.clip([x0[0], x0[1], x0[2], lat0], lo, hi)
    best = least_squares(residual, x, bounds=(lo, hi), x_scale=[0.1, 0.1, 0.005, 0.002], diff_step=1e-4,
                         xtol=1e-4, ftol=1e-6, max_nfev=40)
    kp, b, f, lat = math.exp(best.x[0]), math.exp(best.x[1]), float(best.x[2]), float(best.x[3])
    rms = float(np.sqrt(np.mean(best.fun**2)))
    return Fit(kp, b, f, lat, rms, len(rec.read_t))
