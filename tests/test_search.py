"""robonova.sweeps.search: which optimised walk the simulator lets through (docs/optimizer.md)."""

from __future__ import annotations

from robonova.planners import params
from robonova.sweeps import search

P = params.load_preset("default")


def candidate(speed, **kw):
    base = dict(params=P, speed=speed, check_ok=True, nominal_walked=True, nominal_flat=True, runs=10, walked=1.0,
                flat=0.5)
    return search.Candidate(search.Setting(), **{**base, **kw})


def test_the_fastest_walk_that_passes_every_verdict_is_kept():
    slow, fast = candidate(0.04), candidate(0.05)
    rejected = [candidate(0.09, check_ok=False), candidate(0.08, walked=0.9), candidate(0.07, nominal_flat=False),
                candidate(0.065, nominal_walked=False), candidate(0.1, params=None, error="no walk")]
    assert search.fastest([slow, *rejected, fast]) is fast
    assert search.fastest(rejected) is None
    # the walked share is judged against its floor, the flat share against its own
    assert candidate(0.05, walked=0.95).passes(0.95) and not candidate(0.05, walked=0.94).passes(0.95)
    assert not candidate(0.05, flat=0.3).passes(0.95, min_flat=0.41) and candidate(0.05, flat=0.41).passes(0.95, 0.41)


def test_a_setting_and_a_candidate_read_in_one_line():
    s = search.Setting(zmp_margin=0.005, ankle_share=1.1)
    assert str(s) == "ZMP floor 5 mm, torque 0.80, ankles 1.10, lagged ZMP off, clearance 10 mm"
    d = candidate(0.05).as_dict()
    assert d["params"]["step_length"] == P.step_length and d["setting"]["ankle_share"] == 0.9


def test_a_candidate_is_simulated_with_the_data_of_the_robot_it_was_optimised_for(monkeypatch):
    # the robot's servo and bus figures (robot data, --robot-data) reach the simulator, not the shipped ones
    from types import SimpleNamespace

    import robonova
    from robonova.planners import plan

    robot = robonova.load(free_flyer=True)
    p = params.load_preset("default").replace(steps=1)
    table, ev = plan.plan_evaluated(p, robot)
    result = SimpleNamespace(table=table, evaluation=ev, verified=table.summary, params=p)
    seen = []

    def simulated(table, **kw):
        seen.append(kw.get("robot_data"))
        return SimpleNamespace(walked=False, feet_flat=False)

    monkeypatch.setattr(search, "simulate", simulated)
    opt = SimpleNamespace(solve=lambda *a, **kw: result)
    c = search.evaluate(p, robot, search.Setting(), runs=0, optimizer=opt)
    assert c.params == p and not c.nominal_walked
    assert len(seen) == 1 and seen[0] is robot.robot_data
