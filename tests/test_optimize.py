"""The CasADi optimiser: its graph against numpy and Pinocchio, gradients, verified results."""

import json

import casadi as ca
import numpy as np
import pytest

from robonova import ik
from robonova.cli import main
from robonova.kinematics.backend import casadi
from robonova.planners import casadi_model as cm
from robonova.planners import optimize, params, problem, walk

THESIS = params.load_preset("thesis-2016").replace(steps=4)


@pytest.fixture(scope="module")
def optimizer(robot_ff):
    return optimize.Optimizer(robot_ff)


@pytest.fixture(scope="module")
def thesis_result(optimizer):
    return optimizer.solve(THESIS)


def test_instant_model_equals_numpy_ik_and_pinocchio_com(robot_ff, rng):
    F = cm.sample_model(robot_ff).F
    for _ in range(10):
        xl = np.array([0.0, 0.03, -0.17]) + rng.uniform(-0.02, 0.02, 3)
        xr = np.array([0.0, -0.03, -0.17]) + rng.uniform(-0.02, 0.02, 3)
        base = rng.uniform(-0.1, 0.1, 3) + [0, 0, 0.17]
        zmp, com, q, qd, c6, _ = F(np.r_[xl, xr], np.zeros(6), np.zeros(6), base, np.zeros(3), [1, 1], [0, 0])
        q_np = np.r_[ik.leg_ik("left", xl), ik.leg_ik("right", xr)]
        np.testing.assert_allclose(np.array(q).ravel(), q_np, atol=1e-12)
        full = np.zeros(18)
        full[8:] = q_np
        np.testing.assert_allclose(np.array(com).ravel(), robot_ff.com(full, base), atol=1e-12)
        np.testing.assert_allclose(np.array(zmp).ravel(), robot_ff.com(full, base)[:2], atol=1e-12)  # at rest


def test_instant_model_rates_and_zmp_against_pinocchio(robot_ff):
    """Along the walk, away from phase knots: joint rates as the planner's differences; the
    point-mass ZMP within 3 mm of Pinocchio's full centroidal ZMP (the solver leaves out the
    links' own rotational inertia), and equal to it for the translational part."""
    from robonova.dynamics.zmp import com_and_zmp
    from robonova.planners import plan

    p = THESIS.replace(steps=1)
    F = cm.sample_model(robot_ff).F
    t = np.arange(0.0123, p.duration - 0.05, 0.0731)
    task = plan.joint_motion(p, t)
    q, dq = task.q, task.dq
    com_pin, zmp_pin = com_and_zmp(robot_ff, task)
    vel, acc = walk.evaluate(p, t, d=1), walk.evaluate(p, t, d=2)
    worst = 0.0
    for i in range(len(t)):
        x = np.r_[task.l_sole[i] - task.base[i], task.r_sole[i] - task.base[i]]
        xd = np.r_[vel.l_sole[i] - vel.base[i], vel.r_sole[i] - vel.base[i]]
        xdd = np.r_[acc.l_sole[i] - acc.base[i], acc.r_sole[i] - acc.base[i]]
        zmp, com, qq, qd, _, _ = F(x, xd, xdd, task.base[i], acc.base[i], [1, 1], [0, 0])
        np.testing.assert_allclose(np.array(qq).ravel(), q[i, 8:], atol=1e-12)
        np.testing.assert_allclose(np.array(qd).ravel(), dq[i, 8:], atol=1e-5)
        np.testing.assert_allclose(np.array(com).ravel(), com_pin[i], atol=1e-12)
        worst = max(worst, float(np.abs(np.array(zmp).ravel() - zmp_pin[i]).max()))
    assert 1e-6 < worst < 3e-3  # the rotational-inertia term: present, and small


