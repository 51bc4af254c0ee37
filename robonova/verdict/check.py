"""Judging a gait table: its evaluation against thresholds, for ``robonova check`` and ``sweep``.

``judge`` turns an ``Evaluation`` (``robonova.verdict.summary``) into a typed ``Report``; its JSON form
(``Report.to_json``) is schema ``robonova-check`` (``SCHEMA``, version ``SCHEMA_VERSION``,
docs/schemas.md)::

    {"file": str, "ok": bool,
     "failures": [{"check": str, "name": str, "t": float, "value": float, "threshold": float,
                   "message": str}],
     "joints": {joint: {"min_limit_margin": rad, "t": s, "peak_speed": rad/s, "t_peak_speed": s,
                        "peak_torque": N·m, "peak_torque_ratio": float, "t_peak_torque_ratio": s}},
     "limbs": {limb: {"min_singular_margin": m/rad, "t": s, "condition": str, "moving": bool,
                      "joints": [str]}},
     "zmp": {"min_margin": m, "t": s},
     "speed": {"peak": rad/s, "joint": str, "t": s, "limit": rad/s},
     "torque": {"peak_ratio": float, "joint": str, "t": s, "torque": N·m, "available": N·m,
                "stall": N·m, "threshold": float},
     "bus": {"commands_per_s_needed": float, "commands_per_s_available": float,
             "moving_joints": int, "sample_period": s, "fits": bool},
     "fk": {"max_error": m, "tolerance": m},
     "feet": {"min_clearance": m, "t": s, "threshold": m}}

``check`` values: "joint_limit", "singular", "zmp", "speed", "torque", "bus", "fk", "feet"
(the soles' gap, robonova.dynamics.feet: the feet never cross or collide). A held
limb (no joint moving) is reported but not judged for singularity. A joint's torque ratio is
its torque over what its servo has at that instant's speed, in that direction (the
torque-speed line, docs/torque.md).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from .. import joints as J
from ..errors import InvalidInput
from .summary import BusFit, Evaluation, torque_peak

SCHEMA = "robonova-check"
SCHEMA_VERSION = 2  # 2: joint torques
FK_TOLERANCE = 1e-6  # m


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


@dataclass(frozen=True)
class Failure:
    check: str  # joint_limit, singular, zmp, speed, bus, fk
    name: str  # the joint, the limb, or the check's own name
    t: float  # s
    value: float
    threshold: float
    message: str


@dataclass(frozen=True)
class JointReport:
    min_limit_margin: float  # rad
    t: float
    peak_speed: float  # rad/s
    t_peak_speed: float
    peak_torque: float  # N·m, |torque|
    peak_torque_ratio: float  # |torque| / available
    t_peak_torque_ratio: float


@dataclass(frozen=True)
class LimbReport:
    min_singular_margin: float  # m/rad
    t: float
    condition: str
    moving: bool
    joints: tuple[str, ...]


@dataclass(frozen=True)
class ZmpReport:
    min_margin: float  # m
    t: float


@dataclass(frozen=True)
class SpeedReport:
    peak: float  # rad/s
    joint: str
    t: float
    limit: float


@dataclass(frozen=True)
class TorqueReport:
    peak_ratio: float
    joint: str
    t: float
    torque: float  # N·m, signed
    available: float  # N·m
    stall: float  # N·m
    threshold: float


@dataclass(frozen=True)
class FkReport:
    max_error: float  # m
    tolerance: float


@dataclass(frozen=True)
class FeetReport:
    min_clearance: float  # m
    t: float
    threshold: float


@dataclass(frozen=True)
class Report:
    """One table judged: every figure, and what failed."""

    file: str
    failures: tuple[Failure, ...]
    joints: dict[str, JointReport]
    limbs: dict[str, LimbReport]
    zmp: ZmpReport
    speed: SpeedReport
    torque: TorqueReport
    bus: BusFit
    fk: FkReport
    feet: FeetReport | None = None

    @property
    def ok(self) -> bool:
        return not self.failures

    def failed_checks(self) -> list[str]:
        return sorted({f.check for f in self.failures})

    def to_json(self) -> dict[str, Any]:
        d = asdict(self)
        for v in d["limbs"].values():
            v["joints"] = list(v["joints"])
        d["failures"] = list(d["failures"])
        return {"file": self.file, "ok": self.ok, **{k: v for k, v in d.items() if k != "file"}}


def judge(ev: Evaluation, th: Thresholds, file: str = "") -> Report:
    failures: list[Failure] = []

    def fail(check, name, t, value, threshold, message):
        failures.append(Failure(check, name, float(t), float(value), float(threshold), message))

    joints = {}
    for j, name in enumerate(J.NAMES):
        i = int(np.argmin(ev.joint_limit_margin[:, j]))
        k = int(np.argmax(ev.joint_speed[:, j]))
        kt = int(np.argmax(ev.torque.ratio[:, j]))
        r = JointReport(float(ev.joint_limit_margin[i, j]), float(ev.t[i]), float(ev.joint_speed[k, j]), float(ev.t[k]),
                        float(np.abs(ev.torque.tau[:, j]).max()), float(min(ev.torque.ratio[kt, j], 1e9)),
                        float(ev.t[kt]))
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
    i = int(np.argmin(ev.zmp_margin))
    zmp = ZmpReport(float(ev.zmp_margin[i]), float(ev.t[i]))
    if zmp.min_margin < th.min_zmp_margin:
        where = "inside" if zmp.min_margin >= 0 else "outside"
        fail("zmp", "zmp", ev.t[i], zmp.min_margin, th.min_zmp_margin,
             f"the ZMP is {abs(zmp.min_margin) * 1000:.1f} mm {where} the support polygon's edge at t = {ev.t[i]:.3f} s "
             f"(threshold {th.min_zmp_margin * 1000:.1f} mm inside)")
    ks, js = np.unravel_index(np.argmax(ev.joint_speed), ev.joint_speed.shape)
    speed = SpeedReport(float(ev.joint_speed[ks, js]), J.NAMES[int(js)], float(ev.t[ks]), ev.speed_limit)
    peak = torque_peak(ev.torque)
    torque = TorqueReport(peak.value, peak.joint, peak.t, peak.torque, peak.available, peak.stall, th.max_torque_ratio)
    for name, r in joints.items():
        if r.peak_torque_ratio > th.max_torque_ratio:
            kt = int(np.argmax(ev.torque.ratio[:, J.INDEX[name]]))
            tau, avail = ev.torque.tau[kt, J.INDEX[name]], ev.torque.available[kt, J.INDEX[name]]
            fail("torque", name, ev.t[kt], r.peak_torque_ratio, th.max_torque_ratio,
                 f"{name} needs {abs(tau):.3f} N·m at t = {ev.t[kt]:.3f} s, where its servo has {avail:.3f} N·m "
                 f"at that speed: {r.peak_torque_ratio:.2f} of it (threshold {th.max_torque_ratio})")
    bus = ev.bus()
    if not bus.fits:
        period = ev.moving_joints / ev.bus_capacity
        fail("bus", "bus", ev.t[0], ev.bus_rate_needed, ev.bus_capacity,
             f"{ev.moving_joints} moving servos every {ev.sample_period * 1000:.0f} ms need "
             f"{ev.bus_rate_needed:.0f} commands/s; the 19200-baud bus carries {ev.bus_capacity:.1f} "
             f"(plan with --sample-period >= {period:.4f} s, or let `robonova send` resample)")
    fk = FkReport(ev.fk_error, FK_TOLERANCE)
    if ev.fk_error > FK_TOLERANCE:
        fail("fk", "fk", ev.t[0], ev.fk_error, FK_TOLERANCE,
             f"the joint columns put the soles {ev.fk_error * 1000:.3f} mm from the sole columns")
    feet = None
    if ev.feet_clearance is not None:
        i = int(np.argmin(ev.feet_clearance))
        feet = FeetReport(float(ev.feet_clearance[i]), float(ev.t[i]), th.min_feet_clearance)
        if feet.min_clearance < th.min_feet_clearance:
            what = "collide or cross (overlap" if feet.min_clearance < 0 else "nearly touch (gap"
            fail("feet", "feet", ev.t[i], feet.min_clearance, th.min_feet_clearance,
                 f"the soles {what} {abs(feet.min_clearance) * 1000:.1f} mm) at t = {ev.t[i]:.3f} s "
                 f"(threshold {th.min_feet_clearance * 1000:.1f} mm apart): widen hip_half_width or "
                 "foot_separation, or step less sideways")
    return Report(file, tuple(failures), joints, limbs, zmp, speed, torque, bus, fk, feet)
