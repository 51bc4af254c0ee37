"""What ``robonova send`` refuses before the first byte: the safety gate.

A table is streamed only if, after resampling to the rate it is sent at and quantising to
whole microseconds (exactly what the servos will be told):

- every command is inside its joint's limits (the URDF's: servo range through the calibration
  within the mechanical range), and so is every row of the table;
- no joint moves faster than the servo between any two frames (the real step: the forward
  difference of consecutive commands over the frame period, against the no-load speed);
- the frames, joined by straight lines (the servo moving from one command to the next),
  stay within ``tolerance`` of the table's targets at its samples;
- its balance holds: the ZMP inside the support polygon by the check's margin, and no joint
  needs more than the check's share of the torque its servo has at that speed, unless the
  user accepts an unbalanced table (``--unbalanced-ok``: the thesis's own walk fails these,
  and a researcher may still send it).

No flag overrides limits or speed. Each refusal names the joint, the time and the values
(``UnsafeTable``). docs/servo-protocol.md, "The safety gate".
"""

from __future__ import annotations

import numpy as np

from ..errors import UnsafeTable
from ..joints import NAMES
from ..robot.calibration import Calibration
from ..table import GaitTable

#: default largest departure of the sent frames from the table (rad): 0.5°
RESAMPLE_TOLERANCE = np.radians(0.5)


def check_limits(t, q, lower, upper, what: str) -> None:
    """Every value of ``q`` (K, 18) inside [lower, upper]; ``what`` names the samples."""
    q = np.asarray(q)
    over = np.maximum(q - upper, lower - q)
    k, j = np.unravel_index(np.argmax(over), over.shape)
    if over[k, j] > 1e-9:
        raise UnsafeTable("limit", f"{what}: {NAMES[j]} = {q[k, j]:.4f} rad at t = {t[k]:.3f} s is outside its limits "
                          f"[{lower[j]:.4f}, {upper[j]:.4f}] rad", NAMES[j], float(t[k]), float(q[k, j]),
                          float(upper[j] if q[k, j] > upper[j] else lower[j]))


def sent_angles(frames, calib: Calibration) -> np.ndarray:
    """(K, 18) joint values the servos are told: the frames' whole-µs pulses, back in rad."""
    return calib.from_pulses(list(frames.joints), frames.pulses)


def check_speed(frames, q_sent, max_speed: float) -> None:
    """No joint steps faster than ``max_speed`` (rad/s) between two consecutive frames."""
    if len(frames.t) < 2:
        return
    step = np.abs(np.diff(q_sent, axis=0)) / np.diff(frames.t)[:, None]
    k, j = np.unravel_index(np.argmax(step), step.shape)
    if step[k, j] > max_speed:
        dq = q_sent[k + 1, j] - q_sent[k, j]
        raise UnsafeTable("speed", f"{NAMES[j]} steps {np.degrees(dq):+.1f}° between the frames at t = {frames.t[k]:.3f} "
                          f"and {frames.t[k + 1]:.3f} s: {step[k, j]:.2f} rad/s, the servo turns at most "
                          f"{max_speed:.2f} rad/s", NAMES[j], float(frames.t[k]), float(step[k, j]), max_speed)


def check_resampling(frames, q_sent, table: GaitTable, tolerance: float) -> None:
    """The frames joined by straight lines stay within ``tolerance`` (rad) of the table."""
    back = np.column_stack([np.interp(table.t, frames.t, q_sent[:, j]) for j in range(q_sent.shape[1])])
    err = np.abs(back - table.commanded)
    k, j = np.unravel_index(np.argmax(err), err.shape)
    if err[k, j] > tolerance:
        raise UnsafeTable("resampling", f"sent at {frames.rate:.2f} frames/s, {NAMES[j]} departs from the table by "
                          f"{np.degrees(err[k, j]):.2f}° at t = {table.t[k]:.3f} s (tolerance "
                          f"{np.degrees(tolerance):.2f}°): send it at a higher --rate (the bus carries up to "
                          f"{frames.max_rate:.2f} frames/s), plan it with a sample period the bus carries, or "
                          "accept the departure with --resample-tolerance",
                          NAMES[j], float(table.t[k]), float(err[k, j]), tolerance)


