"""``robot.toml``: servo ratings, foot plate, mechanical joint ranges, visual shapes.

``load(path)`` reads the shipped file, then a user's file over it: a user's file is a partial
override (as ``--masses`` is for masses.toml) and replaces only the keys it gives, table by
table (``robonova identify`` writes one with the ``[servo]`` keys it measured). Nothing reads
it at import: the ``Robot`` carries its ``RobotData`` and passes it down (docs/model.md).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import lru_cache
from math import radians
from typing import Any

from .. import datafile, joints
from ..errors import ConfigError
from .kk import rows

DEFAULT_PATH = datafile.data_path("robot.toml")


KGCM = 9.80665 / 100.0  # N·m per kg·cm


@dataclass(frozen=True)
class Servo:
    """The servo model (``[servo]`` of robot.toml): pulse range, the torque-speed line, the
    position servo's stiffness. Figures given at the two ends of ``voltage_range`` are linear
    in between; methods take a supply voltage (default: ``voltage``) and return SI units.
    """

    range_deg: float
    pulse_center_us: int
    us_per_deg: float
    pulse_min_us: int
    pulse_max_us: int
    voltage: float  # V
    voltage_range: tuple[float, float]  # V
    stall_torque_kgcm: tuple[float, float]
    holding_torque_kgcm: tuple[float, float]
    no_load_speed_deg_s: tuple[float, float]
    gear_ratio: float
    position_gain: float  # N·m/rad
    position_gain_range: tuple[float, float]
    rotor_inertia: float  # kg·m²
    friction_loss: float  # N·m
    latency: float = 0.0  # s: a command's dead time (bus, firmware) before the servo acts on it

    def _at(self, ends, voltage=None) -> float:
        v = self.voltage if voltage is None else float(voltage)
        lo, hi = self.voltage_range
        s = 0.0 if hi == lo else (v - lo) / (hi - lo)
        return float(ends[0] + s * (ends[1] - ends[0]))

    def stall_torque(self, voltage=None) -> float:
        """N·m at rest and full drive."""
        return self._at(self.stall_torque_kgcm, voltage) * KGCM

    def no_load_speed(self, voltage=None) -> float:
        """rad/s: where the available torque falls to zero."""
        return radians(self._at(self.no_load_speed_deg_s, voltage))

    @property
    def max_speed(self) -> float:
        """rad/s at the nominal voltage: the URDF's velocity limit."""
        return self.no_load_speed()

    def back_emf_damping(self, voltage=None) -> float:
        """N·m·s/rad: the slope of the torque-speed line, stall torque / no-load speed."""
        return self.stall_torque(voltage) / self.no_load_speed(voltage)

    def available_torque(self, speed, torque_sign=1.0, voltage=None):
        """N·m the servo can give at joint speed ``speed`` (rad/s) in the direction
        ``torque_sign``: stall × (1 - speed·sign / no-load speed), the torque-speed line
        (more than the stall torque when braking, as a DC motor's back-EMF gives)."""
        import numpy as np

        w0 = self.no_load_speed(voltage)
        return self.stall_torque(voltage) * (1.0 - np.asarray(speed) * np.sign(torque_sign) / w0)

    @property
    def armature(self) -> float:
        """kg·m²: the rotor's inertia seen at the joint (rotor inertia × gear ratio²)."""
        return self.rotor_inertia * self.gear_ratio**2


@dataclass(frozen=True)
class Bus:
    """The servo bus's line (``[bus]`` of robot.toml)."""

    baud: int
    bits_per_byte: int
    frame_bytes: int
    send_share: float  # of commands_per_s a walk's frames may fill

    @property
    def bytes_per_s(self) -> float:
        return self.baud / self.bits_per_byte

    @property
    def commands_per_s(self) -> float:
        """Seven-byte commands the line carries per second (249.35 at 19200 baud 8N2)."""
        return self.bytes_per_s / self.frame_bytes


@dataclass(frozen=True)
class Foot:
    """Sole plate, m: its bottom face is the support rectangle."""

    length: float
    width: float
    thickness: float
    forward_offset: float
    outward_offset: float


@dataclass(frozen=True)
class Box:
    size: tuple[float, ...]  # m (x, y, z)
    center: tuple[float, ...]  # m


@dataclass(frozen=True)
class RobotData:
    servo: Servo
    bus: Bus
    foot: Foot
    mechanical: dict  # joint name -> (lower, upper) rad, both sides resolved
    limb_width: float
    shapes: dict  # link name -> Box
    source: str
    sha256: str = ""  # of the data as merged (the shipped file and the user's), recorded in tables
    identified: dict | None = None  # ``[identified]``: robonova identify's per-joint fits (not used by a command)

    def __hash__(self):
        return hash(self.sha256 or self.source)

    def __eq__(self, other):
        return isinstance(other, RobotData) and (self.sha256, self.source) == (other.sha256, other.source)

    @property
    def shipped(self) -> bool:
        """True when these are the shipped figures (no user file, or one that changes nothing)."""
        return self.sha256 == load().sha256


def load(path=None) -> RobotData:
    """The shipped robot data, with the keys of ``path`` (a partial robot.toml) over it. A
    ``RobotData`` is returned as it is."""
    if isinstance(path, RobotData):
        return path
    return _load(None if path is None else str(path))


TABLES = ("servo", "bus", "foot", "mechanical_deg", "shapes", "identified")


