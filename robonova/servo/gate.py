"""What ``robonova send`` refuses before the first byte: the safety gate.

A table is streamed only if, after resampling to the rate it is sent at and quantising to
whole microseconds (exactly what the servos will be told):

- every command is inside its joint's limits (the URDF's: servo range through the calibration
  within the mechanical range), and so is every row of the table;
- no joint moves faster than the servo between any two frames (the real step: the forward
  difference of consecutive commands over the frame period, against the no-load speed);
- the frames, joined by straight lines (the servo moving from one command to the next),
  stay within ``tolerance`` of the table's targets at its samples;
- its balance holds, judged by ``robonova check``'s own judge (``robonova.verdict``) on the motion
  the table's targets command from its base, never on its zmp, phase or sole columns: the soles
  where the joints put them (the FK test), a foot flat on the ground at every sample, the ZMP
  inside the support polygon by the check's margin, and no joint needing more than the check's
  share of the torque its servo has at that speed; unless the user accepts an unbalanced table
  (``--unbalanced-ok``: the thesis's own walk fails these, and a researcher may still send it).

The speed limit is the servo's no-load speed (robot data), or the URDF's where that is lower.

No flag overrides limits or speed. Each refusal names the joint, the time and the values
(``UnsafeTable``). docs/servo-protocol.md, "The safety gate".
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InvalidInput, PlanningError, UnsafeTable
from ..joints import NAMES
from ..robot import Robot
from ..robot.calibration import Calibration
from ..table import GaitTable
from ..verdict.check import Thresholds, judge, no_torque
from ..verdict.commanded import TARGET_TOLERANCE, speed_limit
from ..verdict.summary import evaluate, torque_peak
from .sender import plan_frames, resample_departure

#: default largest departure of the sent frames from the table (rad): 0.5°
RESAMPLE_TOLERANCE = TARGET_TOLERANCE
#: the checks of the verdict the gate judges (its own limits, speed and resampling checks are
#: on the frames), in the order a user fixes them
BALANCE_CHECKS = ("targets", "fk", "contact", "zmp", "torque")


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
    """The frames joined by straight lines stay within ``tolerance`` (rad) of the table at its
    samples, each servo on its own clock (``sender.resample_departure``)."""
    err = resample_departure(frames.t, frames.lead, q_sent, table)
    k, j = np.unravel_index(np.argmax(err), err.shape)
    if err[k, j] > tolerance:
        raise UnsafeTable("resampling", f"sent at {frames.rate:.2f} frames/s, {NAMES[j]} departs from the table by "
                          f"{np.degrees(err[k, j]):.2f}° at t = {table.t[k]:.3f} s (tolerance "
                          f"{np.degrees(tolerance):.2f}°): send it at a higher --rate (the bus carries up to "
                          f"{frames.max_rate:.2f} frames/s), plan it with a sample period the bus carries, or "
                          "accept the departure with --resample-tolerance",
                          NAMES[j], float(table.t[k]), float(err[k, j]), tolerance)


def check_balance(robot, table: GaitTable, th: Thresholds, tolerance: float = RESAMPLE_TOLERANCE) -> None:
    """The verdict of ``robonova check`` on the motion the table commands (its targets, from its
    base), filtered to ``BALANCE_CHECKS``: the first failure raises ``UnsafeTable``. Targets
    within ``tolerance`` of the servo model's for the planned joints judge the planned joints;
    others, the joints they make the servos reach (``robonova.verdict.commanded``)."""
    commanded = table if table.targets is not None else replace(table, targets=table.joints)
    try:
        ev = evaluate(robot, commanded, target_tolerance=tolerance)
    except PlanningError as e:  # fail closed: a motion that cannot be judged is not a safe one
        raise UnsafeTable("balance", f"the motion the table commands cannot be judged ({e}): re-plan it, or send it "
                          "anyway with --unbalanced-ok") from None
    bad = ~np.isfinite(ev.torque.tau) | np.isnan(ev.torque.ratio)
    if bad.any():  # fail closed: a torque that cannot be computed is not a safe one
        k, j = np.argwhere(bad)[0]
        raise UnsafeTable("balance", f"{NAMES[j]}'s torque at t = {table.t[k]:.3f} s cannot be computed (not "
                          "finite): re-plan it, or send it anyway with --unbalanced-ok", NAMES[j], float(table.t[k]),
                          float("nan"), th.max_torque_ratio)
    report = judge(ev, th)
    failures = sorted((f for f in report.failures or () if f.check in BALANCE_CHECKS),
                      key=lambda f: BALANCE_CHECKS.index(f.check))
    if not failures:
        return
    f = failures[0]
    advice = "re-plan it, or send it anyway with --unbalanced-ok"
    if f.check == "zmp":
        where = "inside" if f.value >= 0 else "outside"
        raise UnsafeTable("balance", f"the ZMP is {abs(f.value) * 1000:.1f} mm {where} the support polygon's edge at "
                          f"t = {f.t:.3f} s (the check's margin is {th.min_zmp_margin * 1000:.1f} mm): the robot "
                          "may tip; re-plan it (robonova plan --optimize), or send it anyway with --unbalanced-ok",
                          None, f.t, f.value, th.min_zmp_margin)
    if f.check == "torque":
        tp = torque_peak(ev, NAMES.index(f.name))
        if tp.value is None:
            raise UnsafeTable("balance", f"{no_torque(ev, tp)}: {advice}", f.name, tp.t, tp.speed, ev.no_torque_speed)
        raise UnsafeTable("balance", f"{f.name} needs {abs(tp.torque):.3f} N·m at t = {tp.t:.3f} s, {tp.value:.2f} of "
                          f"the {tp.available:.3f} N·m its servo has at that speed (the check's bound is "
                          f"{th.max_torque_ratio:.2f}): the servo may give way; {advice}",
                          f.name, tp.t, tp.value, th.max_torque_ratio)
    raise UnsafeTable("balance", f"{f.message}: {advice}", None, f.t, f.value, f.threshold)


def _thresholds(min_zmp_margin, max_torque_ratio) -> Thresholds:
    d = Thresholds()
    return Thresholds(min_limit_margin=d.min_limit_margin, min_singular=d.min_singular,
                      min_zmp_margin=d.min_zmp_margin if min_zmp_margin is None else min_zmp_margin,
                      max_torque_ratio=d.max_torque_ratio if max_torque_ratio is None else max_torque_ratio)


def _arguments(table, calib, robot, tolerance) -> None:
    if not isinstance(table, GaitTable):
        raise InvalidInput(f"table must be a GaitTable (robonova.table), not {type(table).__name__}")
    if not isinstance(calib, Calibration):
        raise InvalidInput(f"calib must be a Calibration (robonova.robot.calibration), not {type(calib).__name__}")
    if not isinstance(robot, Robot) or not robot.free_flyer:
        raise InvalidInput("robot must be a free-flyer Robot: robonova.load(free_flyer=True)")
    if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float, np.floating)) \
            or not (np.isfinite(tolerance) and tolerance > 0):
        raise UnsafeTable("resampling", f"tolerance (the resampling tolerance) must be a number > 0 (rad), not {tolerance!r}")


def check(frames, table: GaitTable, calib: Calibration, robot, tolerance: float = RESAMPLE_TOLERANCE,
          balance: bool = True, min_zmp_margin: float | None = None, max_torque_ratio: float | None = None) -> None:
    """Every check of the gate, in the order a user fixes them; raises ``UnsafeTable``. The
    balance thresholds default to ``robonova check``'s (``Thresholds``)."""
    _arguments(table, calib, robot, tolerance)
    th = _thresholds(min_zmp_margin, max_torque_ratio)
    lower, upper = robot.lower, robot.upper
    check_limits(table.t, table.joints, lower, upper, "the table")
    check_limits(table.t, table.commanded, lower, upper, "the table's servo targets")
    q_sent = sent_angles(frames, calib)
    check_limits(frames.t, q_sent, lower, upper, f"sent at {frames.rate:.2f} frames/s")
    check_speed(frames, q_sent, speed_limit(robot))
    check_resampling(frames, q_sent, table, tolerance)
    if balance:
        check_balance(robot, table, th, tolerance)


def prepare(table: GaitTable, calib: Calibration, robot, rate: float | None = None, read: bool = False,
            reads_per_frame: int | None = None, tolerance: float = RESAMPLE_TOLERANCE, balance: bool = True,
            min_zmp_margin: float | None = None, max_torque_ratio: float | None = None):
    """The frames ``send`` streams for ``table`` (``sender.plan_frames``), through every check
    of the gate: what ``robonova send`` and ``robonova tune``'s Send both call."""
    _arguments(table, calib, robot, tolerance)
    frames = plan_frames(table, calib, rate=rate, read=read, reads_per_frame=reads_per_frame,
                         data=getattr(robot, "robot_data", None))  # the robot's data: its bus, its pulse range
    check(frames, table, calib, robot, tolerance=tolerance, balance=balance, min_zmp_margin=min_zmp_margin,
          max_torque_ratio=max_torque_ratio)
    return frames
