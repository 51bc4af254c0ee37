"""``robonova identify``: measure the servo model on the robot, one joint at a time.

With the robot hung by its torso (docs/identify.md), each joint in turn is ramped (as ``send``
ramps) to a centre inside its limits, then moved through ``repeats`` blocks of the same
signal, all of it a stream of frames of one move and one read-back of that joint (two
read-backs in a frame without a move):

- small steps, ±``step`` (2°) and half that, each held ``hold`` s (0.3): the dead time, and
  the gain and damping from the transient and the sag under the link's weight;
- ramps at ``ramp_share`` (0.8) of the servo's no-load speed over ±``ramp`` (8°), held at each
  end: the lag behind a moving target, b q' + f, gives the back-EMF damping and the friction;
- a chirp, ``chirp_amplitude`` (1.5°) from 0.5 to ``chirp_top`` Hz (6) over ``chirp_time`` s.

The frame rate is ``SHARE`` (50 %) of what the bus carries for one move and one read: 62.3
frames/s at 19200 baud, a read-back every 16 ms, every 8 ms in a frame without a move. (Every
command waits for its echo, so a frame of two takes 8 ms of wire; at ``send``'s 85 % a busy
host falls behind its schedule.) Every frame is checked as ``send``'s gate checks a walk:
inside the joint limits (URDF's, less ``margin``), no step faster than the servo between two
frames; every servo is read back first (presence, before anything moves); Ctrl-C, SIGTERM and
SIGHUP stop it at a frame boundary (then the joint is held where it was told last).
Afterwards ``fit.fit`` fits (kp, b, f, L) to each block, and the per-joint figure is the
median over the blocks, its spread their range.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import RobonovaError, UnsafeTable
from ..joints import NAMES as JOINT_NAMES
from . import fit as _fit
from . import sender


@dataclass(frozen=True)
class Signal:
    """The moves of one joint's block, relative to its centre (rad, s)."""

    step: float = math.radians(2.0)
    hold: float = 0.3
    ramp: float = math.radians(8.0)
    ramp_share: float = 0.8
    chirp_amplitude: float = math.radians(1.5)
    chirp_time: float = 1.5
    chirp_top: float = 6.0
    repeats: int = 3
    margin: float = math.radians(3.0)  # kept from the joint limits

    def __post_init__(self):
        if not (1 <= self.repeats <= 20 and 0.1 <= self.hold <= 5 and 0 < self.step <= math.radians(5)
                and 0 <= self.ramp <= math.radians(45) and 0 < self.ramp_share <= 0.9 and 0 <= self.chirp_time <= 20):
            raise RobonovaError(f"identify's signal is out of its safe bounds: {self}")

    def block(self, rate: float, speed: float) -> np.ndarray:
        """(K,) offsets from the centre, one per frame at ``rate`` frames/s, ``speed`` the servo's
        no-load speed (rad/s)."""
        dt = 1.0 / rate
        hold = int(round(self.hold * rate))
        parts = [np.zeros(hold)]
        for level in (self.step, 0.0, -self.step, 0.0, self.step / 2, 0.0):
            parts.append(np.full(hold, level))
        if self.ramp > 0:
            v = self.ramp_share * speed
            for a, b in ((0.0, self.ramp), (self.ramp, -self.ramp), (-self.ramp, 0.0)):
                n = max(1, int(math.ceil(abs(b - a) / (v * dt))))
                parts.append(a + (b - a) * np.arange(1, n + 1) / n)
                parts.append(np.full(hold, b))
        if self.chirp_time > 0:
            t = np.arange(int(round(self.chirp_time * rate))) * dt
            f0, f1, T = 0.5, self.chirp_top, self.chirp_time
            phase = 2 * math.pi * (f0 * t + (f1 - f0) * t**2 / (2 * T))
            parts.append(self.chirp_amplitude * np.sin(phase) * np.minimum(1.0, (T - t) / 0.2))
            parts.append(np.zeros(hold))
        return np.concatenate(parts)

    @property
    def reach(self) -> float:
        return max(self.step, self.ramp, self.chirp_amplitude)


#: the share of the line identify's frames fill (one move and one read-back each)
SHARE = 0.5


def frame_rate(robot) -> float:
    """Frames a second of one move and one read: ``SHARE`` of the robot data's line, at most
    its ``send_share``."""
    return min(SHARE, robot.bus.send_share) * robot.bus.commands_per_s / 2


def centre_of(joint: str, q_now: float, robot, signal: Signal) -> float:
    """Where ``joint``'s blocks are centred: where it is, moved inside its limits by the
    signal's reach and the margin; refused when the joint's range is too narrow."""
    j = JOINT_NAMES.index(joint)
    lo, hi = float(robot.lower[j]) + signal.margin + signal.reach, float(robot.upper[j]) - signal.margin - signal.reach
    if lo > hi:
        raise UnsafeTable("limits", f"{joint}'s range {robot.lower[j]:+.3f} .. {robot.upper[j]:+.3f} rad is too narrow "
                          f"for identify's moves (±{signal.reach:.3f} rad and a {signal.margin:.3f} rad margin)",
                          joint, 0.0, float(q_now), float(lo))
    return float(min(max(q_now, lo), hi))


