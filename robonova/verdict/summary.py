"""What a gait table is worth, as the planner records it in its sidecar: the one ``Report``
(``robonova.verdict.report``) judged against ``robonova check``'s default thresholds. The names
below are those the package's modules and users import from here.
"""

from __future__ import annotations

from .check import Thresholds, judge
from .evaluation import MOVING, Evaluation, bus_capacity, evaluate, sole_fk_error, torque_peak
from .report import BusFit, Extreme, JointExtreme, LimbExtreme, Report, SpeedPeak, Summary, TorquePeak

__all__ = ["MOVING", "BusFit", "Evaluation", "Extreme", "JointExtreme", "LimbExtreme", "Report", "SpeedPeak",
           "Summary", "TorquePeak", "bus_capacity", "evaluate", "sole_fk_error", "summarize", "torque_peak"]


def summarize(ev: Evaluation, duration: float, distance: float | None = None, steps: int | None = None) -> Report:
    """The table's ``Report`` against ``robonova check``'s defaults, as its sidecar stores it."""
    return judge(ev, Thresholds(), duration, distance, steps)
