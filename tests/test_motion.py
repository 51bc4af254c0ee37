"""The Motion value object (robonova.motion) and the planner's exact rates: the IK differentiated
on jets against finite differences, the walk's accelerations at their steps, the table's spline
motion, the plan's single torque computation and its ZMP."""

import numpy as np
import pytest

from robonova.dynamics import torque, zmp
from robonova.errors import InvalidInput, OutOfReach, Unreachable
from robonova.interp import ClampedCubic
from robonova.kinematics import ik, jet
from robonova.motion import Motion
from robonova.planners import params, plan, walk
from robonova.verdict import commanded

H = 1e-4  # s: the central differences the planner took before its rates were exact


def central_differences(p, t, h=H):
    """The planner's former rates: central differences of three IK evaluations at t - h, t, t + h
    (clamped to the walk: at rest before and after)."""
    ts = [np.clip(t + d, 0.0, p.duration) for d in (-h, 0.0, h)]
    tasks = [walk.evaluate(p, x) for x in ts]
    qs = [plan.joints_from_task(x) for x in tasks]
    b = [x.base for x in tasks]
    return ((qs[2] - qs[0]) / (2 * h), (qs[2] - 2 * qs[1] + qs[0]) / h**2,
            (b[2] - b[0]) / (2 * h), (b[2] - 2 * b[1] + b[0]) / h**2)


@pytest.mark.parametrize("preset", ["thesis-2016", "default"])
def test_exact_rates_equal_the_former_central_differences(preset):
    """Away from the splines' knots the differences are accurate to their truncation and
    round-off (h² x''''/12, eps x / h²): 1e-5 rad/s, 1e-4 rad/s², 1e-7 m/s, 1e-6 m/s². On a sample
    where an acceleration steps they are off themselves by h/4 times the step in the rate (1e-3
    rad/s here) and by h/6 times the jerk's step in the acceleration: within 5e-3 rad/s and
    0.05 rad/s² (of accelerations up to 72 rad/s²), 1e-4 m/s and 2e-4 m/s²."""
    p = params.load_preset(preset).replace(steps=2)
    smooth = np.arange(0.0123, p.duration - 0.05, 0.0731)
    m = plan.joint_motion(p, smooth)
    dq, ddq, db, ddb = central_differences(p, smooth)
    np.testing.assert_allclose(m.dq, dq, atol=1e-5)
    np.testing.assert_allclose(m.ddq, ddq, atol=1e-4)
    np.testing.assert_allclose(m.dbase, db, atol=1e-7)
    np.testing.assert_allclose(m.ddbase, ddb, atol=1e-6)
    t = walk.sample_times(p)  # every sample, on the knots too
    m = plan.joint_motion(p, t)
    dq, ddq, db, ddb = central_differences(p, t)
    np.testing.assert_allclose(m.dq, dq, atol=5e-3)
    np.testing.assert_allclose(m.ddq, ddq, atol=0.05)
    np.testing.assert_allclose(m.dbase, db, atol=1e-4)
    np.testing.assert_allclose(m.ddbase, ddb, atol=2e-4)
    assert np.abs(m.ddq).max() > 10  # the walk moves: the comparison is not of zeros


