"""Judging a gait table: ``Thresholds`` and ``judge``, the one reduction of an ``Evaluation``
(``robonova.verdict.evaluation``) to a ``Report`` (``robonova.verdict.report``), for the planner's
summary, ``robonova check``, ``sweep``, ``tune``, the optimiser's verification and ``send``'s gate.
``robonova check --json`` is schema ``robonova-check`` (``SCHEMA``, version ``SCHEMA_VERSION``): each
table is ``Report.to_json()`` with its file and ``ok`` (docs/schemas.md).

``check`` values: "joint_limit", "singular", "zmp", "speed", "torque", "bus", "fk", "targets" (the
target columns are not the servo model's for the joint columns), "contact" (a sample with no foot
flat on the ground), "feet" (the soles' gap, ``robonova.dynamics.feet``: the feet never cross or
collide). A held limb (no joint moving) is reported but not judged for singularity. A
joint's torque ratio is its torque over what its servo has at that instant's speed, in that
direction (the torque-speed line, docs/torque.md).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from .. import joints as J
from ..errors import InvalidInput
from .evaluation import Evaluation, torque_peak
from .report import Extreme, Failure, JointExtreme, JointReport, LimbExtreme, LimbReport, Report, SpeedPeak

__all__ = ["SCHEMA", "SCHEMA_VERSION", "FK_TOLERANCE", "ZMP_MARGIN_RANGE", "Thresholds", "judge", "no_torque",
           "zmp_margin_request", "Failure", "JointReport", "LimbReport", "Report"]

SCHEMA = "robonova-check"
SCHEMA_VERSION = 3  # 2: joint torques; 3: each table is the one Report (docs/schemas.md)
FK_TOLERANCE = 1e-6  # m


#: the optimiser's ZMP margin (m) may be asked for in this range, by its flag, the tuner or the API
ZMP_MARGIN_RANGE = (0.0, 0.05)


def zmp_margin_request(value, what: str = "zmp_margin") -> float:
    """``value`` as a ZMP margin to optimise for (m): a finite number in ``ZMP_MARGIN_RANGE``,
    else ``InvalidInput`` naming ``what``. The one validation of it."""
    lo, hi = ZMP_MARGIN_RANGE
    ok = not isinstance(value, bool) and isinstance(value, (int, float, np.floating, np.integer)) and lo <= value <= hi
    if not ok:  # NaN fails the comparison; a huge int is never turned into a float
        shown = f"{value!r}" if len(repr(value)) < 40 else f"{repr(value)[:20]}…"
        raise InvalidInput(f"{what} {shown}: must be a number in [{lo:g}, {hi:g}] m")
    return float(value)


@dataclass(frozen=True)
class Thresholds:
    min_limit_margin: float = 0.035  # rad (2°)
    min_singular: float = 0.005  # m/rad
    min_zmp_margin: float = 0.005  # m
    max_torque_ratio: float = 0.8  # of the torque the servo has at the joint's speed
    min_feet_clearance: float = 0.001  # m, the gap between the soles (the default walk's mid-swing: 2 mm)

    def __post_init__(self):
        for name, v in asdict(self).items():
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or not np.isfinite(v):
                raise InvalidInput(f"threshold {name} = {v!r} must be a finite number")
        if not self.max_torque_ratio > 0:
            raise InvalidInput(f"threshold max_torque_ratio = {self.max_torque_ratio} must be > 0")

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def judge(ev: Evaluation, th: Thresholds, duration: float | None = None, distance: float | None = None,
          steps: int | None = None) -> Report:
    """The one reduction of ``ev`` against ``th``: its worst values, per joint and limb, and its
    failures. ``duration`` defaults to the evaluation's; ``distance`` and ``steps`` are a planned
    walk's (None otherwise)."""
    if not isinstance(ev, Evaluation):
        raise InvalidInput(f"ev must be an Evaluation (robonova.verdict.summary.evaluate), not {type(ev).__name__}")
    if not isinstance(th, Thresholds):
        raise InvalidInput(f"th must be Thresholds (robonova.verdict.check), not {type(th).__name__}")
    failures: list[Failure] = []

    def fail(check, name, t, value, threshold, message):
        failures.append(Failure(check, name, float(t), float(value), float(threshold), message))

    joints = {}
    for j, name in enumerate(J.NAMES):
        i = int(np.argmin(ev.joint_limit_margin[:, j]))
        k = int(np.argmax(ev.joint_speed[:, j]))
        tp = torque_peak(ev, j)
        r = JointReport(float(ev.joint_limit_margin[i, j]), float(ev.t[i]), float(ev.joint_speed[k, j]), float(ev.t[k]),
                        float(np.abs(ev.torque.tau[:, j]).max()), tp.value, tp.t, tp.speed)
        joints[name] = r
        if r.min_limit_margin < th.min_limit_margin:
            fail("joint_limit", name, ev.t[i], r.min_limit_margin, th.min_limit_margin,
                 f"{name} is {r.min_limit_margin:.4f} rad from its limit at t = {ev.t[i]:.3f} s "
                 f"(threshold {th.min_limit_margin} rad)")
        if r.peak_speed > ev.speed_limit:
            fail("speed", name, ev.t[k], r.peak_speed, ev.speed_limit,
                 f"{name} turns at {r.peak_speed:.3f} rad/s at t = {ev.t[k]:.3f} s "
                 f"(the servo's limit is {ev.speed_limit:.3f} rad/s)")
    moving = set(ev.moving_limbs())
    limbs = {}
    for limb, s in ev.singular.items():
        i = int(np.argmin(s))
        condition = str(ev.explanation[limb][i])
        limbs[limb] = LimbReport(float(s[i]), float(ev.t[i]), condition, limb in moving, J.limb_joints(limb))
        if limb in moving and s[i] < th.min_singular:
            fail("singular", limb, ev.t[i], s[i], th.min_singular,
                 f"{limb.replace('_', ' ')} is near a singularity ({condition}) at t = {ev.t[i]:.3f} s: "
                 f"smallest singular value {s[i]:.4f} m/rad (threshold {th.min_singular})")
    if ev.motion.reached:
        d = np.abs(ev.motion.targets - ev.motion.model_targets)
        kd, jd = np.unravel_index(np.argmax(d), d.shape)
        name = J.NAMES[int(jd)]
        fail("targets", name, ev.t[kd], d[kd, jd], ev.target_tolerance,
             f"target_{name} departs from the servo model's target for {name} by {np.degrees(d[kd, jd]):.2f}° at "
             f"t = {ev.t[kd]:.3f} s (tolerance {np.degrees(ev.target_tolerance):.2f}°): the servos would not reach the "
             "planned joints (the figures are of the joints they reach)")
    down = np.flatnonzero(ev.unsupported)
    if len(down):
        k = int(down[0])
        fail("contact", "contact", ev.t[k], len(down), 0,
             f"no foot stands flat on the ground at t = {ev.t[k]:.3f} s ({len(down)} of {len(ev.t)} samples): the "
             "joints put both soles off the floor, or tilted, from the table's base (or the ground cannot hold the "
             "motion: no ZMP)")
    supported = np.flatnonzero(~ev.unsupported)
    i = int(supported[np.argmin(ev.zmp_margin[supported])]) if len(supported) else 0
    zmp = Extreme(float(ev.zmp_margin[i]) if len(supported) else None, float(ev.t[i]))
    if zmp.value is not None and zmp.value < th.min_zmp_margin:
        where = "inside" if zmp.value >= 0 else "outside"
        fail("zmp", "zmp", ev.t[i], zmp.value, th.min_zmp_margin,
             f"the ZMP is {abs(zmp.value) * 1000:.1f} mm {where} the support polygon's edge at t = {ev.t[i]:.3f} s "
             f"(threshold {th.min_zmp_margin * 1000:.1f} mm inside)")
    ks, js = np.unravel_index(np.argmax(ev.joint_speed), ev.joint_speed.shape)
    speed = SpeedPeak(float(ev.joint_speed[ks, js]), J.NAMES[int(js)], float(ev.t[ks]), ev.speed_limit)
    lj = min(joints, key=lambda n: joints[n].min_limit_margin)
    limit = JointExtreme(joints[lj].min_limit_margin, lj, joints[lj].t)
    judged = [k for k in limbs if limbs[k].moving] or list(limbs)
    lb = min(judged, key=lambda k: limbs[k].min_singular_margin)
    singular = LimbExtreme(limbs[lb].min_singular_margin, lb, limbs[lb].t, tuple(judged), limbs[lb].condition)
    for name in joints:
        tp = torque_peak(ev, J.INDEX[name])
        if tp.value is None:
            fail("torque", name, tp.t, tp.speed, ev.no_torque_speed, no_torque(ev, tp))
        elif tp.value > th.max_torque_ratio:
            fail("torque", name, tp.t, tp.value, th.max_torque_ratio,
                 f"{name} needs {abs(tp.torque):.3f} N·m at t = {tp.t:.3f} s, where its servo has {tp.available:.3f} N·m "
                 f"at that speed: {tp.value:.2f} of it (threshold {th.max_torque_ratio})")
    bus = ev.bus()
    if not bus.fits:
        period = ev.moving_joints / ev.bus_capacity
        fail("bus", "bus", ev.t[0], ev.bus_rate_needed, ev.bus_capacity,
             f"{ev.moving_joints} moving servos every {ev.sample_period * 1000:.0f} ms need "
             f"{ev.bus_rate_needed:.0f} commands/s; the 19200-baud bus carries {ev.bus_capacity:.1f} "
             f"(plan with --sample-period >= {period:.4f} s, or let `robonova send` resample)")
    feet = None
    if ev.feet_clearance is not None:
        i = int(np.argmin(ev.feet_clearance))
        feet = Extreme(float(ev.feet_clearance[i]), float(ev.t[i]))
        if feet.value is not None and feet.value < th.min_feet_clearance:
            what = "collide or cross (overlap" if feet.value < 0 else "nearly touch (gap"
            fail("feet", "feet", ev.t[i], feet.value, th.min_feet_clearance,
                 f"the soles {what} {abs(feet.value) * 1000:.1f} mm) at t = {ev.t[i]:.3f} s "
                 f"(threshold {th.min_feet_clearance * 1000:.1f} mm apart): widen hip_half_width or "
                 "foot_separation, or step less sideways")
    if ev.fk_error > FK_TOLERANCE:
        fail("fk", "fk", ev.t[0], ev.fk_error, FK_TOLERANCE,
             f"{'the joints its targets make the servos reach' if ev.motion.reached else 'the joint columns'} put "
             f"the soles {ev.fk_error * 1000:.3f} mm from the sole columns")
    return Report(float(ev.t[-1] - ev.t[0]) if duration is None else float(duration),
                  None if distance is None else float(distance), steps, zmp, limit, singular, speed, torque_peak(ev),
                  bus, ev.fk_error, tuple(failures), joints, limbs, feet)


def no_torque(ev: Evaluation, tp) -> str:
    """A joint past the speed where its servo has no torque left, as a user reads it."""
    return (f"{tp.joint} needs {tp.speed:.2f} rad/s at t = {tp.t:.3f} s; the servo does {ev.no_load_speed:.2f} "
            f"unloaded, and has no torque left past {ev.no_torque_speed:.2f} (its friction takes the rest)")