def test_casadi_walk_equals_numpy_walk():
    names = ("double_support_time", "weight_shift_time", "body_height")
    sym = {n: ca.SX.sym(n) for n in names}
    p = cm.SymbolicParams(THESIS, **sym)
    tau, kind, sig = ca.SX.sym("tau"), ca.SX.sym("kind"), ca.SX.sym("sig")
    for d in (0, 1, 2):
        body, swing = walk.relative(tau, kind, sig, p, d, casadi())
        f = ca.Function("rel", [tau, kind, sig, *sym.values()], [body, swing])
        vals = dict(double_support_time=0.3, weight_shift_time=0.35, body_height=0.165)
        pn = THESIS.replace(**vals)
        for k in (walk.START, walk.FULL, walk.END):
            for s in (1.0, -1.0):
                taus = np.linspace(0.0, 1.0, 23)
                b_np, s_np = walk.relative(taus, np.full(23, k), np.full(23, s), pn, d)
                for j, tt in enumerate(taus):
                    b, sw = f(tt, k, s, *vals.values())
                    np.testing.assert_allclose(np.array(b).ravel(), b_np[j], atol=1e-12)
                    np.testing.assert_allclose(np.array(sw).ravel(), s_np[j], atol=1e-12)


def test_gradients_against_finite_differences(optimizer):
    names = optimize.SHAPE
    graph = optimizer._graph(THESIS, names)
    G, fixed = graph.G, graph.fixed_names
    th = ca.MX.sym("th", len(names))
    fx = ca.MX.sym("fx", len(fixed))
    g = ca.vertcat(*G(th, fx)[:5])  # zmp, limits, speed, reach, torque
    J = ca.Function("J", [th, fx], [ca.jacobian(g, th)])
    gf = ca.Function("g", [th, fx], [g])
    th0 = np.array([0.168, 0.006, 0.021, 0.055, 0.003, 0.31, 0.42])  # away from phase knots
    # step length and time, margin, torque ratio, lag, lag floor, ankle share, torque floor
    fx0 = [THESIS.step_length, THESIS.step_time, 0.0, 0.77, optimize.ZMP_LAG, -1.0, problem.ANKLE_SHARE, 0.0]
    Ja = np.array(J(th0, fx0))
    h = 1e-6
    for k in range(len(names)):
        e = np.zeros(len(names))
        e[k] = h
        fd = (np.array(gf(th0 + e, fx0)) - np.array(gf(th0 - e, fx0))).ravel() / (2 * h)
        np.testing.assert_allclose(Ja[:, k], fd, atol=2e-5 * max(1.0, np.abs(fd).max()), err_msg=names[k])


def test_optimized_thesis_walk_is_verified(thesis_result):
    r = thesis_result
    v = r.verified
    assert r.success and v.min_zmp_margin.value >= 0.005
    assert v.min_zmp_margin.value > 0.015  # far better than the thesis's -6 mm
    assert v.min_joint_limit_margin.value > 0 and v.bus.fits
    assert v.peak_joint_speed.value <= np.radians(364.5)
    tab = r.table
    assert tab.duration == pytest.approx(THESIS.duration)
    assert tab.base[-1, 0] - tab.base[0, 0] == pytest.approx(THESIS.distance, abs=1e-12)
    assert r.params.step_length == THESIS.step_length and r.params.step_time == THESIS.step_time
    meta = tab.meta["optimizer"]
    assert meta["objective"] == "margin" and meta["status"] == "Solve_Succeeded"
    assert meta["iterations"] > 0 and meta["solve_time_s"] > 0 and meta["active_constraints"]
    # the solver's point-mass model and Pinocchio's verification agree to a millimetre
    assert abs(r.model_zmp_margin - r.verified.min_zmp_margin.value) < 1e-3


def test_identical_results_on_repeated_runs(robot_ff, thesis_result):
    again = optimize.Optimizer(robot_ff).solve(THESIS)
    assert again.params == thesis_result.params
    np.testing.assert_array_equal(again.table.joints, thesis_result.table.joints)


def test_warm_start_reuses_the_solution(optimizer, thesis_result):
    r = optimizer.solve(THESIS)
    assert r.iterations <= 3
    for n in optimize.SHAPE:
        assert getattr(r.params, n) == pytest.approx(getattr(thesis_result.params, n), abs=1e-6)


def test_infeasible_request_reported(optimizer):
    with pytest.raises(optimize.OptimizationError) as e:
        optimizer.solve(THESIS, zmp_margin=0.05)
    assert "ZMP margin is the blocking constraint" in str(e.value) and "50.0 mm were requested" in str(e.value)


