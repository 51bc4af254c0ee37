"""The optimiser follows walks in every direction (issue 21): backward, side steps and footstep
plans, their steps' dx and dy held, the shape free (docs/optimizer.md, "Walks in every direction").

The CasADi model's task, CoM and ZMP against the numpy planner on those walks; optimised walks
that pass check and improve their objective; the bounds of a footstep plan's own step times; the
speed objective's refusal in one line."""

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from robonova import joints
from robonova.cli import main
from robonova.dynamics.zmp import com_and_zmp
from robonova.errors import ParameterError
from robonova.kinematics.backend import casadi
from robonova.planners import casadi_model as cm
from robonova.planners import collocation, optimize, params, plan, problem, reach, walk
from robonova.planners import footsteps as fs
from robonova.verdict.check import Thresholds, judge
from robonova.verdict.summary import evaluate

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "footsteps.toml"
SIDE = params.load_preset("side-left")
BACK = params.load_preset("backward")
LEGS = [joints.NAMES.index(j) for j in cm.LEG["left"] + cm.LEG["right"]]


def _shaped(p):
    """``p`` with a shape away from every bound (and a weight-shift time: the model's smooth step)."""
    return p.replace(hip_rise=0.004, body_overshoot=0.003, foot_height=0.018, foot_separation=0.055,
                     double_support_time=0.55 * p.step_time, weight_shift_time=0.45 * p.step_time, body_height=0.175)


def _walks():
    side = _shaped(SIDE)
    return {"backward": (_shaped(BACK), None), "side-left": (side, None),
            "side-right": (_shaped(params.load_preset("side-right")), None),
            "footsteps": (side, fs.load(EXAMPLE, side))}


@pytest.fixture(scope="module")
def instant_model(robot_ff):
    return cm.sample_model(robot_ff).F


