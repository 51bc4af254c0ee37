"""Analytic IK: round trips through Pinocchio, errors, and the CasADi twin."""

import casadi as ca
import numpy as np
import pytest

import robonova
from robonova import ik
from robonova.joints import NAMES as JOINT_NAMES

SIDES = [("left", "l"), ("right", "r")]


def random_flat_legs(rng, n):
    """Knee-forward leg configurations with the sole flat (θ8 = -θ4, θ5 + θ6 + θ7 = 0)."""
    t4 = rng.uniform(-0.5, 0.5, n)
    t5 = rng.uniform(-1.2, 0.6, n)
    t6 = rng.uniform(0.05, 2.4, n)
    return np.stack([t4, t5, t6, -t5 - t6, -t4], axis=-1)


def full(side_prefix, joints, values):
    q = np.zeros(values.shape[:-1] + (18,))
    for j, col in zip(joints, np.moveaxis(values, -1, 0)):
        q[..., JOINT_NAMES.index(f"{side_prefix}_{j}")] = col
    return q


@pytest.mark.parametrize("side,p", SIDES)
def test_leg_round_trip_through_pinocchio(robot, rng, side, p):
    angles = random_flat_legs(rng, 300)
    targets = robot.frame_placement(full(p, ik.LEG_JOINTS, angles), f"{p}_sole")[:, :3, 3]
    sol = ik.leg_ik(side, targets)
    assert sol.shape == (300, 5)
    T = robot.frame_placement(full(p, ik.LEG_JOINTS, sol), f"{p}_sole")
    np.testing.assert_allclose(T[:, :3, 3], targets, atol=1e-9)
    np.testing.assert_allclose(T[:, :3, :3], np.broadcast_to(np.eye(3), (300, 3, 3)), atol=1e-9)
    np.testing.assert_allclose(sol, angles, atol=1e-9)  # the knee-forward branch is unique


def test_leg_single_target_shape_and_flat_identities():
    q = ik.leg_ik("left", [0.01, 0.03, -0.17])
    assert q.shape == (5,)
    assert q[2] > 0  # knee forward
    assert q[4] == pytest.approx(-q[0]) and q[1] + q[2] + q[3] == pytest.approx(0, abs=1e-12)


@pytest.mark.parametrize("side,p", SIDES)
def test_arm_round_trip_both_branches(robot, rng, side, p):
    angles = rng.uniform(-1.5, 1.5, (200, 3))
    targets = robot.frame_placement(full(p, ik.ARM_JOINTS, angles), f"{p}_hand")[:, :3, 3]
    both = ik.arm_ik(side, targets, branch="both")
    assert both.shape == (2, 200, 3)
    for sol in both:
        T = robot.frame_placement(full(p, ik.ARM_JOINTS, sol), f"{p}_hand")
        np.testing.assert_allclose(T[:, :3, 3], targets, atol=1e-9)
    # where the start is in the thesis's θ1 family (the arm's reach l4 c2 + l5 c23 > 0),
    # one of the two branches is the configuration we started from
    family = ik._L["l4"] * np.cos(angles[:, 1]) + ik._L["l5"] * np.cos(angles[:, 1] + angles[:, 2]) > 1e-3
    d = np.minimum(np.abs(both[0] - angles).max(-1), np.abs(both[1] - angles).max(-1))
    assert family.sum() > 50 and np.all(d[family] < 1e-9)


def test_arm_default_branch_is_inside_limits(robot, rng):
    angles = rng.uniform(-1.2, 1.2, (100, 3))
    angles[:, 1] = np.abs(angles[:, 1])  # left shoulder roll within [-15°, 95°]
    targets = robot.frame_placement(full("l", ik.ARM_JOINTS, angles), "l_hand")[:, :3, 3]
    sol = ik.arm_ik("left", targets)
    lim = robot.limits()
    for i, j in enumerate(ik.ARM_JOINTS):
        lo, hi = lim[f"l_{j}"]
        assert np.all((sol[:, i] >= lo) & (sol[:, i] <= hi))


def test_unreachable_leg_names_side_target_and_distance():
    with pytest.raises(robonova.Unreachable) as e:
        ik.leg_ik("right", [0.0, -0.028, -0.25])
    err = e.value
    assert isinstance(err, robonova.RobonovaError) and isinstance(err, ValueError)
    assert err.limb == "right leg" and err.index is None
    # the pitch chain spans 0.25 - 0.012 - 0.08 = 0.158 m > l8 + l9 = 0.1064 m
    assert err.excess == pytest.approx(0.158 - 0.1064, abs=1e-12)
    assert "right leg" in str(err) and "51.6 mm out of reach" in str(err)


def test_unreachable_counts_and_first_index():
    pts = np.tile([0.0, 0.028, -0.17], (10, 1))
    pts[[3, 7], 2] = -0.3
    with pytest.raises(robonova.Unreachable) as e:
        ik.leg_ik("left", pts)
    assert e.value.count == 2 and e.value.index == 3
    assert "2 targets out of reach, first at index 3" in str(e.value)


def test_unreachable_arm():
    with pytest.raises(robonova.Unreachable) as e:
        ik.arm_ik("left", [0.0, 0.073, -0.2])
    assert e.value.limb == "left arm" and e.value.excess > 0


@pytest.mark.parametrize("bad", [[np.nan, 0, -0.17], [0, 0], [[0, 0, 0, 0]], "abc", np.zeros((2, 2, 3))])
def test_bad_inputs_raise_robonova_errors(bad):
    with pytest.raises(robonova.InvalidInput):
        ik.leg_ik("left", bad)
    with pytest.raises(robonova.InvalidInput):
        ik.arm_ik("left", bad)


def test_bad_side():
    with pytest.raises(robonova.InvalidInput):
        ik.leg_ik("middle", [0, 0, -0.17])


def test_casadi_twin_equals_numpy(rng):
    x = ca.SX.sym("x", 3)
    for side in ("left", "right"):
        f = ca.Function("leg", [x], [ca.vertcat(*ik.leg_ik_expr(side, x[0], x[1], x[2]))])
        g = ca.Function("arm", [x], [ca.vertcat(*ik.arm_ik_expr(side, x[0], x[1], x[2], -1.0))])
        s = 1 if side == "left" else -1
        for _ in range(20):
            p = np.array([0.0, s * 0.03, -0.16]) + rng.uniform(-0.02, 0.02, 3)
            np.testing.assert_allclose(np.array(f(p)).ravel(), ik.leg_ik(side, p), atol=1e-14)
            a = np.array([0.03, s * 0.12, -0.02]) + rng.uniform(-0.01, 0.01, 3)
            np.testing.assert_allclose(np.array(g(a)).ravel(), ik.arm_ik(side, a, branch="negative"), atol=1e-14)