def _merged(path: str | None) -> dict:
    raw = datafile.load(DEFAULT_PATH)
    if path is None or str(path) == str(DEFAULT_PATH):
        return raw
    mine = datafile.load(path)
    datafile.check_keys(path, mine, TABLES)
    for key, value in mine.items():
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: {key} must be a table ([{key}]), not {value!r}")
        raw[key] = {**raw.get(key, {}), **value}
    return raw


@lru_cache(maxsize=8)
def _load(user: str | None) -> RobotData:
    raw = _merged(user)
    path = user or str(DEFAULT_PATH)  # errors name the user's file: its keys are the ones in question
    digest = hashlib.sha256(json.dumps(raw, sort_keys=True, default=str).encode()).hexdigest()
    datafile.check_keys(path, raw, TABLES)
    s = datafile.table(path, raw, "servo")
    datafile.check_keys(path, s, Servo.__dataclass_fields__, "servo")
    values: dict[str, Any] = {}
    for k, f in Servo.__dataclass_fields__.items():
        if k == "latency":
            values[k] = datafile.number(path, s, k, "servo") if k in s else 0.0
        elif "tuple" in str(f.type):
            values[k] = datafile.vector(path, s, k, 2, "servo")
        else:
            values[k] = datafile.number(path, s, k, "servo")
    for k in ("pulse_center_us", "pulse_min_us", "pulse_max_us"):
        values[k] = int(values[k])
    servo = Servo(**values)
    _check_servo(path, servo)
    b = datafile.table(path, raw, "bus")
    datafile.check_keys(path, b, Bus.__dataclass_fields__, "bus")
    baud, bits, frame = (int(datafile.number(path, b, k, "bus")) for k in ("baud", "bits_per_byte", "frame_bytes"))
    bus = Bus(baud, bits, frame, datafile.number(path, b, "send_share", "bus"))
    if min(bus.baud, bus.bits_per_byte, bus.frame_bytes) <= 0 or not 0 < bus.send_share <= 1:
        raise ConfigError(f"{path}: bus.baud, bits_per_byte and frame_bytes must be > 0 and send_share in (0, 1], "
                          f"not {bus}")
    ft = datafile.table(path, raw, "foot")
    datafile.check_keys(path, ft, Foot.__dataclass_fields__, "foot")
    foot = Foot(*(datafile.number(path, ft, k, "foot") for k in Foot.__dataclass_fields__))
    m = dict(datafile.table(path, raw, "mechanical_deg"))
    mirrored = m.pop("mirrored", [])
    if not isinstance(mirrored, list) or not all(isinstance(x, str) for x in mirrored):
        raise ConfigError(f"{path}: mechanical_deg.mirrored must be a list of joint kinds, not {mirrored!r}")
    mirrored = set(mirrored)
    kinds = joints.HEAD + joints.ARM + joints.LEG
    datafile.check_keys(path, m, kinds, "mechanical_deg")
    mech = {}
    for kind in kinds:
        lo, hi = (radians(v) for v in datafile.vector(path, m, kind, 2, "mechanical_deg"))
        if kind.startswith("head"):
            mech[kind] = (lo, hi)
        else:
            mech["l_" + kind] = (lo, hi)
            mech["r_" + kind] = (-hi, -lo) if kind in mirrored else (lo, hi)
    sh = dict(datafile.table(path, raw, "shapes"))
    limb_width = datafile.number(path, sh, "limb_width", "shapes")
    sh.pop("limb_width")

    links = {"torso"} | {r.frame for r in rows()}
    datafile.check_keys(path, sh, links, "shapes")  # a misspelt link would silently get no shape
    shapes = {
        name: Box(datafile.vector(path, datafile.table(path, sh, name, "shapes"), "size", 3, f"shapes.{name}"),
                  datafile.vector(path, sh[name], "center", 3, f"shapes.{name}"))
        for name in sh
    }
    ident = datafile.table(path, raw, "identified")
    return RobotData(servo, bus, foot, mech, limb_width, shapes, path, digest, dict(ident) or None)


def _check_servo(path, s: Servo) -> None:
    lo, hi = s.voltage_range
    if not 0 < lo <= hi:
        raise ConfigError(f"{path}: servo.voltage_range must be two voltages > 0, low first, not {s.voltage_range}")
    if not lo <= s.voltage <= hi:
        raise ConfigError(f"{path}: servo.voltage = {s.voltage} V is outside voltage_range {s.voltage_range}")
    for name in ("stall_torque_kgcm", "holding_torque_kgcm", "no_load_speed_deg_s", "position_gain_range"):
        if min(getattr(s, name)) <= 0:
            raise ConfigError(f"{path}: servo.{name} must be > 0, not {getattr(s, name)}")
    g_lo, g_hi = s.position_gain_range
    if not g_lo <= s.position_gain <= g_hi:
        raise ConfigError(f"{path}: servo.position_gain = {s.position_gain} N·m/rad is outside "
                          f"position_gain_range {s.position_gain_range}")
    if not 0 <= s.latency <= 1.0:
        raise ConfigError(f"{path}: servo.latency must be 0 .. 1 s, not {s.latency}")
    for name in ("gear_ratio", "rotor_inertia", "friction_loss", "us_per_deg"):
        if getattr(s, name) < 0 or (name in ("gear_ratio", "us_per_deg") and getattr(s, name) == 0):
            raise ConfigError(f"{path}: servo.{name} must be > 0, not {getattr(s, name)}")