def check_balance(robot, table: GaitTable, min_zmp_margin: float) -> None:
    """The table's ZMP inside its support polygon by ``min_zmp_margin`` (m) at every sample."""
    from ..dynamics.support import zmp_margin

    rects = robot.sole_rectangle("left"), robot.sole_rectangle("right")
    m = zmp_margin(table.zmp, table.phase, table.l_sole[:, :2], table.r_sole[:, :2], *rects)
    k = int(np.argmin(m))
    if m[k] < min_zmp_margin:
        where = "inside" if m[k] >= 0 else "outside"
        raise UnsafeTable("balance", f"the ZMP is {abs(m[k]) * 1000:.1f} mm {where} the support polygon's edge at "
                          f"t = {table.t[k]:.3f} s (the check's margin is {min_zmp_margin * 1000:.1f} mm): the robot "
                          "may tip; re-plan it (robonova plan --optimize), or send it anyway with --unbalanced-ok",
                          None, float(table.t[k]), float(m[k]), min_zmp_margin)


def check_torque(robot, table: GaitTable, max_torque_ratio: float) -> None:
    """No joint needs more than ``max_torque_ratio`` of the torque its servo has at that
    instant's speed (the torque-speed line, docs/torque.md): the check's torque test."""
    from ..dynamics.torque import torque_profile_from_table

    p = torque_profile_from_table(robot, table, strict=False)
    bad = ~np.isfinite(p.tau) | np.isnan(p.ratio)
    if bad.any():  # fail closed: a torque that cannot be computed is not a safe one
        k, j = np.argwhere(bad)[0]
        raise UnsafeTable("balance", f"{NAMES[j]}'s torque at t = {table.t[k]:.3f} s cannot be computed (not "
                          "finite): re-plan it, or send it anyway with --unbalanced-ok", NAMES[j], float(table.t[k]),
                          float("nan"), max_torque_ratio)
    k, j = np.unravel_index(np.argmax(p.ratio), p.ratio.shape)
    ratio = float(min(p.ratio[k, j], 1e9))
    if ratio > max_torque_ratio:
        raise UnsafeTable("balance", f"{NAMES[j]} needs {abs(p.tau[k, j]):.3f} N·m at t = {table.t[k]:.3f} s, "
                          f"{ratio:.2f} of the {p.available[k, j]:.3f} N·m its servo has at that speed (the check's "
                          f"bound is {max_torque_ratio:.2f}): the servo may give way; re-plan it, or send it anyway "
                          "with --unbalanced-ok", NAMES[j], float(table.t[k]), ratio, max_torque_ratio)


def check(frames, table: GaitTable, calib: Calibration, robot, tolerance: float = RESAMPLE_TOLERANCE,
          balance: bool = True, min_zmp_margin: float = 0.005, max_torque_ratio: float = 0.8) -> None:
    """Every check of the gate, in the order a user fixes them; raises ``UnsafeTable``."""
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise UnsafeTable("resampling", f"the resampling tolerance must be > 0, not {tolerance}")
    lower, upper = robot.lower, robot.upper
    check_limits(table.t, table.joints, lower, upper, "the table")
    check_limits(table.t, table.commanded, lower, upper, "the table's servo targets")
    q_sent = sent_angles(frames, calib)
    check_limits(frames.t, q_sent, lower, upper, f"sent at {frames.rate:.2f} frames/s")
    check_speed(frames, q_sent, float(robot.velocity_limit.min()))
    check_resampling(frames, q_sent, table, tolerance)
    if balance:
        check_balance(robot, table, min_zmp_margin)
        check_torque(robot, table, max_torque_ratio)


def prepare(table: GaitTable, calib: Calibration, robot, rate: float | None = None, read: bool = False,
            reads_per_frame: int | None = None, tolerance: float = RESAMPLE_TOLERANCE, balance: bool = True,
            min_zmp_margin: float = 0.005, max_torque_ratio: float = 0.8):
    """The frames ``send`` streams for ``table`` (``sender.plan_frames``), through every check
    of the gate: what ``robonova send`` and ``robonova tune``'s Send both call."""
    from .sender import plan_frames

    frames = plan_frames(table, calib, rate=rate, read=read, reads_per_frame=reads_per_frame,
                         data=getattr(robot, "robot_data", None))  # the robot's data: its bus, its pulse range
    check(frames, table, calib, robot, tolerance=tolerance, balance=balance, min_zmp_margin=min_zmp_margin,
          max_torque_ratio=max_torque_ratio)
    return frames
