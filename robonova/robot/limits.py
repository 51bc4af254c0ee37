"""Joint limits: the servo's range through the calibration, within the mechanical range."""

from __future__ import annotations

from .. import joints
from ..errors import ModelError
from . import calibration as _cal
from . import robot_data


def joint_limits(calib=None, data=None) -> dict[str, tuple[float, float]]:
    """{joint: (lower, upper)} in rad: servo range (via ``calib``) ∩ mechanical range."""
    calib = calib if isinstance(calib, _cal.Calibration) else _cal.load(calib)
    data = data if isinstance(data, robot_data.RobotData) else robot_data.load(data)
    out = {}
    for j in joints.NAMES:
        s_lo, s_hi = calib.servo_range(j, data.servo)
        m_lo, m_hi = data.mechanical[j]
        lo, hi = max(s_lo, m_lo), min(s_hi, m_hi)
        if lo >= hi:
            raise ModelError(
                f"{j}: the servo range [{s_lo:.3f}, {s_hi:.3f}] rad of calibration {calib.name!r} "
                f"and the mechanical range [{m_lo:.3f}, {m_hi:.3f}] rad do not overlap"
            )
        out[j] = (lo, hi)
    return out
