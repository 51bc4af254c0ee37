"""The optimiser models turning walks (issue 21): a turning step's scissor, the instants' times
with it, and the dynamics in each instant's yaw frame (docs/optimizer.md, "Walks in every
direction").

The CasADi model's task, yaw rates, CoM, ZMP and torques against the numpy planner and
Pinocchio on ``turn-left`` and on a footstep plan with turns; an optimised ``turn-left``
(margin and effort) that passes check, keeps its planned turn and improves its objective; the
speed objective's refusal in one line."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import robonova
from robonova import joints
from robonova.cli import main
from robonova.dynamics.torque import torque_profile
from robonova.dynamics.zmp import com_and_zmp
from robonova.kinematics.backend import casadi
from robonova.planners import casadi_model as cm
from robonova.planners import collocation, optimize, params, plan, problem, walk
from robonova.planners import footsteps as fs
from robonova.verdict.check import Thresholds, judge
from robonova.verdict.summary import evaluate

TURN = params.load_preset("turn-left")
LEGS = [joints.NAMES.index(j) for j in cm.LEG["left"] + cm.LEG["right"]]
#: a footstep plan with turns both ways, a straight step between, a turn with a side step
PLAN = fs.FootstepPlan((fs.Step(0.02), fs.Step(0.02, 0.01, dtheta=0.1), fs.Step(0.0, dtheta=-0.08), fs.Step(0.02)),
                       "left")


def _shaped(p):
    """``p`` with a shape away from every bound (and a weight-shift time: the model's smooth step)."""
    return p.replace(hip_rise=0.004, body_overshoot=0.003, foot_height=0.018, foot_separation=0.055,
                     double_support_time=0.55 * p.step_time, weight_shift_time=0.45 * p.step_time, body_height=0.175)


def _point_mass_robot(robot_ff):
    """The robot with every link's rotational inertia removed (what the CasADi model keeps)."""
    m = pin.Model(robot_ff.model)
    for j in range(m.njoints):
        m.inertias[j] = pin.Inertia(m.inertias[j].mass, m.inertias[j].lever, np.zeros((3, 3)))
    return robonova.Robot(m, m.createData(), robot_ff.urdf_path, robot_ff.urdf_text, True)


@pytest.fixture(scope="module")
def instant_model(robot_ff):
    return cm.sample_model(robot_ff).F


def _modelled_of(modelled, k):
    """The modelled step instant ``k`` belongs to (a turning step has its scissor's instants too)."""
    first = 0
    for m in modelled:
        per = sum(collocation.POINTS) + (collocation.SCISSOR_POINTS if m.pre > 0 else 0)
        if k < first + per:
            return m
        first += per
    raise AssertionError(k)


@pytest.mark.parametrize("name", ["turn-left", "plan"])
def test_the_casadi_model_is_the_numpy_planners_turning_walk(robot_ff, instant_model, name):
    """At every collocation instant, in that instant's yaw frame (the world turned back by its
    yaw ψ, from the support sole at its step's start): the graph's soles relative to the torso
    and their rates (the IK's input), the torso and the soles, the torso's classical acceleration
    and (ψ̇, ψ̈) equal the planner's ``walk.evaluate`` at the instant's table time (1e-9 m, m/s,
    m/s², rad/s, rad/s²); the instant model's joints and CoM equal the planner's and Pinocchio's
    (1e-9 rad, m); its ZMP and leg torques equal Pinocchio's for the point-mass robot (the links'
    rotational inertia removed: the model's physics; 1e-7 m, 1e-6 N·m, the ground's split without
    contact cones, as the model's, and away from a lift-off or touch-down, where the planner's
    holds the unloading sole's CoP) and are within 1 mm and 0.005 N·m of the full robot's. Without
    the yaw terms the scissors' ZMP and torques would be off by more than 1e-6 m and 1e-5 N·m:
    more than the tolerances, so a wrong yaw term fails the test."""
    p, steps = (_shaped(TURN), None) if name == "turn-left" else (_shaped(TURN), PLAN)
    names = optimize.SHAPE
    task, fixed_names = problem.task_function(p, names)
    at = collocation.instants(p, steps)
    modelled = collocation.segments(p, steps)
    placed = (steps.closed() if steps is not None else fs.from_params(p)).place(p)
    assert sum(m.pre > 0 for m in modelled) >= 2 and at.n == sum(
        sum(collocation.POINTS) + collocation.SCISSOR_POINTS * (m.pre > 0) for m in modelled)
    theta = [getattr(p, n) for n in names]
    fixed = {"step_length": p.step_length, "step_time": p.step_time, "margin": 0.0, "torque_ratio": 0.8,
             "zmp_lag": optimize.ZMP_LAG, "lag_margin": -1.0, "ankle_share": problem.ANKLE_SHARE, "torque_floor": 0.0}
    fx = [fixed[n] for n in fixed_names]
    times = np.array([collocation.instant_time(p, at, k) for k in range(at.n)])
    world = [walk.evaluate(p, times, d=d, footsteps=steps) for d in (0, 1, 2)]
    local = [walk.evaluate(p, times, d=d, footsteps=steps, world=False) for d in (0, 1, 2)]
    motion = plan.joint_motion(p, times, footsteps=steps)
    com_pin, zmp_pin = com_and_zmp(robot_ff, motion)
    pm = _point_mass_robot(robot_ff)
    _, zmp_pm = com_and_zmp(pm, motion)
    # the friction pyramid opened (mu = 100): the model's smooth split has no cone rows (planners/casadi_torque.py),
    # and the plan's wider stance after its side step holds the planner's at mu's bound in some double supports
    tau_pm, tau_full = (torque_profile(r, motion, mu=100.0).tau[:, LEGS] for r in (pm, robot_ff))
    worst = {"zmp": 0.0, "tau": 0.0, "idle": 0.0, "idle tau": 0.0}
    scissors = 0
    for k in range(at.n):
        x, xd, xdd, b, bdd, ls, rs, yaw = (np.asarray(v).ravel() for v in task(theta, fx, at.coefficients[:, k]))
        s = placed[_modelled_of(modelled, k).index]
        c, sn = np.cos(world[0].yaw[k]), np.sin(world[0].yaw[k])
        back = np.array([[c, sn, 0.0], [-sn, c, 0.0], [0.0, 0.0, 1.0]])  # R(-ψ)
        start = np.r_[s.start, 0.0]
        origin = np.r_[s.support_xy, 0.0] + np.r_[fs.rotate(s.start, s.yaw), 0.0] / 2  # the feet's midpoint m

        def frame(X, back=back, origin=origin, start=start):  # the yaw frame, from the support sole at the step's start
            return back @ (X - origin) + start / 2

        assert at.support[k] in ("double", world[0].support[k])
        for got, t in zip((x, xd, xdd), local):
            np.testing.assert_allclose(got, np.r_[t.l_sole[k] - t.base[k], t.r_sole[k] - t.base[k]], atol=1e-9)
        np.testing.assert_allclose(b, frame(world[0].base[k]), atol=1e-9)
        np.testing.assert_allclose(ls, frame(world[0].l_sole[k])[:2], atol=1e-9)
        np.testing.assert_allclose(rs, frame(world[0].r_sole[k])[:2], atol=1e-9)
        np.testing.assert_allclose(bdd, back @ world[2].base[k], atol=1e-9)
        np.testing.assert_allclose(yaw, [world[1].yaw[k], world[2].yaw[k]], atol=1e-9)
        zmp, com, q, _, _, tau = (np.asarray(v).ravel() for v in instant_model(x, xd, xdd, b, bdd, at.contact[:, k], yaw))
        np.testing.assert_allclose(q, motion.q[k, LEGS], atol=1e-9)
        np.testing.assert_allclose(com, frame(com_pin[k]), atol=1e-9)
        np.testing.assert_allclose(zmp, frame(np.r_[zmp_pm[k], 0.0])[:2], atol=1e-7)
        worst["zmp"] = max(worst["zmp"], float(np.abs(zmp - frame(np.r_[zmp_pin[k], 0.0])[:2]).max()))
        if at.support[k] == "double" and any(at.support[j] != "double" for j in (k - 1, k + 1) if 0 <= j < at.n):
            continue  # next to a lift-off or touch-down: there the planner's split holds a foot's contact cone
        np.testing.assert_allclose(tau, tau_pm[k], atol=1e-6)
        worst["tau"] = max(worst["tau"], float(np.abs(tau - tau_full[k]).max()))
        if abs(yaw[0]) > 0.05:  # in a scissor: the model without its yaw terms
            scissors += 1
            idle = instant_model(x, xd, xdd, b, local[2].base[k], at.contact[:, k], [0.0, 0.0])
            worst["idle"] = max(worst["idle"], float(np.abs(np.asarray(idle[0]).ravel() - zmp).max()))
            worst["idle tau"] = max(worst["idle tau"], float(np.abs(np.asarray(idle[5]).ravel() - tau).max()))
    assert worst["zmp"] < 1e-3 and worst["tau"] < 0.005
    assert scissors >= 6 and worst["idle"] > 1e-6 and worst["idle tau"] > 1e-5


def test_the_casadi_scissor_equals_the_numpy_scissor():
    """``walk.relative_step`` with a scissor on CasADi symbols (the cut, its time and tau
    symbolic) is its numpy self, to 1e-12, for every derivative; with no scissor (cut = pre = 0)
    it is the step without one."""
    tau, sig, cut, pre = ca.SX.sym("tau"), ca.SX.sym("sig"), ca.SX.sym("cut"), ca.SX.sym("pre")
    pn = TURN.replace(step_time=1.0, double_support_time=0.6, weight_shift_time=0.4)
    start, land = (0.0, 0.056), (0.0, 0.056)
    taus = np.linspace(0.0, 2.0, 41)
    for d in (0, 1, 2):
        body, swing = walk.relative_step(tau, sig, pn, start, land, d, casadi(), cut=cut, pre=pre)
        f = ca.Function("step", [tau, sig, cut, pre], [body, swing])
        for c_, pre_ in ((0.018, 1.0), (-0.012, 0.5), (0.0, 0.0)):
            b_np, s_np = walk.relative_step(taus + (0.0 if pre_ else 1e-3), -1.0, pn, start, land, d, cut=c_, pre=pre_)
            for j, tt in enumerate(taus + (0.0 if pre_ else 1e-3)):
                got_b, got_s = f(tt, -1.0, c_, pre_)
                np.testing.assert_allclose(np.asarray(got_b).ravel(), b_np[:, j], atol=1e-12)
                np.testing.assert_allclose(np.asarray(got_s).ravel(), s_np[:, j], atol=1e-12)


@pytest.fixture(scope="module")
def optimizer(robot_ff):
    return optimize.Optimizer(robot_ff)


def _effort(ev) -> float:
    """The verified torque effort: the mean squared torque ratio of the ten leg joints over the samples."""
    return float(np.mean((ev.torque.tau[:, LEGS] / ev.torque.stall) ** 2))


@pytest.mark.parametrize("objective", ["margin", "effort"])
def test_an_optimised_turn_passes_check_keeps_its_turn_and_beats_its_start(robot_ff, optimizer, objective):
    """``turn-left`` optimised: it converges, passes ``robonova check`` with its defaults, keeps
    the 15 mm floor, turns exactly as planned (base_yaw's last row 7 turn, 1e-12 rad; the same
    duration, its scissors included) and improves its objective over the plain plan of the same
    walk: margin by at least 2 mm, effort by at least 5 %."""
    r = optimizer.solve(TURN, objective, warm=False)
    start, ev0 = plan.plan_evaluated(TURN, robot_ff)
    assert r.success and judge(evaluate(robot_ff, r.table), Thresholds()).ok
    assert r.verified.min_zmp_margin.value >= optimize.ZMP_MARGIN
    assert r.table.yaws[-1] == pytest.approx([7 * TURN.turn] * 3, abs=1e-12)
    assert r.table.duration == pytest.approx(start.duration, abs=1e-9)
    assert r.params.turn == TURN.turn and r.params.scissor_time == TURN.scissor_time
    if objective == "margin":
        assert r.verified.min_zmp_margin.value > start.summary.min_zmp_margin.value + 0.002
    else:
        assert _effort(r.evaluation) < 0.95 * _effort(ev0)


def test_the_speed_objective_refuses_a_turning_walk_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "--preset", "turn-left", "--optimize", "--objective", "speed", "-o", "w.csv"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "margin or effort for a walk that turns" in err and "speed frees step_length" in err
    assert not (tmp_path / "w.csv").exists() and not (tmp_path / "w.json").exists()


def test_an_optimised_turns_sample_period_is_a_whole_fraction_of_its_scissor_too(optimizer):
    """The bus's sample period (the shortest whole fraction of the step of at least
    ``problem.send_period``: 1/21 s of a 1 s step) must divide the scissor's time as well, or the
    table could not be planned: with a 0.55 s scissor it is 1/20 s (exactly), and the solve
    of such a turn gives a verified table at that period."""
    p = TURN.replace(sample_period=0.025, scissor_time=0.55)
    assert optimizer._period(p, {}, (), turns=False) == pytest.approx(1 / 21, abs=1e-15)
    assert optimizer._period(p, {}, (), turns=True) == pytest.approx(0.05, abs=1e-15)
    r = optimizer.solve(p, warm=False)
    assert r.success and r.params.sample_period == pytest.approx(0.05, abs=1e-15)
    assert r.table.yaws[-1, 0] == pytest.approx(7 * TURN.turn, abs=1e-12)


def test_the_classical_acceleration_in_the_yaw_frame_is_the_turned_one(rng):
    """``casadi_model.classical_acceleration`` (the torso's acceleration the model takes) is the world
    acceleration of m + R(ψ) v turned back by ψ (``walk._turned``, the planner's product rule), to
    1e-12, for random offsets, rates and yaw rates (in a planned scissor the torso's offset is 0, so
    only this test holds its turning terms)."""
    for _ in range(20):
        v = [rng.normal(size=(1, 3)) * s for s in (0.05, 0.1, 0.5)]
        psi = [rng.uniform(-3, 3, 1), rng.normal(size=1), rng.normal(size=1)]
        world = walk._turned(v, psi, 2)[0]
        c, s = np.cos(psi[0][0]), np.sin(psi[0][0])
        want = np.array([c * world[0] + s * world[1], -s * world[0] + c * world[1], world[2]])
        got = cm.classical_acceleration(*(ca.DM(x[0]) for x in v), psi[1][0], psi[2][0])
        np.testing.assert_allclose(np.asarray(got).ravel(), want, atol=1e-12)