@pytest.mark.parametrize("name", ["backward", "side-left", "side-right", "footsteps"])
def test_the_casadi_model_is_the_numpy_planners_walk(robot_ff, instant_model, name):
    """At every collocation instant of the walk, the graph's task (soles relative to the torso,
    their rates and accelerations, the torso and the soles relative to the support sole) equals
    the planner's ``walk.evaluate`` at that instant's table time (1e-9 m, m/s, m/s²), and the
    instant model's CoM equals Pinocchio's on the planned joints (1e-9 m); its ZMP is within
    3 mm of Pinocchio's centroidal ZMP (the links' rotational inertia it leaves out,
    docs/optimizer.md, "The model inside the solver")."""
    p, steps = _walks()[name]
    names = optimize.SHAPE
    task, fixed_names = problem.task_function(p, names)
    at = collocation.instants(p, steps)
    modelled = collocation.segments(p, steps)
    placed = (steps.closed() if steps is not None else fs.from_params(p)).place(p)
    theta = [getattr(p, n) for n in names]
    fixed = {"step_length": p.step_length, "step_time": p.step_time, "margin": 0.0, "torque_ratio": 0.8,
             "zmp_lag": optimize.ZMP_LAG, "lag_margin": -1.0, "ankle_share": problem.ANKLE_SHARE, "torque_floor": 0.0}
    fx = [fixed[n] for n in fixed_names]
    per = sum(collocation.POINTS)
    times = np.array([collocation.instant_time(p, at, k) for k in range(at.n)])
    # every modelled step is a step of the walk, the walk's steps each stand for one
    assert len(modelled) < len(placed) and at.n == per * len(modelled)
    pos = walk.evaluate(p, times, footsteps=steps)
    vel = walk.evaluate(p, times, d=1, footsteps=steps)
    acc = walk.evaluate(p, times, d=2, footsteps=steps)
    motion = plan.joint_motion(p, times, footsteps=steps)
    com_pin, zmp_pin = com_and_zmp(robot_ff, motion)
    worst_zmp = 0.0
    for k in range(at.n):
        x, xd, xdd, b, bdd, ls, rs, yaw = (np.asarray(v).ravel() for v in task(theta, fx, at.coefficients[:, k]))
        support = np.array([*placed[modelled[k // per].index].support_xy, 0.0])
        assert at.support[k] in ("double", pos.support[k])
        rel = [np.r_[t.l_sole[k] - t.base[k], t.r_sole[k] - t.base[k]] for t in (pos, vel, acc)]
        for got, want in zip((x, xd, xdd), rel):
            np.testing.assert_allclose(got, want, atol=1e-9, err_msg=f"instant {k} at t = {times[k]:.4f} s")
        np.testing.assert_allclose(b, pos.base[k] - support, atol=1e-9)
        np.testing.assert_allclose(bdd, acc.base[k], atol=1e-9)
        np.testing.assert_allclose(ls, (pos.l_sole[k] - support)[:2], atol=1e-9)
        np.testing.assert_allclose(rs, (pos.r_sole[k] - support)[:2], atol=1e-9)
        contact = at.contact[:, k]
        np.testing.assert_allclose(yaw, 0.0, atol=0)  # no turn: no yaw rate
        zmp, com, q, _, _, _ = instant_model(x, xd, xdd, b, bdd, contact, yaw)
        np.testing.assert_allclose(np.asarray(q).ravel(), motion.q[k, LEGS], atol=1e-9)
        np.testing.assert_allclose(np.asarray(com).ravel() + support, com_pin[k], atol=1e-9)
        worst_zmp = max(worst_zmp, float(np.abs(np.asarray(zmp).ravel() + support[:2] - zmp_pin[k]).max()))
    assert worst_zmp < 3e-3


def test_one_problem_serves_every_step_count_and_length():
    """The parametrized walk's modelled steps are in units of its step length: 2, 4 and 6 steps,
    3 cm or 2 cm, forward or back, are the same 4 modelled steps (one compiled problem); a side
    step is another walk, and so is every footstep plan."""
    p = params.load_preset("default")
    def motions(q):
        return [m.motion for m in collocation.segments(q)]

    ref = motions(p)
    assert len(ref) == 4
    for changed in (p.replace(steps=2), p.replace(steps=6), p.replace(step_length=0.02), BACK):
        assert motions(changed) == ref
    assert motions(SIDE) != ref
    assert len(collocation.segments(p.replace(steps=1))) == 3 and len(collocation.segments(p.replace(steps=0))) == 2


def test_the_reach_bounds_hold_a_backward_and_a_side_step_as_check_reach_does(rng):
    """``reach.reach_margins`` (the optimiser's rows) and ``reach.check_reach`` (the planner's
    refusal) agree on walks backward and sideways: |step_length|, and the stance widened by a
    side step."""
    p0 = params.load_preset("default")
    refused = 0
    for _ in range(300):
        p = p0.replace(body_height=float(rng.uniform(0.15, 0.19)))
        L, side = float(rng.uniform(-0.16, 0.16)), float(rng.uniform(-0.05, 0.05))
        q = type("P", (), {**p.as_dict(), "step_length": L, "side_step": side})()
        inside = min(reach.reach_margins(q)) > 0
        try:
            reach.check_reach(q)
            ok = True
        except ParameterError:
            ok = False
        assert inside == ok, (L, side, p.body_height)
        refused += not ok
    assert 50 < refused < 250  # the draws fall on both sides of the bound, backward and forward


@pytest.fixture(scope="module")
def optimizer(robot_ff):
    return optimize.Optimizer(robot_ff)


def _held(a, b, steps, p):
    """Both tables' soles at every step boundary (where they stand on the footholds): equal."""
    placed = (steps.closed() if steps is not None else fs.from_params(p)).place(p)
    for s in placed[1:]:
        i, j = (int(np.argmin(np.abs(t.t - s.t0))) for t in (a, b))
        np.testing.assert_allclose(a.l_sole[i], b.l_sole[j], atol=1e-9)
        np.testing.assert_allclose(a.r_sole[i], b.r_sole[j], atol=1e-9)


@pytest.mark.parametrize("name", ["backward", "side-left", "footsteps"])
def test_an_optimised_walk_in_any_direction_passes_check_and_beats_its_start(robot_ff, optimizer, name):
    """The margin objective on a walk backward, side steps and the footstep example (with the
    side-left preset's timing, as the README plans it): it converges, passes ``robonova check``
    with its defaults, its verified ZMP margin is at least the default 15 mm and 2 mm above the
    start's (the plain plan of the same walk), and its steps land where the start's do."""
    p = BACK if name == "backward" else SIDE
    steps = fs.load(EXAMPLE, p) if name == "footsteps" else None
    r = optimizer.solve(p, footsteps=steps, warm=False)
    start = plan.plan(p, robot_ff, footsteps=steps)
    assert r.success and judge(evaluate(robot_ff, r.table), Thresholds()).ok
    assert r.verified.min_zmp_margin.value >= optimize.ZMP_MARGIN
    assert r.verified.min_zmp_margin.value > start.summary.min_zmp_margin.value + 0.002
    assert r.table.duration == pytest.approx(start.duration, abs=1e-9)
    _held(r.table, start, steps, p)
    if steps is not None:
        assert r.table.meta["footsteps"]["steps"] == steps.as_list()
    assert r.params.step_length == p.step_length and r.params.side_step == p.side_step


def _effort(table, ev) -> float:
    """The verified torque effort: the mean squared torque ratio of the ten leg joints over the samples."""
    return float(np.mean((ev.torque.tau[:, LEGS] / ev.torque.stall) ** 2))


def test_the_effort_objective_lowers_a_side_walks_torque_effort(robot_ff, optimizer):
    """The effort objective on side steps: it converges, passes check, keeps the 15 mm floor,
    and lowers the torque effort (Pinocchio's torques on the final table) by at least 5 % from
    the start's plain plan."""
    r = optimizer.solve(SIDE, "effort", warm=False)
    start, ev0 = plan.plan_evaluated(SIDE, robot_ff)
    assert r.success and judge(evaluate(robot_ff, r.table), Thresholds()).ok
    assert r.verified.min_zmp_margin.value >= optimize.ZMP_MARGIN
    assert _effort(r.table, r.evaluation) < 0.95 * _effort(start, ev0)


def test_a_plans_own_step_times_bound_the_timing_it_shares(robot_ff, optimizer):
    """A step with its own, shorter step time (0.8 s of a 1.2 s walk): the weight-shift and
    double-support times the solver frees hold for it too (t_w <= 0.5 t_p, t_ds <= 0.8 t_p and
    0.15 s of single support, of each step time they are used with), so the result is inside
    the planner's bounds (``footsteps.validate``: t_w <= t_p / 2) and verified."""
    box = optimizer._boxes(SIDE, SIDE.step_time, ((0.8, True),))
    assert box["weight_shift_time"] == pytest.approx((0.12, 0.4))
    assert box["double_support_time"] == pytest.approx((0.06, 0.64))
    assert optimizer._boxes(SIDE, SIDE.step_time, ((0.8, False),))["double_support_time"] == pytest.approx((0.06, 0.96))
    steps = fs.FootstepPlan((fs.Step(0.02), fs.Step(0.02, step_time=0.8), fs.Step(0.02)), "left")
    p = SIDE.replace(double_support_time=0.6)
    r = optimizer.solve(p, footsteps=steps, zmp_margin=0.005, warm=False)  # the reference start's t_w = 0.6 s is over 0.4 s
    assert r.success and r.params.weight_shift_time <= 0.4 + 1e-9
    assert r.params.step_time - r.params.double_support_time >= 0.15 - 1e-9
    fs.validate(steps, r.params)  # the planner's own bounds
    # the solver's own rows hold them (not only the clipping of its point afterwards): a row is
    # 0.4 s - t_w and one 0.8 s - 0.15 s - t_ds
    prob = optimizer._build(p, "margin", steps)
    values = dict(r.found.values)
    fixed = {"steps": p.steps, "zmp_margin": -1.0, "torque_ratio": 0.77, "zmp_lag": optimize.ZMP_LAG,
             "ankle_share": problem.ANKLE_SHARE, "lag_margin": -1.0, "torque_floor": 0.0,
             **{n: getattr(p, n) for n in problem.TIMING}, **{f"ref_{n}": values[n] for n in prob.names}}
    P = [fixed[n] for n in prob.par_names]

    def rows(**change):
        x = [{**values, **change}[n] for n in prob.names] + [0.0]
        return np.asarray(prob.nlp(x, P)[1]).ravel()

    for name, bound in (("weight_shift_time", 0.4), ("double_support_time", 0.8 - 0.15)):
        below, above = rows(**{name: bound - 0.01}), rows(**{name: bound + 0.01})
        assert np.any((np.abs(below - 0.01) < 1e-9) & (np.abs(above + 0.01) < 1e-9)), name


@pytest.mark.parametrize("args, why", [
    (["--preset", "backward"], "a walk backward"),
    (["--preset", "side-right"], "side steps"),
    (["--preset", "side-left", "--footsteps", str(EXAMPLE)], "a footstep plan"),
])
def test_the_speed_objective_refuses_held_steps_in_one_line(tmp_path, capsys, monkeypatch, args, why):
    monkeypatch.chdir(tmp_path)
    assert main(["plan", *args, "--optimize", "--objective", "speed", "-o", "w.csv"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert f"margin or effort for {why}" in err and "speed frees step_length" in err
    assert not (tmp_path / "w.csv").exists() and not (tmp_path / "w.json").exists()


def test_plan_optimize_of_the_footstep_example(tmp_path, capsys, monkeypatch):
    """The CLI's --footsteps --optimize: a verified table of the plan (its steps in the sidecar,
    the optimiser's block), which ``robonova check`` passes."""
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "--preset", "side-left", "--footsteps", str(EXAMPLE), "--optimize", "--objective", "margin",
                 "-o", "f.csv"]) == 0
    err = capsys.readouterr().err
    assert "optimized (margin): Solve_Succeeded" in err and "warning" not in err
    meta = json.loads((tmp_path / "f.json").read_text())
    assert meta["planner"] == "optimized" and len(meta["footsteps"]["steps"]) == 11
    assert meta["optimizer"]["verified"]["zmp_margin"] >= optimize.ZMP_MARGIN
    assert main(["check", "f.csv"]) == 0


def test_the_casadi_step_equals_the_numpy_step():
    """``walk.relative_step`` on CasADi symbols (the timing, the geometry and tau symbolic) is its
    numpy self, to 1e-12, for every derivative."""
    tau, sig = ca.SX.sym("tau"), ca.SX.sym("sig")
    start, land = ca.SX.sym("start", 2), ca.SX.sym("land", 2)
    tp, tds, tw = ca.SX.sym("tp"), ca.SX.sym("tds"), ca.SX.sym("tw")
    p = cm.SymbolicParams(SIDE, step_time=tp, double_support_time=tds, weight_shift_time=tw)
    pn = SIDE.replace(step_time=1.4, double_support_time=0.7, weight_shift_time=0.5, sample_period=0.05)
    taus = np.linspace(0.0, 1.4, 29)
    for d in (0, 1, 2):
        body, swing = walk.relative_step(tau, sig, p, (start[0], start[1]), (land[0], land[1]), d, casadi())
        f = ca.Function("step", [tau, sig, start, land, tp, tds, tw], [body, swing])
        for s, a, b in ((1.0, (-0.03, -0.056), (0.02, -0.096)), (-1.0, (0.0, 0.096), (-0.03, 0.056))):
            b_np, s_np = walk.relative_step(taus, s, pn, a, b, d)
            for j, tt in enumerate(taus):
                got_b, got_s = f(tt, s, a, b, 1.4, 0.7, 0.5)
                np.testing.assert_allclose(np.asarray(got_b).ravel(), b_np[:, j], atol=1e-12)
                np.testing.assert_allclose(np.asarray(got_s).ravel(), s_np[:, j], atol=1e-12)


def test_a_margin_walk_that_no_point_makes_feasible_names_what_stops_it(tmp_path, capsys, monkeypatch):
    """The footstep example with the default preset's timing (t_p 1 s, t_ds 0.6 s): its side steps
    need more of the stance hip roll's torque than the servo has. The margin objective's margin has
    no floor, so the ZMP cannot be what is infeasible: the one line names the torque, and nothing
    is written."""
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "--footsteps", str(EXAMPLE), "--optimize", "-o", "f.csv"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "the torque a servo has is the blocking constraint (l_hip_roll" in err and "ZMP" not in err
    assert not (tmp_path / "f.csv").exists()


def test_the_lagged_zmp_rows_are_the_motion_zmp_lag_earlier(robot_ff):
    """The servo-lag-aware rows (``Optimizer(lag_margin=...)``) of a side walk: with zmp_lag = 0
    and lag_margin = the margin they are the single-support instants' own ZMP rows (1e-12), and
    with zmp_lag = 0.05 s they differ (the motion earlier)."""
    p = _shaped(SIDE.replace(steps=0))
    names = optimize.SHAPE
    graph = problem.build(robot_ff, cm.sample_model(robot_ff).F, robot_ff.servo, {s: robot_ff.sole_rectangle(s) for s in
                          ("left", "right")}, 0.035, p, names, compile=False, lagged=True)
    theta = [getattr(p, n) for n in names]

    def rows(lag):
        fixed = {"step_length": p.step_length, "step_time": p.step_time, "margin": 0.004, "torque_ratio": 0.8,
                 "zmp_lag": lag, "lag_margin": 0.004, "ankle_share": problem.ANKLE_SHARE, "torque_floor": 0.0}
        out = graph.G(theta, [fixed[n] for n in graph.fixed_names])
        return np.asarray(out[0]).ravel(), np.asarray(out[7]).ravel()

    zmp, lag = rows(0.0)
    single = sorted(set(graph.lag_instant))
    assert len(single) == sum(s != "double" for s in graph.instants.support) > 0
    for k in single:
        np.testing.assert_allclose(lag[graph.lag_instant == k], zmp[graph.zmp_instant == k], atol=1e-12)
    assert np.abs(rows(0.05)[1] - lag).max() > 1e-3