def check_moves(joint: str, q: np.ndarray, rate: float, robot, margin: float) -> None:
    """``send``'s rules for identify's frames: inside the limits by ``margin``, no step faster
    than the servo between two frames (``UnsafeTable`` otherwise, naming the joint)."""
    j = JOINT_NAMES.index(joint)
    lo, hi = float(robot.lower[j]) + margin * 0.999, float(robot.upper[j]) - margin * 0.999
    bad = np.flatnonzero((q < lo) | (q > hi))
    if len(bad):
        k = int(bad[0])
        raise UnsafeTable("limits", f"identify would move {joint} to {q[k]:+.3f} rad, outside {lo:+.3f} .. {hi:+.3f}",
                          joint, k / rate, float(q[k]), lo if q[k] < lo else hi)
    limit = float(robot.velocity_limit[j])
    speed = np.abs(np.diff(q)) * rate
    if len(speed) and speed.max() > limit:
        k = int(np.argmax(speed))
        raise UnsafeTable("speed", f"identify would step {joint} at {speed[k]:.2f} rad/s, faster than the servo's "
                          f"{limit:.2f} rad/s", joint, k / rate, float(speed[k]), limit)


@dataclass
class Run:
    """What the bus gave for one joint: its record, and how the run ended."""

    record: _fit.Record | None = None
    blocks: list = field(default_factory=list)  # (t_from, t_to) host times of each block
    interrupted: bool = False
    signal: int | None = None
    late_stop: float | None = None
    frames: int = 0


def run_joint(bus, joint: str, calib, robot, signal: Signal, start_pulses: dict, speed_byte: int = 0,
              stop=None, clock=time.monotonic, sleep=time.sleep, max_late: float = sender.MAX_LATE) -> Run:
    """Move ``joint`` through its blocks and read it back, frame by frame (see the module)."""
    servo = robot.servo
    m = calib[joint]
    sid = m.id
    rate = frame_rate(robot)
    q_now = float(calib.from_pulses([joint], [start_pulses[sid]], servo)[0])
    c = centre_of(joint, q_now, robot, signal)
    block = signal.block(rate, float(robot.velocity_limit[JOINT_NAMES.index(joint)]))
    q = np.concatenate([c + block for _ in range(signal.repeats)])
    check_moves(joint, q, rate, robot, signal.margin)
    pulses = calib.to_pulses([joint], q[:, None], servo)[:, 0]
    run = Run()
    stop = stop or threading.Event()
    # the ramp to the centre, as send ramps to a walk's first row
    ramp_rate = robot.bus.send_share * sender.max_frame_rate(1, robot.bus.commands_per_s)
    times, ramp = sender.ramp_frames([start_pulses[sid]], [joint], [c], calib, ramp_rate)
    if sender.run_ramp(bus, [sid], [start_pulses[sid]], times, ramp, stop, clock, sleep) is None:
        run.interrupted = True
        return run
    last = int(ramp[-1][0]) if len(ramp) else int(start_pulses[sid])
    cmd_t, cmd_q, read_t, read_q = [], [], [], []
    n_block = len(block)
    t0 = clock() + 0.005
    for k in range(len(q)):
        if stop.is_set():
            run.interrupted = True
            break
        late = max(0.0, sender._wait(t0 + k / rate, clock, sleep))
        if late > max_late:
            run.late_stop, run.interrupted = late, True
            break
        if k % n_block == 0:
            run.blocks.append(clock())
        moved = int(pulses[k]) != last
        if moved:
            bus.move(sid, int(pulses[k]))
            cmd_t.append(clock())  # its echo is back: the line has carried it, the servo can act on it
            cmd_q.append(float(calib.from_pulses([joint], [int(pulses[k])], servo)[0]))
            last = int(pulses[k])
        for r in range(1 if moved else 2):  # a frame without a move reads twice: at its start and half-way
            if r:
                sender._wait(t0 + (k + 0.5) / rate, clock, sleep)
            a = clock()
            p = bus.read_position(sid, speed_byte)
            read_t.append((a + clock()) / 2)  # the servo answers while its read's bytes pass
            read_q.append(float(calib.from_pulses([joint], [p], servo)[0]))
        run.frames += 1
    u0 = float(calib.from_pulses([joint], [int(ramp[-1][0]) if len(ramp) else int(start_pulses[sid])], servo)[0])
    run.blocks = [(a, b) for a, b in zip(run.blocks, run.blocks[1:] + [clock()])]
    if not run.interrupted:  # back to where it was, as gently as it came
        times, back = sender.ramp_frames([last], [joint], [q_now], calib, ramp_rate)
        if sender.run_ramp(bus, [sid], [last], times, back, stop, clock, sleep) is None:
            run.interrupted = True
    run.record = _fit.Record(joint, t0, u0, read_q[0] if read_q else q_now, np.array(cmd_t), np.array(cmd_q),
                             np.array(read_t), np.array(read_q))
    return run


