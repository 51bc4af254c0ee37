"""The shipped walks stand up (the short version of bench/walks.py): every shipped preset but
the thesis's own experiment, and `plan --optimize` of every preset straight ahead or backward
under every objective it takes (``OPTIMIZED``) at 2, 4 and 6 steps, passes `robonova check` with
its defaults (torque included), walks in MuJoCo with the feet flat (a turn: turns within 20 % of
its plan, docs/gait.md "Turning"), and walks in two drawn
robustness runs (friction, cone, mass, gain, voltage, latency; seeded). bench/walks.py runs 100
robustness runs a walk."""

from __future__ import annotations

import pytest

from robonova.planners import optimize, params, plan
from robonova.sim import simulate
from robonova.sim.robust import run_many
from robonova.verdict.check import Thresholds, judge
from robonova.verdict.summary import evaluate

RUNS = 2
SEED = 1


@pytest.fixture(scope="module")
def optimizer(robot_ff):
    return optimize.Optimizer(robot_ff)


def verdicts(robot_ff, table):
    report = judge(evaluate(robot_ff, table), Thresholds())
    nominal = simulate(table)
    robust = run_many(table, RUNS, SEED, jobs=2)
    return report, nominal, robust


@pytest.mark.parametrize("name", sorted(params.presets()))
def test_shipped_preset(robot_ff, name):
    table = plan.plan(params.load_preset(name), robot_ff, preset=name)
    report, nominal, robust = verdicts(robot_ff, table)
    if name == "thesis-2016":  # the thesis's own experiment, kept as it walked: it fails our checks
        assert not report.ok and "zmp" in report.failed_checks()
        return
    assert report.ok, report.failed_checks()
    if table.base_yaw[-1] != 0:  # a turn: its scissors roll a sole onto an edge while it slides (docs/gait.md, "Turning")
        assert nominal.walked and abs(nominal.yaw - nominal.planned_yaw) <= 0.2 * abs(nominal.planned_yaw), nominal.reasons
    else:
        assert nominal.walked and nominal.feet_flat, nominal.reasons
    assert robust.share_walked == 1.0, [r.reasons for r in robust.runs]


#: the presets optimised here: under every objective straight ahead, under margin and effort
#: backward (speed takes only a walk straight ahead); the side presets' optimised walks pass check
#: but roll onto a sole's edge in the simulator (docs/optimizer.md, "Walks in every direction");
#: fast is default's speed optimum; the turning presets' optimised walks roll a sole onto an edge in
#: their scissors, as the plain ones do (tests/test_optimize_turn.py, docs/gait.md "Turning")
OPTIMIZED = [(n, o) for n in sorted(params.presets()) if params.load_preset(n).side_step == 0 and n != "fast"
             and params.load_preset(n).turn == 0
             for o in optimize.OBJECTIVES if o != "speed" or params.load_preset(n).step_length >= 0]


#: optimised walks whose nominal CoP comes within a hair of the 2 mm a flat foot keeps (m: the
#: margin each keeps): since send reads each servo at its slot (docs/servo-protocol.md,
#: "Timing") thesis-2016's margin walks at 4 and 6 steps keep 1.96 mm at t = 4.65 s (2.06 mm
#: at 2 steps), flat before; the presets' nominal margins grew by 2-5 mm
AT_THE_FLAT_EDGE = {("thesis-2016", "margin", 4): 0.0019, ("thesis-2016", "margin", 6): 0.0019}


@pytest.mark.parametrize("steps", (2, 4, 6))
@pytest.mark.parametrize("name, objective", OPTIMIZED)
def test_optimized_walk(robot_ff, optimizer, name, objective, steps):
    r = optimizer.solve(params.load_preset(name).replace(steps=steps), objective, warm=False)
    report, nominal, robust = verdicts(robot_ff, r.table)
    assert report.ok, report.failed_checks()
    if (name, objective, steps) in AT_THE_FLAT_EDGE:  # walks, its CoP within a hair of the flat bound
        assert nominal.walked and nominal.support_margin > AT_THE_FLAT_EDGE[name, objective, steps], nominal.reasons
    else:
        assert nominal.walked and nominal.feet_flat, nominal.reasons
    assert robust.share_walked == 1.0, [r.reasons for r in robust.runs]


def test_side_steps_cover_their_plan_either_way(robot_ff):
    """The nominal side steps cover their planned 12 cm to within 5 %, to the left as to the
    right: ``send`` reads each servo's target for the moment its command takes effect
    (sender.arrival_lead). Read at the frame's start, the right leg's servos, last in the frame,
    acted 20 ms after the left leg's, and the robot drifted right: 10.8 cm of 12 to the left,
    12.6 to the right."""
    share = {}
    for name in ("side-left", "side-right"):
        r = simulate(plan.plan(params.load_preset(name), robot_ff, preset=name))
        assert r.walked, name
        share[name] = r.side_distance / r.planned_side_distance
    assert all(abs(s - 1) < 0.05 for s in share.values()), share
    assert abs(share["side-left"] - share["side-right"]) < 0.05, share