def test_cli_optimize_and_its_refusals(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "--preset", "thesis-2016", "--steps", "2", "--optimize", "-o", "walk.csv"]) == 0
    meta = json.loads((tmp_path / "walk.json").read_text())
    assert meta["planner"] == "optimized" and meta["preset"] == "thesis-2016"
    assert meta["optimizer"]["verified"]["zmp_margin"] >= 0.005
    assert set(meta["optimizer"]["optimized"]) >= set(optimize.SHAPE)
    assert "limited by:" in capsys.readouterr().err
    assert main(["check", "walk.csv"]) == 0
    assert main(["plan", "--optimize", "--zmp-margin", "0.05", "-o", "x.csv"]) == 1
    err = capsys.readouterr().err
    assert "no margin walk found" in err and "Traceback" not in err
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "x.json").exists()


def test_support_margins_equal_the_numpy_hull(rng, robot):
    """The solver's polygon constraints give the same signed distance as robonova.dynamics.support."""
    from robonova.dynamics.support import zmp_margin

    rect = {s: robot.sole_rectangle(s) for s in ("left", "right")}
    z = ca.SX.sym("z", 2)
    for _ in range(30):
        l_xy = np.array([rng.uniform(-0.05, 0.05), 0.028])
        r_xy = np.array([rng.uniform(-0.05, 0.05), -0.028])
        for phase in ("double", "left", "right"):
            exprs = cm.support_margins(z, phase == "double", phase, {"left": ca.DM(l_xy), "right": ca.DM(r_xy)},
                                       rect, 0.0)
            f = ca.Function("m", [z], [ca.mmin(ca.vertcat(*exprs))])
            p = rng.uniform(-0.06, 0.06, 2) * [1, 0.5]
            inside = zmp_margin(p[None], np.array([phase]), l_xy[None], r_xy[None], rect["left"], rect["right"])[0]
            if inside >= 0:  # inside, the smallest edge distance is the signed distance
                assert float(f(p)) == pytest.approx(inside, abs=1e-12)
            else:
                assert float(f(p)) < 0


def test_keep_best_writes_the_best_point(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "--steps", "0", "--optimize", "--zmp-margin", "0.05", "--keep-best", "-o", "b.csv"]) == 0
    assert "keeping the best point found" in capsys.readouterr().err
    meta = json.loads((tmp_path / "b.json").read_text())
    assert meta["optimizer"]["status"] == "Infeasible_Margin"
    assert 0.005 < meta["optimizer"]["verified"]["zmp_margin"] < 0.05


def test_ks_bound_is_a_tight_lower_bound_of_the_minimum(rng):
    g = rng.uniform(-0.5, 2.0, (3, 64))
    ks = np.array(problem.worst_function(64).map(3)(g.T)).ravel()
    true_min = g.min(axis=1)
    assert np.all(ks <= true_min + 1e-12)
    assert np.all(true_min - ks <= np.log(64) / problem.KS_RHO + 1e-12)


def test_compiled_and_interpreted_models_give_the_same_walk(robot_ff):
    """The compiled graph (planners.codegen, from the cache) and CasADi's interpreter: the same
    iterations, parameters and verified margins (docs/optimizer.md, "The compiled model")."""
    from robonova.planners import codegen

    assert codegen.compiler() is not None  # CI has a C compiler: the compiled path is what runs
    p = params.load_preset("default").replace(steps=2)
    fast = optimize.Optimizer(robot_ff).solve(p, warm=False)
    slow = optimize.Optimizer(robot_ff, compile=False).solve(p, warm=False)
    assert any(d.name.startswith("robonova_instant-") for d in codegen.cache_dir().iterdir())
    assert fast.iterations == slow.iterations and fast.status == slow.status
    for name in optimize.SHAPE:
        assert getattr(fast.params, name) == pytest.approx(getattr(slow.params, name), abs=1e-6), name
    for name in ("min_zmp_margin", "min_joint_limit_margin", "min_singular_margin", "peak_joint_speed",
                 "peak_torque_ratio"):
        assert getattr(fast.verified, name).value == pytest.approx(getattr(slow.verified, name).value, abs=1e-6), name