@dataclass(frozen=True)
class JointFigures:
    """One joint's identified figures: the median over its blocks, the blocks' fits, the spread."""

    joint: str
    figures: dict  # NAMES -> median
    fits: tuple  # one _fit.Fit per block
    no_load_speed: float  # rad/s: stall / damping

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean([f.rms**2 for f in self.fits])))

    def spread(self, name: str) -> float:
        """The range of ``name`` over the blocks (its unit), 0 with one block."""
        v = [getattr(f, name) for f in self.fits]
        return float(max(v) - min(v))


def fit_joint(run: Run, robot, pose, stall: float | None = None) -> JointFigures:
    """Fit the servo model to each block of ``run`` (see ``fit``)."""
    rec = run.record
    if rec is None or not run.blocks:
        raise RobonovaError("identify: nothing was read back to fit")
    servo = robot.servo
    stall = servo.stall_torque() if stall is None else stall
    j = JOINT_NAMES.index(rec.joint)
    load = _fit.joint_load(robot, rec.joint, pose, servo.armature, float(robot.lower[j]), float(robot.upper[j]))
    guess = (servo.position_gain, servo.back_emf_damping(), servo.friction_loss, servo.latency)
    fits = tuple(_fit.fit(rec.window(a, b), load, stall, guess) for a, b in run.blocks)
    figures = {n: float(np.median([getattr(f, n) for f in fits])) for n in _fit.NAMES}
    return JointFigures(rec.joint, figures, fits, stall / figures["damping"])


def per_type(joints: list[JointFigures]) -> dict:
    """The per-type figures: the median of the joints' (their spread: the range over the joints)."""
    return {n: float(np.median([j.figures[n] for j in joints])) for n in _fit.NAMES}


def robot_data_text(joints: list[JointFigures], servo, header: list[str]) -> str:
    """A robot-data file (robot.toml's keys) of the identified figures: ``[servo]`` the per-type
    figure, ``[identified.<joint>]`` each joint's (read by no command; for the record)."""
    t = per_type(joints)
    stall = servo.stall_torque()
    w0 = stall / t["damping"]
    scale = w0 / servo.no_load_speed()
    ends = [round(e * scale, 2) for e in servo.no_load_speed_deg_s]
    lo, hi = servo.position_gain_range
    gain = round(t["position_gain"], 3)
    lines = [f"# {h}" for h in header]
    lines += ["", "[servo]",
              f"position_gain = {gain}  # N·m/rad: the median over the joints",
              ]
    if not lo <= gain <= hi:
        lines.append(f"position_gain_range = [{min(lo, gain)}, {max(hi, gain)}]  # widened to hold the gain measured")
    lines += [f"no_load_speed_deg_s = [{ends[0]}, {ends[1]}]  # back-EMF damping {t['damping']:.4f} N·m·s/rad "
              f"= stall {stall:.3f} N·m / {w0:.2f} rad/s",
              f"friction_loss = {t['friction']:.4f}  # N·m",
              f"latency = {t['latency']:.4f}  # s: command to motion", ""]
    for j in joints:
        f = j.figures
        lines += [f"[identified.{j.joint}]",
                  f"position_gain = {f['position_gain']:.3f}",
                  f"back_emf_damping = {f['damping']:.5f}",
                  f"no_load_speed_deg_s = {math.degrees(j.no_load_speed):.2f}",
                  f"friction_loss = {f['friction']:.4f}",
                  f"latency = {f['latency']:.4f}",
                  f"rms_deg = {math.degrees(j.rms):.4f}",
                  f"repeats = {len(j.fits)}",
                  f"spread_position_gain = {j.spread('position_gain'):.3f}",
                  f"spread_back_emf_damping = {j.spread('damping'):.5f}",
                  f"spread_friction_loss = {j.spread('friction'):.4f}",
                  f"spread_latency = {j.spread('latency'):.4f}", ""]
    return "\n".join(lines)


def summary_line(j: JointFigures) -> str:
    f = j.figures
    return (f"{j.joint:<17} gain {f['position_gain']:6.2f} N·m/rad (±{j.spread('position_gain') / 2:.2f}), damping "
            f"{f['damping']:.4f} N·m·s/rad (no-load {math.degrees(j.no_load_speed):5.1f} °/s), friction "
            f"{f['friction']:.4f} N·m, latency {f['latency'] * 1000:5.1f} ms (±{j.spread('latency') * 500:.1f}); "
            f"RMS {math.degrees(j.rms):.3f}° over {len(j.fits)} repeats")
