"""The parametrized walk: the thesis's equations, continuity, feet, ZMP (docs/gait.md)."""

import numpy as np
import pytest

import robonova
from robonova.motion import Motion
from robonova.planners import params, plan, walk
from robonova.planners.spline import isc

THESIS = params.load_preset("thesis-2016")


def test_isc_is_eq_4_17_and_its_derivatives(rng):
    for _ in range(20):
        T, x0, xf, v0, vf = rng.uniform(0.2, 2), *rng.uniform(-1, 1, 4)
        t = rng.uniform(0, T, 5)
        c = (3 * (xf - x0) - T * (2 * v0 + vf)) / T**2
        d = (2 * (x0 - xf) + T * (v0 + vf)) / T**3
        np.testing.assert_allclose(isc(t, T, x0, xf, v0, vf), x0 + v0 * t + c * t**2 + d * t**3, atol=1e-14)
        np.testing.assert_allclose(isc(np.array([0.0, T]), T, x0, xf, v0, vf), [x0, xf], atol=1e-14)
        np.testing.assert_allclose(isc(np.array([0.0, T]), T, x0, xf, v0, vf, 1), [v0, vf], atol=1e-13)
        h = 1e-6
        np.testing.assert_allclose(isc(t, T, x0, xf, v0, vf, 1),
                                   (isc(t + h, T, x0, xf, v0, vf) - isc(t - h, T, x0, xf, v0, vf)) / (2 * h), atol=1e-7)


def _thesis_full_step(t, p, sig):
    """Eq. 4.20-4.25 written out case by case, for one full step with support sign sig."""
    Lp, tp, tds, lc = p.step_length, p.step_time, p.double_support_time, p.hip_half_width

    def I(tt, T, a, b):
        return isc(np.array(tt), T, a, b)

    if t <= tds / 2:
        Xf, Zf, Yf = -Lp, 0.0, -2 * lc * sig
    elif t <= tp - tds / 2:
        Xf = I(t - tds / 2, tp - tds, -Lp, Lp)
        if t <= tp / 2:
            Zf = I(t - tds / 2, (tp - tds) / 2, 0, p.foot_height)
            Yf = I(t - tds / 2, (tp - tds) / 2, -2 * lc * sig, -p.foot_separation * sig)
        else:
            Zf = I(t - tp / 2, (tp - tds) / 2, p.foot_height, 0)
            Yf = I(t - tp / 2, (tp - tds) / 2, -p.foot_separation * sig, -2 * lc * sig)
    else:
        Xf, Zf, Yf = Lp, 0.0, -2 * lc * sig
    Xb = I(t, tp, -Lp / 2, Lp / 2)
    if t <= tp / 2:
        Zb = I(t, tp / 2, p.body_height, p.body_height + p.hip_rise)
        Yb = I(t, tp / 2, -lc * sig, p.body_overshoot * sig)
    else:
        Zb = I(t - tp / 2, tp / 2, p.body_height + p.hip_rise, p.body_height)
        Yb = I(t - tp / 2, tp / 2, p.body_overshoot * sig, -lc * sig)
    return np.array([Xb, Yb, Zb], float), np.array([Xf, Yf, Zf], float)


@pytest.mark.parametrize("sig", [1.0, -1.0])
def test_full_step_equals_the_thesis_equations(sig):
    taus = np.linspace(0, THESIS.step_time, 81)
    body, swing = walk.relative(taus, np.full(81, walk.FULL), np.full(81, sig), THESIS)
    for i, tau in enumerate(taus):
        b, s = _thesis_full_step(tau, THESIS, sig)
        np.testing.assert_allclose(body[i], b, atol=1e-15)
        np.testing.assert_allclose(swing[i], s, atol=1e-15)


def test_start_and_end_half_steps_eq_4_26_to_4_29():
    p = THESIS
    taus = np.linspace(0, p.step_time, 41)
    tds = p.double_support_time
    for kind, (xb0, xbf), (xf0, xff) in ((walk.START, (0, p.step_length / 2), (0, p.step_length)),
                                         (walk.END, (-p.step_length / 2, 0), (-p.step_length, 0))):
        body, swing = walk.relative(taus, np.full(41, kind), np.ones(41), p)
        np.testing.assert_allclose(body[:, 0], isc(taus, p.step_time, xb0, xbf), atol=1e-15)
        np.testing.assert_allclose(swing[:, 0], isc(taus - tds / 2, p.step_time - tds, xf0, xff), atol=1e-15)


@pytest.fixture(scope="module")
def thesis_table():
    return plan.plan(THESIS.replace(steps=3))


def test_support_foot_still_on_the_ground_and_swing_rises_foot_height(thesis_table):
    tab = thesis_table
    for side in ("left", "right"):
        sole = tab.sole(side)
        alone = tab.phase == side
        assert alone.sum() > 10
        # during its single support the foot does not move and is on the ground
        for seg_start in np.flatnonzero(np.diff(alone.astype(int)) == 1):
            seg = slice(seg_start + 1, seg_start + 1 + int(np.argmin(alone[seg_start + 1:])))
            assert np.ptp(sole[seg], axis=0).max() == 0.0
        np.testing.assert_array_equal(sole[alone, 2], 0.0)
        other = tab.sole("right" if side == "left" else "left")
        assert other[alone, 2].max() == pytest.approx(THESIS.foot_height, abs=1e-15)
    both = tab.phase == "double"
    np.testing.assert_array_equal(tab.l_sole[both, 2], 0.0)
    np.testing.assert_array_equal(tab.r_sole[both, 2], 0.0)