def test_leg_ik_motion_against_finite_differences(rng):
    """The IK's formulas on jets against central differences of ``leg_ik`` along random smooth
    paths of the sole (h = 1e-5 s: the differences' error is below 1e-6 rad/s, 1e-3 rad/s²)."""
    h = 1e-5
    for side in ("left", "right"):
        s = 1 if side == "left" else -1
        p0 = np.c_[rng.uniform(-0.03, 0.03, 20), s * (0.028 + rng.uniform(0, 0.01, 20)), rng.uniform(-0.16, -0.13, 20)]
        v0, a0, w = rng.uniform(-0.1, 0.1, (3, 20, 3))
        def path(t, p0=p0, v0=v0, a0=a0, w=w):
            return p0 + v0 * t + a0 * t**2 / 2 + 0.01 * np.sin(w * 20 * t)

        q0, dq, ddq = ik.leg_ik_motion(side, path(0.0), v0 + 0.2 * w, a0)  # the path's rate and acceleration at 0
        q = [ik.leg_ik(side, path(d)) for d in (-h, 0.0, h)]
        np.testing.assert_array_equal(q0, q[1])  # the angles are leg_ik's, to the bit
        np.testing.assert_allclose(dq, (q[2] - q[0]) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(ddq, (q[2] - 2 * q[1] + q[0]) / h**2, atol=1e-3)
        assert np.abs(ddq).max() > 0.1


def test_jet_arithmetic_against_the_chain_rule():
    """Each operation's first and second derivatives along x(t) = 0.3 + 0.7 t + 0.4 t², y(t) =
    1.1 - 0.2 t + 0.9 t², at t = 0 (x' = 0.7, x'' = 0.8, y' = -0.2, y'' = 1.8), by central
    differences of the plain functions (h = 1e-4: errors below 1e-6)."""
    x, y = jet.Jet(0.3, 0.7, 0.8), jet.Jet(1.1, -0.2, 1.8)
    fx = lambda t: 0.3 + 0.7 * t + 0.4 * t * t  # noqa: E731
    fy = lambda t: 1.1 - 0.2 * t + 0.9 * t * t  # noqa: E731
    cases = {
        "x * y": (x * y, lambda t: fx(t) * fy(t)),
        "x / y": (x / y, lambda t: fx(t) / fy(t)),
        "2 / x": (2 / x, lambda t: 2 / fx(t)),
        "1 - x**2": (1 - x**2, lambda t: 1 - fx(t) ** 2),
        "sin": (jet.sin(x), lambda t: np.sin(fx(t))),
        "cos": (jet.cos(x), lambda t: np.cos(fx(t))),
        "sqrt": (jet.sqrt(y), lambda t: np.sqrt(fy(t))),
        "atan2": (jet.atan2(y, -x), lambda t: np.arctan2(fy(t), -fx(t))),
    }
    h = 1e-4
    for name, (j, f) in cases.items():
        assert j.x == pytest.approx(f(0.0), abs=1e-15), name
        assert j.d == pytest.approx((f(h) - f(-h)) / (2 * h), abs=1e-6), name
        assert j.dd == pytest.approx((f(h) - 2 * f(0.0) + f(-h)) / h**2, abs=1e-5), name


def test_an_acceleration_that_steps_is_the_mean_of_its_sides():
    """At the start of single support the swing foot's vertical acceleration steps from 0 to
    the cubic's 6 h_p / T²: the sample holds half of it, as the central differences did."""
    p = params.load_preset("thesis-2016").replace(steps=2)
    t0 = p.double_support_time / 2  # the first single support starts on a sample (0.1 s)
    acc = walk.acceleration(p, np.array([t0 - 1e-3, t0, t0 + 1e-3]))
    half = (p.step_time - p.double_support_time) / 2
    step = 6 * p.foot_height / half**2
    swing = acc.l_sole[:, 2]  # the left foot swings first
    assert swing[0] == 0.0 and swing[2] == pytest.approx(step, rel=1e-2)
    assert swing[1] == pytest.approx(step / 2, rel=1e-6)
    ends = walk.acceleration(p, np.array([0.0, p.duration]))  # at rest outside the walk
    one_sided = walk.evaluate(p, np.array([1e-7]), d=2).base
    np.testing.assert_allclose(ends.base[0], one_sided[0] / 2, rtol=1e-5)


def test_table_motion_is_the_clamped_spline_of_each_column(rng):
    n = 40
    t = np.arange(n) * 0.025
    base = rng.normal(size=(n, 3))
    q = rng.normal(size=(n, 18))
    m = Motion.from_samples(t, base, q, ["double"] * n, base, base)
    for x, d1, d2 in ((base, m.dbase, m.ddbase), (q, m.dq, m.ddq)):
        cs = ClampedCubic(t, x)
        np.testing.assert_array_equal(d1, cs(t, 1))
        np.testing.assert_array_equal(d2, cs(t, 2))
    np.testing.assert_allclose(m.dq[[0, -1]], 0.0, atol=1e-12)  # at rest at both ends (to round-off)


def test_motion_checks_what_it_holds():
    n = 3
    ok = dict(t=np.arange(n) * 0.1, base=np.zeros((n, 3)), dbase=np.zeros((n, 3)), ddbase=np.zeros((n, 3)),
              q=np.zeros((n, 18)), dq=np.zeros((n, 18)), ddq=np.zeros((n, 18)), phase=["double"] * n,
              l_sole=np.zeros((n, 3)), r_sole=np.zeros((n, 3)))
    m = Motion(**ok)
    assert len(m) == n and m.q.dtype == float and m.sole("right") is m.r_sole
    assert m == Motion(**ok) and m != Motion(**{**ok, "ddq": np.ones((n, 18))}) and m != "motion"  # by value
    with pytest.raises(InvalidInput, match=r"dq must be finite numbers of shape \(3, 18\), got shape \(3, 10\)"):
        Motion(**{**ok, "dq": np.zeros((n, 10))})
    with pytest.raises(InvalidInput, match="l_sole must be finite"):
        Motion(**{**ok, "l_sole": np.full((n, 3), np.inf)})
    with pytest.raises(InvalidInput, match="phase must be 3 values"):
        Motion(**{**ok, "phase": ["double", "hop", "left"]})
    with pytest.raises(TypeError):  # keyword-only: a field added later (yaw) moves no caller's argument
        Motion(*ok.values())
    with pytest.raises(Unreachable, match="left leg"):
        ik.leg_ik_motion("left", [[0.0, 0.028, -0.5]], np.zeros(3), np.zeros(3))
    with pytest.raises(InvalidInput, match="one row per sample"):
        Motion.from_samples(ok["t"], np.zeros((n, 3)), np.zeros((n + 1, 18)), ok["phase"], ok["base"], ok["base"])


def test_a_walk_out_of_reach_is_named_by_side_and_time():
    p = params.load_preset("default").replace(step_length=0.11)  # the CLI test's: within the bounds, not the reach
    with pytest.raises(OutOfReach, match=r"^left leg out of reach at t = 0\.650 s by 2\.6 mm .*step_length"):
        plan.joint_motion(p, walk.sample_times(p))


def test_a_plan_computes_its_torques_once_on_its_own_motion(robot_ff, monkeypatch):
    """One torque computation per plan: the verdict's (robonova.verdict.commanded), on the table's
    motion (what send plays, what check computes the torques on); the targets are its servo
    model's."""
    calls = []
    real = torque.torque_profile

    def counted(robot, motion, *a, **k):
        calls.append(motion)
        return real(robot, motion, *a, **k)

    monkeypatch.setattr(commanded, "torque_profile", counted)
    monkeypatch.setattr(torque, "torque_profile", counted)
    p = params.load_preset("thesis-2016").replace(steps=2)
    table, ev = plan.plan_evaluated(p, robot_ff)
    assert len(calls) == 1
    m = calls[0]
    np.testing.assert_array_equal(m.dq, table.motion().dq)
    np.testing.assert_allclose(ev.torque.tau, torque.torque_profile_from_table(robot_ff, table, strict=False).tau,
                               rtol=0, atol=1e-9)
    np.testing.assert_array_equal(table.targets, torque.commanded_targets(ev.torque, table.joints, m.dq))


def test_the_planned_zmp_is_that_of_the_exact_motion(robot_ff):
    """The ZMP column: the centroidal dynamics of the planner's own motion (exact rates), not of
    the table's spline (which rounds the acceleration steps off: millimetres apart there)."""
    p = params.load_preset("thesis-2016").replace(steps=2)
    table = plan.plan(p, robot_ff)
    exact = zmp.com_and_zmp(robot_ff, plan.joint_motion(p, table.t))[1]
    np.testing.assert_array_equal(table.zmp, exact)
    assert np.abs(zmp.com_and_zmp(robot_ff, table.motion())[1] - exact).max() > 1e-3


def test_remembered_chain_transforms_are_the_computed_ones(rng):
    """The K-K chains a table's evaluation asks for three times are computed once (kk.chain_transforms
    remembers the last few by their joint values): equal to the computation, by value, and a
    caller writing into a result changes no later one."""
    from robonova.joints import NAMES
    from robonova.robot import kk

    q = {j: rng.uniform(-0.5, 0.5, 50) for j in NAMES}
    fresh = kk._chain_transforms("l_sole", q, kk._leading(q))
    first = kk.chain_transforms("l_sole", q)
    first[-1][:] = 0.0
    again = kk.chain_transforms("l_sole", {j: q[j].copy() for j in NAMES if j.startswith("l_")})  # other arrays
    for a, b in zip(again, fresh):
        np.testing.assert_array_equal(a, b)
    moved = {**q, "l_knee": q["l_knee"] + 1e-9}
    assert not np.array_equal(kk.chain_transforms("l_sole", moved)[-1], fresh[-1])
    n = kk.REMEMBER_SAMPLES + 1  # past what is remembered: computed, the same way
    big = {j: np.resize(v, n) for j, v in q.items()}
    np.testing.assert_array_equal(kk.chain_transforms("l_sole", big)[-1][:50], fresh[-1])


def test_remembered_chains_follow_the_kk_lengths(monkeypatch, rng):
    """kk.LENGTHS is the one source of the geometry (the IK reads it live): a chain computed and
    remembered before a length changes is not served after it (the FK and the IK stay each
    other's inverse)."""
    from robonova.robot import kk

    q = {"l_hip_pitch": rng.uniform(-0.5, 0.0, 20), "l_knee": rng.uniform(0.3, 1.0, 20)}
    q["l_ankle_pitch"] = -q["l_hip_pitch"] - q["l_knee"]
    before = kk.fk("l_sole", q)[:, :3, 3]
    monkeypatch.setitem(kk.LENGTHS, "l8", kk.LENGTHS["l8"] + 0.01)
    assert [r.d for r in kk.chain_rows("l_shank")][-1] == pytest.approx(kk.LENGTHS["l8"], abs=0)
    after = kk.fk("l_sole", q)[:, :3, 3]
    assert np.abs(after - before).max() > 5e-3
    np.testing.assert_allclose(ik.leg_ik("left", after)[:, 1:4], np.c_[q["l_hip_pitch"], q["l_knee"], q["l_ankle_pitch"]],
                               atol=1e-9)

