"""Physical servos for the emulator: each drives its link's load, the robot hung by the torso.

The servo model is the simulator's and the planner's (docs/torque.md, "Servo sag"): a
position servo of gain kp whose drive saturates at the stall torque S, back-EMF damping b and
Coulomb friction f, acting on a command ``latency`` s after it arrived::

    J q'' = clip(kp (u(t - latency) - q), -S, S) - b q' - f s(q') - g(q)

per joint, in joint space (rad), where u is the commanded target (the calibration turns pulses
into joint values), J the joint's **effective inertia about its axis in the reference pose**
(the diagonal of Pinocchio's joint-space mass matrix of the fixed-torso robot at the pose the
emulator starts in, plus the rotor's armature), g(q) the gravity torque of the links beyond
the joint with the torso held upright (Pinocchio's generalized gravity at the current pose, so
a moving arm changes its shoulder's load), and s the friction sign ramping linearly within
±0.01 rad/s as in docs/torque.md. The servos do not push on each other except through g
(the off-diagonal inertia is left out). Integration: semi-implicit Euler at ``timestep``
(1 ms), the damping and friction implicit; the emulator's thread keeps it up to date between
frames too.

Read-backs are the simulated position as a pulse, plus Gaussian noise of ``noise`` µs, rounded
to a multiple of ``quantum`` µs (the potentiometer's resolution), then to a whole µs.
docs/identify.md lists what ``robonova identify`` recovers from this emulator.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from .. import optional
from ..errors import InvalidInput
from ..joints import NAMES as JOINT_NAMES
from ..robot import robot_data

FRICTION_VELOCITY = 0.01  # rad/s: the friction sign ramps within ± this (docs/torque.md)
MAX_CATCH_UP = 2.0  # s: an emulator idle longer than this jumps ahead (its servos have settled)


@dataclass(frozen=True)
class ServoPhysics:
    """The emulated servos' hidden figures. None: the robot data's figure."""

    gain: float  # N·m/rad
    latency: float = 0.0  # s
    damping: float | None = None  # N·m·s/rad (stall / no-load speed)
    friction: float | None = None  # N·m
    stall: float | None = None  # N·m
    noise: float = 0.0  # µs, standard deviation of a read-back's noise
    quantum: float = 1.0  # µs, the read-back's resolution
    timestep: float = 0.001  # s
    seed: int = 0

    def __post_init__(self):
        for name, lo, hi in (("gain", 0.1, 1000.0), ("latency", 0.0, 1.0), ("noise", 0.0, 100.0),
                             ("quantum", 1.0, 100.0), ("timestep", 1e-5, 0.002)):
            v = getattr(self, name)
            if not lo <= v <= hi:
                raise InvalidInput(f"servo {name} = {v} must be in [{lo:g}, {hi:g}]")
        for name in ("damping", "friction", "stall"):
            v = getattr(self, name)
            if v is not None and not v >= 0:
                raise InvalidInput(f"servo {name} = {v} must be >= 0")


def joint_load(robot, q_ref):
    """(inertia (18,) kg·m² about each joint's axis at ``q_ref``, gravity(q) -> (18,) N·m) of the
    fixed-torso ``robot`` (``robonova.load()``, torso upright), contract order, armature left out."""
    pin = optional.load("pinocchio")

    if robot.free_flyer:
        raise InvalidInput("the hung robot is the fixed-torso model: robonova.load(free_flyer=False)")
    model, data = robot.model, robot.model.createData()
    M = pin.crba(model, data, robot.q(np.asarray(q_ref, dtype=float)))
    qidx, vidx = robot._qidx, robot._vidx
    inertia = np.asarray(M)[vidx, vidx].copy()
    q_pin = robot.q(np.asarray(q_ref, dtype=float))

    def gravity(q):
        q_pin[qidx] = q
        return pin.computeGeneralizedGravity(model, data, q_pin)[vidx]

    return inertia, gravity


def implicit_velocity(a, c, h, eps=FRICTION_VELOCITY):
    """v solving v c + h clip(v / eps, -1, 1) = a (c > 0, h >= 0): the damped, rubbed step."""
    # sliding where |a| >= h + eps c: v = (a - h sign a) / c; else stuck on the ramp: v = a / (c + h / eps)
    return (a - h * np.clip(a / (h + eps * c), -1.0, 1.0)) / c


class PhysicalServos:
    """The servos of a calibration, moving as physical ones (see the module)."""

    def __init__(self, figures: ServoPhysics, calib, robot, pulses: dict | None = None, data=None):
        data = robot_data.load(data if data is not None else robot.robot_data)
        servo = data.servo
        self.figures = figures
        self.calib, self.servo = calib, servo
        self.joints = list(JOINT_NAMES)
        self.col = {calib[j].id: k for k, j in enumerate(self.joints)}
        start = np.array([int((pulses or {}).get(calib[j].id, servo.pulse_center_us)) for j in self.joints])
        self.u = calib.from_pulses(self.joints, start, servo)  # the targets in effect
        inertia, self.gravity = joint_load(robot, self.u)
        self.inertia = inertia + servo.armature
        self.kp = float(figures.gain)
        self.stall = servo.stall_torque() if figures.stall is None else float(figures.stall)
        self.damping = servo.back_emf_damping() if figures.damping is None else float(figures.damping)
        self.friction = servo.friction_loss if figures.friction is None else float(figures.friction)
        self.q = self.u.copy()
        for _ in range(50):  # start at rest: each joint sagged under its load (q = u - g(q) / kp)
            self.q = self.u - np.clip(self.gravity(self.q), -self.stall, self.stall) / self.kp
        self.v = np.zeros(len(self.joints))
        self.pending: list[tuple[float, int, float]] = []  # (when it acts, column, target)
        self.t: float | None = None
        self.rng = np.random.default_rng(figures.seed)
        self.lock = threading.Lock()

    def _advance(self, now: float) -> None:
        if self.t is None or now - self.t > MAX_CATCH_UP:
            self.t = now - min(MAX_CATCH_UP, 0.0 if self.t is None else now - self.t)
        dt = self.figures.timestep
        kp, stall, gravity, pending, u = self.kp, self.stall, self.gravity, self.pending, self.u
        step = dt / self.inertia
        c, h = 1 + step * self.damping, step * self.friction
        q, v, t = self.q, self.v, self.t
        while t + dt <= now:
            t_next = t + dt
            while pending and pending[0][0] < t_next:
                _, k, target = pending.pop(0)
                u[k] = target
            a = v + step * (np.clip(kp * (u - q), -stall, stall) - gravity(q))
            v = implicit_velocity(a, c, h)
            q = q + dt * v
            t = t_next
        self.q, self.v, self.t = q, v, t

    def advance(self, now: float) -> None:
        """Bring the motion up to ``now`` (the emulator calls it between frames too)."""
        with self.lock:
            self._advance(now)

    def command(self, servo_id: int, pulse: int, now: float) -> None:
        """A move: the target acts ``latency`` s after ``now``."""
        k = self.col.get(servo_id)
        if k is None:
            return
        with self.lock:
            self._advance(now)
            target = float(self.calib.from_pulses([self.joints[k]], [pulse], self.servo)[0])
            self.pending.append((now + self.figures.latency, k, target))
            self.pending.sort(key=lambda p: p[0])

    def position(self, servo_id: int, now: float) -> float:
        """The joint's true position (rad) at ``now``."""
        with self.lock:
            self._advance(now)
            return float(self.q[self.col[servo_id]])

    def read(self, servo_id: int, now: float) -> int:
        """The pulse a read-back answers (noise, then the resolution, then whole µs)."""
        k = self.col[servo_id]
        q = self.position(servo_id, now)
        m = self.calib[self.joints[k]]
        s = self.servo
        pulse = s.pulse_center_us + s.us_per_deg * (m.direction * np.degrees(q) + m.offset_deg())
        if self.figures.noise:
            pulse += self.rng.normal(0.0, self.figures.noise)
        pulse = self.figures.quantum * round(pulse / self.figures.quantum)
        return int(np.clip(round(pulse), 0, 0xFFFF))
