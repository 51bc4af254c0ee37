"""The optimiser's results: inside the planner's bounds or refused in one line, the
verify-and-tighten loop, the active constraints (docs/optimizer.md)."""

from __future__ import annotations

import re

import pytest

from robonova.cli import main
from robonova.planners import optimize, params, problem

DEFAULT = params.load_preset("default")


def test_tightening_never_loosens_the_solvers_bounds():
    floor, ratio = optimize.tightened(0.0155, 0.77, short_zmp=0.002, over=0.03)
    assert floor == pytest.approx(0.0155 + 0.002 + optimize.VERIFY_BUFFER, abs=1e-12)
    assert ratio == pytest.approx(0.77 - 0.03 - 0.01, abs=1e-12)
    # only what is short moves, and never looser
    floor, ratio = optimize.tightened(0.0155, 0.77, short_zmp=-0.004, over=0.02)
    assert floor == 0.0155 and ratio == pytest.approx(0.77 - 0.02 - 0.01, abs=1e-12)
    floor, ratio = optimize.tightened(0.0155, 0.77, short_zmp=0.001, over=-0.1)
    assert floor == pytest.approx(0.0155 + 0.001 + optimize.VERIFY_BUFFER, abs=1e-12) and ratio == 0.77


def test_a_table_over_the_torque_ratio_is_re_solved_tighter(robot_ff, monkeypatch):
    """The verification finds the table over the requested torque ratio (the solver's own ratio
    set above it here); the re-solves tighten the solver's torque ratio until the verified table
    holds it. Fails if the tightening loosens the bound instead."""
    monkeypatch.setattr(optimize, "TORQUE_BUFFER", -0.04)  # the solver allowed 0.74 for a request of 0.7
    opt = optimize.Optimizer(robot_ff, max_torque_ratio=0.7)
    ratios = []
    once = opt._solve_once

    def spy(prob, p0, start, guess, zmp_floor, ratio, *args):
        ratios.append(ratio)
        return once(prob, p0, start, guess, zmp_floor, ratio, *args)

    monkeypatch.setattr(opt, "_solve_once", spy)
    r = opt.solve(DEFAULT.replace(steps=2), warm=False)
    assert r.tightened >= 1 and r.table.meta["optimizer"]["tightened"] == r.tightened
    assert r.verified.peak_torque_ratio.value <= 0.7
    assert ratios[0] == pytest.approx(0.74, abs=1e-12)
    assert any(b < a for a, b in zip(ratios, ratios[1:]))  # a re-solve, tighter than the solve before it
    assert all(b <= a for a, b in zip(ratios, ratios[1:]) if b != pytest.approx(0.74))


def test_a_failed_re_solve_gives_back_the_verified_result_it_tightened(robot_ff, monkeypatch):
    """The table over the requested torque ratio (as above) is re-solved tighter; a re-solve that
    fails gives back the verified result it was tightening (converged, its shortfall said by the
    verification), not the failed re-solve's point. Fails if the failed re-solve is returned."""
    from dataclasses import replace

    monkeypatch.setattr(optimize, "TORQUE_BUFFER", -0.04)  # the solver allowed 0.74 for a request of 0.7
    opt = optimize.Optimizer(robot_ff, max_torque_ratio=0.7)
    once = opt._solve_once
    resolves = []

    def failing_resolves(prob, p0, start, guess, *args):
        a = once(prob, p0, start, guess, *args)
        if guess is None:
            return a
        resolves.append(a)
        return replace(a, ok=False, status="Maximum_Iterations_Exceeded")

    monkeypatch.setattr(opt, "_solve_once", failing_resolves)
    r = opt.solve(DEFAULT.replace(steps=2), warm=False, keep_best=True)
    assert resolves  # the verification did find the table over the ratio
    assert r.success and r.status == "Solve_Succeeded" and r.tightened == 0
    assert r.verified.peak_torque_ratio.ratio > 0.7
    with pytest.raises(optimize.OptimizationError, match="verification failed: .* of the torque its servo has"):
        opt.solve(DEFAULT.replace(steps=2), warm=False)


def test_a_point_outside_the_planners_bounds_is_refused_in_one_line(tmp_path, capsys, monkeypatch):
    """issue 23: at step length 0.07 the margin objective's point would rise above the straight
    leg; the optimiser says so, formatted, and writes nothing."""
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "--step-length", "0.07", "--optimize", "-o", "w.csv"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and ("no feasible margin walk for step_length 70.0 mm" in err
                                           or "no margin walk found" in err)
    assert "Traceback" not in err and not re.search(r"\d\.\d{6,}", err)  # every number formatted
    assert not (tmp_path / "w.csv").exists()


def test_active_constraints_name_the_joint_and_the_time(robot_ff):
    r = optimize.Optimizer(robot_ff).solve(DEFAULT.replace(steps=6), objective="speed", warm=False)
    # the speed objective's floor is check's 5 mm (docs/optimizer.md, "Fast walks judged by the
    # simulator"): faster than the 4.27 cm/s of the old 15 mm floor, and still inside check's figures
    assert optimize.default_zmp_margin("speed") == 0.005 and optimize.default_zmp_margin("margin") == 0.015
    v = r.verified
    assert r.params.distance / r.params.duration > 0.045
    assert v.min_zmp_margin.value >= 0.005 and v.peak_torque_ratio.value <= 0.8
    timed = [a for a in r.active if a.t is not None]
    assert timed and all(0 <= a.t <= r.table.duration for a in timed)
    assert any(a.name == "torque" and a.joint in problem.LEG["left"] + problem.LEG["right"] for a in timed)
    meta = r.table.meta["optimizer"]["active_constraints"]
    assert meta == [a.as_dict() for a in r.active] and {"name", "joint", "t"} <= set(meta[0])


def test_a_solver_point_past_the_legs_reach_is_never_planned(robot_ff):
    """The point of issue 23 (body_height at its 0.19 m bound, hip_rise 6.7 mm: the torso above
    the straight leg): ``Infeasible``, one formatted line naming the bound, instead of the
    planner's error; a point inside the bounds is planned."""
    opt = optimize.Optimizer(robot_ff)
    p0 = DEFAULT.replace(step_length=0.07)
    values = {"body_height": 0.19, "hip_rise": 0.006723907557041737, "foot_height": 0.01, "foot_separation": 0.05,
              "body_overshoot": 0.0, "double_support_time": 0.6, "weight_shift_time": 0.5}
    attempt = optimize.Attempt(False, "Maximum_Iterations_Exceeded", 200, 1.0,
                               optimize.Point(values, 0.0, None, 0.0), {})  # type: ignore[arg-type]
    with pytest.raises(optimize.Infeasible) as e:
        opt._plan(p0, values, attempt)
    assert "body_height 0.19 must be < 0.1896 m" in e.value.reason and "hip_rise 0.0067 m" in e.value.reason
    assert "bound body_height = 0.19" in e.value.reason and "\n" not in e.value.reason
    params_, table, _ = opt._plan(DEFAULT, {**values, "hip_rise": 0.0, "body_height": 0.18}, attempt)
    assert params_.body_height == 0.18 and table.summary is not None
