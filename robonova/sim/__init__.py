"""A MuJoCo simulator: the independent judge of a gait table.

``simulate(table)`` plays a table on a simulated Robonova-I as ``robonova send`` streams
it (or ``ideal=True``: its rows themselves) and judges the run (``RunResult``: walked?
feet flat? tilt, distance, slip, clamp share, CoP vs the planned ZMP). ``robust.run_many``
repeats it over drawn friction, contact, mass, servo gain, voltage and latency. The model
(``model.SimParams``), the player (``play``) and the verdict (``metrics``) are documented
in their modules and in docs/simulation.md.
"""

from __future__ import annotations

from ..errors import InvalidInput
from ..table import GaitTable
from . import metrics, play
from .metrics import Criteria, RunResult
from .model import SimParams, build


def simulate(table, params: SimParams | None = None, calib=None, ideal: bool = False, targets=None,
             urdf_text: str | None = None, servo=None, criteria: Criteria | None = None,
             return_trace: bool = False, robot_data=None):
    """Simulate ``table`` once: its ``RunResult`` (and the ``play.Trace`` with ``return_trace``).
    ``robot_data``: the servo and bus figures (a ``RobotData`` or a path; default the shipped)."""

    if not isinstance(table, GaitTable):
        raise InvalidInput(f"table must be a GaitTable (robonova.table.read), not {type(table).__name__}")
    if params is not None and not isinstance(params, SimParams):
        raise InvalidInput(f"params must be SimParams (or None: the defaults), not {type(params).__name__}")

    sm = build(urdf_text, params or SimParams(), servo, robot_data)
    trace = play.run(table, calib, sm.params, targets=targets, ideal=ideal, sim_model=sm)
    result = metrics.judge_run(trace, table, metrics.sole_rectangles(sm), sm.mass, criteria)
    return (result, trace) if return_trace else result


__all__ = ["Criteria", "RunResult", "SimParams", "simulate"]
