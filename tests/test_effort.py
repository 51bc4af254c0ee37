"""``--objective effort`` is the torque effort: the mean squared torque ratio (tau / stall)^2
of the ten leg joints over the instants, and its help and documentation say so."""

from pathlib import Path

import numpy as np
import pytest

from robonova.cli import build_parser
from robonova.planners import problem
from robonova.robot import robot_data

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_the_effort_row_is_the_sum_of_squared_torque_ratios(rng):
    servo = robot_data.load().servo
    lo, hi = -np.ones(10), np.ones(10)
    f = problem.slack_function(lo, hi, 0.035, 6.0, servo)
    for _ in range(5):
        q, qd, tau = rng.uniform(-1, 1, 10), rng.uniform(-3, 3, 10), rng.uniform(-0.7, 0.7, 10)
        c6, contact = rng.uniform(-1, 1, 2), np.array([1.0, 0.0])
        rows = np.asarray(f(q, qd, c6, tau, contact, 0.8, problem.ANKLE_SHARE, 0.0)).ravel()
        assert rows[-1] == pytest.approx(np.sum((tau / servo.stall_torque()) ** 2), rel=1e-12)
        # and it does not depend on the speeds (it is not the old least-joint-speed objective)
        rows2 = np.asarray(f(q, 2 * qd, c6, tau, contact, 0.8, problem.ANKLE_SHARE, 0.0)).ravel()
        assert rows2[-1] == pytest.approx(rows[-1], rel=1e-12)


def test_help_and_docs_call_it_torque_effort():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    plan = sub.choices["plan"]
    objective = next(a for a in plan._actions if a.dest == "objective")
    assert "effort: the least torque effort, the mean squared torque ratio (tau / stall torque)^2" in objective.help
    text = " ".join((DOCS / "optimizer.md").read_text(encoding="utf-8").split())
    assert "**effort**: the least torque effort, the mean squared torque ratio" in text
    assert "least joint speed" not in text