def test_body_height_and_feet_side_by_side(thesis_table):
    tab = thesis_table
    z = tab.base[:, 2]
    assert z.min() == pytest.approx(THESIS.body_height, abs=1e-15)
    assert z.max() == pytest.approx(THESIS.body_height + THESIS.hip_rise, abs=1e-15)
    for i in (0, -1):
        assert tab.l_sole[i, 0] == pytest.approx(tab.r_sole[i, 0], abs=1e-15)
        assert tab.l_sole[i, 1] - tab.r_sole[i, 1] == pytest.approx(2 * THESIS.hip_half_width, abs=1e-15)
        assert tab.base[i, 0] == pytest.approx(tab.l_sole[i, 0], abs=1e-15)
        assert tab.base[i, 1] == pytest.approx(0.0, abs=1e-15)
    assert tab.base[-1, 0] - tab.base[0, 0] == pytest.approx(4 * THESIS.step_length, abs=1e-15)
    assert tab.duration == pytest.approx(5 * THESIS.step_time)


@pytest.mark.parametrize("first", ["left", "right"])
def test_position_and_velocity_continuous_at_every_boundary(first):
    p = THESIS.replace(first_foot=first, steps=3)
    tp, tds = p.step_time, p.double_support_time
    knots = np.array([k * tp + o for k in range(p.segments) for o in (0, tds / 2, tp / 2, tp - tds / 2)] +
                     [p.duration])[1:-1]
    eps = 1e-9
    for d, tol in ((0, 1e-8), (1, 1e-6)):
        a, b = walk.evaluate(p, knots - eps, d), walk.evaluate(p, knots + eps, d)
        for name in ("base", "l_sole", "r_sole"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=tol, err_msg=f"{name} d={d}")
    # and the joints: no jump between dense samples anywhere
    t = np.linspace(0, p.duration, 20001)
    q = plan.joints_from_task(walk.evaluate(p, t))
    dq = np.diff(q, axis=0) / np.diff(t)[:, None]
    assert np.abs(np.diff(q, axis=0)).max() < 1e-3
    assert np.abs(np.diff(dq, axis=0)).max() < 0.05  # rate changes smoothly (no velocity jump)
    assert walk.evaluate(p, [tds / 4]).phase[0] == "double"
    assert walk.evaluate(p, [tp / 2]).phase[0] == ("right" if first == "left" else "left")


def test_joint_columns_reproduce_sole_columns(robot, thesis_table):
    tab = thesis_table
    for side, frame in (("left", "l_sole"), ("right", "r_sole")):
        T = robot.frame_placement(tab.joints, frame)
        np.testing.assert_allclose(T[:, :3, 3], tab.sole(side) - tab.base, atol=1e-6)
        np.testing.assert_allclose(T[:, :3, :3], np.broadcast_to(np.eye(3), T[:, :3, :3].shape), atol=1e-9)
    assert tab.summary.fk_error_m < 1e-9


def test_com_column_is_pinocchio_com(robot_ff, thesis_table):
    tab = thesis_table
    np.testing.assert_allclose(robot_ff.com(tab.joints, tab.base), tab.com, atol=1e-12)


def test_static_pose_zmp_is_com_projection(robot_ff, rng):
    from robonova.dynamics.zmp import com_and_zmp

    q = np.zeros((5, 18))
    q[:, 8:] = rng.uniform(-0.3, 0.3, (5, 10))
    base = rng.uniform(-0.1, 0.1, (5, 3)) + [0, 0, 0.17]
    zero, soles = np.zeros_like(q), np.zeros((5, 3))  # the soles are not read
    com, zmp = com_and_zmp(robot_ff, Motion(t=np.arange(5.0), base=base, dbase=soles, ddbase=soles, q=q, dq=zero,
                                            ddq=zero, phase=["double"] * 5, l_sole=soles, r_sole=soles))
    np.testing.assert_allclose(zmp, com[:, :2], atol=1e-12)


def test_zmp_from_centroidal_dynamics_includes_angular_momentum(robot_ff):
    """Independent check: the ZMP from the table's finite-difference CoM acceleration and
    angular momentum (Pinocchio's dhg) agrees with the planner's to sample accuracy."""
    from robonova.dynamics.zmp import finite_differences, zmp_from_rates

    tab = plan.plan(THESIS.replace(steps=1, sample_period=0.005))
    dq, ddq = finite_differences(tab.t, tab.joints)
    db, ddb = finite_differences(tab.t, tab.base)
    com, dh = robot_ff.centroidal_rate(tab.joints, dq, ddq, tab.base, db, ddb)
    zmp = zmp_from_rates(com, dh, robot_ff.mass)
    err = np.abs(zmp - tab.zmp).max(axis=1)[3:-3]
    # equal to 10 µm away from the knots, where the table's differences smear the jumps
    # of acceleration over a few samples
    assert np.quantile(err, 0.9) < 1e-5 and err.max() < 5e-3
    # the cart-table model (no angular momentum, no vertical CoM motion) differs measurably
    cart = com[:, :2] - com[:, 2:3] / 9.81 * dh[:, :2] / robot_ff.mass
    assert np.abs(cart - zmp).max() > 1e-4


def test_thesis_preset_tips_and_default_does_not():
    """Issue 3 benchmark note: the thesis's walk has a negative ZMP margin; the default not."""
    thesis = plan.plan(THESIS).summary.min_zmp_margin.value
    default = plan.plan(params.load_preset("default")).summary.min_zmp_margin.value
    assert thesis < 0 < default


def test_unreachable_mid_plan_names_leg_time_distance():
    # passes the parameter bounds (support leg) but the swing leg cannot reach mid-swing
    p = THESIS.replace(body_overshoot=0.05, foot_separation=0.15)
    with pytest.raises(robonova.PlanningError) as e:
        plan.plan(p)
    msg = str(e.value)
    assert "leg out of reach at t = " in msg and " mm " in msg
