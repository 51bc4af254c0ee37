"""Servo calibration: joint -> servo id, direction, zero offset, trim (the servo boundary).

Degrees and microseconds live here and in ``robonova.servo`` only::

    servo angle [deg] = direction * degrees(θ) + zero_deg + trim_deg
    pulse [µs]        = pulse_center + us_per_deg * servo angle       (eq. 3.1)

A pulse outside 550..2450 µs is refused (``PulseRangeError``), never clamped.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from .. import datafile, joints
from ..errors import ConfigError, InvalidInput, PulseRangeError, UnknownName
from . import robot_data

CALIBRATION_DIR = datafile.data_path("calibration")


@dataclass(frozen=True)
class ServoMap:
    joint: str
    id: int
    direction: int
    zero_deg: float
    trim_deg: float = 0.0

    def offset_deg(self) -> float:
        return self.zero_deg + self.trim_deg


@dataclass(frozen=True)
class Calibration:
    name: str
    servos: tuple[ServoMap, ...]  # in joints.NAMES order
    source: str

    def __getitem__(self, joint: str) -> ServoMap:
        for s in self.servos:
            if s.joint == joint:
                return s
        raise UnknownName(f"no joint {joint!r} in calibration {self.name}; joints: {', '.join(s.joint for s in self.servos)}")

    @property
    def ids(self) -> dict[str, int]:
        return {s.joint: s.id for s in self.servos}

    def servo_range(self, joint: str, servo: robot_data.Servo | None = None) -> tuple[float, float]:
        """The θ range (rad) that the servo's pulse range allows for ``joint``."""
        servo = servo or robot_data.load().servo
        m = self[joint]
        ends = [(p - servo.pulse_center_us) / servo.us_per_deg for p in (servo.pulse_min_us, servo.pulse_max_us)]
        theta = sorted(np.radians((a - m.offset_deg()) / m.direction) for a in ends)
        return float(theta[0]), float(theta[1])

    def to_pulses(self, joints: list[str], q, servo: robot_data.Servo | None = None, times=None):
        """Pulses (µs, integers) for joint values ``q`` (rad, shape (..., len(joints))).

        Raises ``PulseRangeError`` naming the first joint and time out of range.
        """
        servo = servo or robot_data.load().servo
        maps = [self[j] for j in joints]
        q = _values(q, len(maps), "joint values")
        direction = np.array([m.direction for m in maps])
        offset = np.array([m.offset_deg() for m in maps])
        angle = direction * np.degrees(q) + offset
        pulses = np.rint(servo.pulse_center_us + servo.us_per_deg * angle)
        bad = (pulses < servo.pulse_min_us) | (pulses > servo.pulse_max_us) | ~np.isfinite(pulses)
        if np.any(bad):
            idx = np.argwhere(np.atleast_2d(bad))[0]
            row, col = int(idx[0]), int(idx[1])
            when = "" if times is None else f" at t = {np.asarray(times)[row]:.3f} s"
            raise PulseRangeError(joints[col], maps[col].id, float(np.atleast_2d(q)[row, col]),
                                  float(np.atleast_2d(pulses)[row, col]), servo.pulse_min_us,
                                  servo.pulse_max_us, when)
        return pulses.astype(int)

    def from_pulses(self, joints: list[str], pulses, servo: robot_data.Servo | None = None):
        """Joint values (rad) for pulses (µs): the inverse of ``to_pulses``."""
        servo = servo or robot_data.load().servo
        maps = [self[j] for j in joints]
        p = _values(pulses, len(maps), "pulses")
        direction = np.array([m.direction for m in maps])
        offset = np.array([m.offset_deg() for m in maps])
        angle = (p - servo.pulse_center_us) / servo.us_per_deg
        return np.radians((angle - offset) / direction)


def _values(values, n: int, what: str) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(f"{what} must be numbers, one per joint") from None
    if a.ndim == 0 or a.shape[-1] != n:
        raise InvalidInput(f"{what} of shape {a.shape} for {n} joints: the last axis must have one per joint")
    return a


def available() -> list[str]:
    return sorted(p.stem for p in Path(CALIBRATION_DIR).glob("*.toml"))


def load(name_or_path=None) -> Calibration:
    """A calibration by shipped name ("default", "thesis-2016") or by file path."""
    if name_or_path is None:
        name_or_path = "default"
    p = Path(str(name_or_path))
    if p.suffix != ".toml" and not p.exists():
        if str(name_or_path) not in available():
            raise ConfigError(f"unknown calibration {str(name_or_path)!r}; shipped: {', '.join(available())}, "
                              "or give a .toml file")
        p = Path(CALIBRATION_DIR) / f"{name_or_path}.toml"
    return _load(str(p))


@lru_cache(maxsize=8)
def _load(path: str) -> Calibration:
    raw = datafile.load(path)
    datafile.check_keys(path, raw, {"name", "joints"})
    entries = raw.get("joints")
    if not isinstance(entries, dict):
        raise ConfigError(f"{path}: missing the [joints] table")
    names = joints.NAMES
    datafile.check_keys(path, entries, names, "joints")
    missing = [j for j in names if j not in entries]
    if missing:
        raise ConfigError(f"{path}: no servo for {', '.join(missing)}; every joint needs id, direction, zero_deg")
    servos = []
    for j in names:
        e = datafile.table(path, entries, j, "joints")
        datafile.check_keys(path, e, {"id", "direction", "zero_deg", "trim_deg"}, f"joints.{j}")
        sid = e.get("id")
        if isinstance(sid, bool) or not isinstance(sid, int) or not 0 <= sid <= 0x7F:
            raise ConfigError(f"{path}: joints.{j}.id must be an integer 0..127, not {sid!r}")
        d = e.get("direction")
        if isinstance(d, bool) or d not in (1, -1):
            raise ConfigError(f"{path}: joints.{j}.direction must be 1 or -1, not {d!r}")
        trim = datafile.number(path, e, "trim_deg", f"joints.{j}") if "trim_deg" in e else 0.0
        zero = datafile.number(path, e, "zero_deg", f"joints.{j}")
        if not (abs(zero) <= 360 and abs(trim) <= 360):
            raise ConfigError(f"{path}: joints.{j}: zero_deg and trim_deg must be within ±360°, not {zero}, {trim}")
        servos.append(ServoMap(j, sid, d, zero, trim))
    ids = [s.id for s in servos]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ConfigError(f"{path}: servo id {dup[0]} is used by more than one joint")
    name = raw.get("name", Path(path).stem)
    if not isinstance(name, str):
        raise ConfigError(f"{path}: name must be a string, not {name!r}")
    return Calibration(name, tuple(servos), path)
