"""Property of the gate (issue 20): its verdict depends only on what the table commands and on the
base it is commanded from. Random edits of a planned table's zmp, phase and sole columns never turn
a refusal into a pass; random edits of its target columns away from the servo model's are refused."""

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robonova.errors import UnsafeTable
from robonova.planners import params, plan
from robonova.robot import load
from robonova.servo import gate
from robonova.verdict.check import Thresholds, judge
from robonova.verdict.summary import evaluate

ROBOT = load(free_flyer=True)
TH = Thresholds()
SETTINGS = settings(max_examples=25, deadline=None, derandomize=True,  # seeded: the same examples every run
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

#: a walk the gate passes, and one it refuses (its ZMP leaves the margin: plan --double-support-time 0.2)
PASSING = plan.plan(params.load_preset("default").replace(steps=0, step_time=0.8, double_support_time=0.48,
                                                         step_length=0.02), ROBOT)
REFUSED = plan.plan(params.load_preset("default").replace(double_support_time=0.2), ROBOT)


def verdict(table) -> str | None:
    """None when the gate's balance judge passes the table, else the check that refused it."""
    try:
        gate.check_balance(ROBOT, table, TH)
    except UnsafeTable as e:
        return e.check + ": " + str(e)
    return None


def test_the_two_walks_are_what_the_property_needs():
    assert verdict(PASSING) is None
    assert "the ZMP is" in verdict(REFUSED)


def rows(n):
    return st.lists(st.integers(0, n - 1), min_size=1, max_size=n, unique=True)


@st.composite
def column_edits(draw, table):
    """A copy of ``table`` with random rows of its zmp, phase or sole columns rewritten."""
    n = len(table)
    zmp, phase = table.zmp.copy(), table.phase.copy()
    soles = {"l_sole": table.l_sole.copy(), "r_sole": table.r_sole.copy()}
    for what in draw(st.lists(st.sampled_from(["zmp", "phase", "l_sole", "r_sole"]), min_size=1, unique=True)):
        idx = draw(rows(n))
        if what == "phase":
            phase[idx] = draw(st.sampled_from(["double", "left", "right"]))
        elif what == "zmp":
            zmp[idx] = draw(st.sampled_from([0.0, 1.0])) * zmp[idx] + \
                np.array(draw(st.tuples(*[st.floats(-0.1, 0.1)] * 2)))
        else:
            d = np.array(draw(st.tuples(*[st.floats(-0.05, 0.05)] * 3)))
            soles[what][idx] += d
    return replace(table, zmp=zmp, phase=phase, **soles)


@pytest.mark.parametrize("table", [PASSING, REFUSED], ids=["passing", "refused"])
@SETTINGS
@given(data=st.data())
def test_column_edits_never_turn_a_refusal_into_a_pass(table, data):
    before = verdict(table)
    after = verdict(data.draw(column_edits(table)))
    if before is not None:
        assert after is not None
    # the verdict does not read them: only the FK test (the sole columns against the joints) may differ
    if after != before:
        assert after is not None and "from the sole columns" in after, (before, after)


@SETTINGS
@given(data=st.data())
def test_target_edits_away_from_the_servo_model_are_refused(data):
    n = len(PASSING)
    tg = PASSING.targets.copy()
    j = data.draw(st.integers(0, 17))
    idx = data.draw(rows(n))
    size = data.draw(st.floats(1.01, 60.0)) * gate.RESAMPLE_TOLERANCE * data.draw(st.sampled_from([-1.0, 1.0]))
    tg[idx, j] += size
    out = verdict(replace(PASSING, targets=tg))
    assert out is not None and out.startswith("balance: "), out


@settings(max_examples=10, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_the_judged_figures_never_read_the_columns(data):
    # the figures the balance is judged on are the same, bit for bit, whatever the columns say
    ev0 = evaluate(ROBOT, REFUSED)
    ev = evaluate(ROBOT, data.draw(column_edits(REFUSED)))
    assert np.array_equal(ev.zmp_margin, ev0.zmp_margin, equal_nan=True)
    assert np.array_equal(ev.unsupported, ev0.unsupported)
    assert np.array_equal(ev.torque.tau, ev0.torque.tau) and np.array_equal(ev.torque.ratio, ev0.torque.ratio)
    assert {f.check for f in judge(ev, TH).failures} - {"fk"} == {f.check for f in judge(ev0, TH).failures}
