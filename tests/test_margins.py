"""Margins: vectorised K-K Jacobians vs Pinocchio; the true and false singularities of docs/model.md."""

import numpy as np
import pytest

from robonova import ik, margins
from robonova.joints import NAMES as JOINT_NAMES


def q_of(**joints):
    q = np.zeros(18)
    for name, v in joints.items():
        q[JOINT_NAMES.index(name)] = v
    return q


@pytest.mark.parametrize("limb,frame", [("left_leg", "l_sole"), ("right_leg", "r_sole"),
                                        ("left_arm", "l_hand"), ("right_arm", "r_hand")])
def test_vectorised_jacobian_equals_pinocchio(robot, rng, limb, frame):
    Q = rng.uniform(-1.5, 1.5, (30, 18))
    J = margins.limb_jacobian(limb, Q)
    idx = [JOINT_NAMES.index(j) for j in margins.limb_joint_names(limb)]
    for i, q in enumerate(Q):
        np.testing.assert_allclose(J[i], robot.frame_jacobian(q, frame)[:, idx], atol=1e-10)


def test_singular_margin_is_smallest_singular_value(rng):
    Q = rng.uniform(-1.5, 1.5, (20, 18))
    J = margins.limb_jacobian("left_leg", Q)
    J[:, 3:] *= margins.LEG_SCALE
    np.testing.assert_allclose(margins.singular_margin("left_leg", Q),
                               np.linalg.svd(J, compute_uv=False)[:, -1], atol=1e-10)


def crouch(side="l", **extra):
    t = ik.leg_ik("left" if side == "l" else "right", [0.0, (1 if side == "l" else -1) * 0.028, -0.17])
    return q_of(**{f"{side}_{j}": v for j, v in zip(ik.LEG_JOINTS, t)}, **extra)


def test_true_singularities_are_small():
    straight = q_of(l_hip_pitch=0.3, l_knee=0.0, l_ankle_pitch=-0.3)
    assert margins.singular_margin("left_leg", straight)[0] < 1e-8
    labels, m = margins.explain("left_leg", straight)
    assert labels[0] == "knee straight" and m[0] < 1e-12
    elbow = q_of(l_shoulder_pitch=0.4, l_shoulder_roll=0.3, l_elbow=0.0)
    assert margins.singular_margin("left_arm", elbow)[0] < 1e-8
    assert margins.explain("left_arm", elbow)[0][0] == "elbow straight"
    # hand on the shoulder-pitch axis (eq. 2.70): elbow bent, hand level with the shoulder
    p = np.array([0.0, 0.073 + 0.08, 0.0655])
    t = ik.arm_ik("left", p, branch="positive")
    on_axis = q_of(**{f"l_{j}": v for j, v in zip(ik.ARM_JOINTS, t)})
    assert margins.singular_margin("left_arm", on_axis)[0] < 1e-8
    labels, m = margins.explain("left_arm", on_axis)
    assert labels[0] == "end point on the first joint's axis" and m[0] < 1e-9


@pytest.mark.parametrize("extra", [
    {},  # θ5 + θ6 + θ7 = 0 holds for every flat-sole pose
    {"l_hip_roll": 0.0, "l_ankle_roll": 0.0},
    {"l_hip_roll": np.pi / 2},
    {"l_ankle_roll": 0.4},
])
def test_thesis_false_leg_conditions_keep_full_rank(extra):
    q = crouch("l")
    for k, v in extra.items():
        q[JOINT_NAMES.index(k)] = v
    assert margins.singular_margin("left_leg", q)[0] > 0.01


@pytest.mark.parametrize("t1", [0.0, np.pi / 2])
def test_thesis_false_arm_conditions_keep_full_rank(t1):
    q = q_of(l_shoulder_pitch=t1, l_shoulder_roll=0.3, l_elbow=1.0)
    assert margins.singular_margin("left_arm", q)[0] > 0.01


def test_joint_limit_margin(robot):
    q = np.zeros((2, 18))
    q[1, JOINT_NAMES.index("l_knee")] = -0.1
    m = margins.joint_limit_margin(q, robot.lower, robot.upper)
    k = JOINT_NAMES.index("l_knee")
    assert m[0, k] == pytest.approx(0.0) and m[1, k] == pytest.approx(-0.1)
    assert np.all(m[0] >= 0)


def test_zmp_margin_fast_path_equals_brute_force_hull(rng):
    from robonova.dynamics.support import hull_margin, support_points, zmp_margin

    rect = np.array([[-0.042, -0.024], [0.042, -0.024], [0.042, 0.024], [-0.042, 0.024]])
    n = 400
    runs = np.repeat(np.arange(20), 20)  # 20 phases of 20 samples: the fast path's runs
    phase = rng.choice(["double", "left", "right"], 20)[runs]
    holds = rng.uniform(-0.05, 0.05, (5, 2))  # a few footholds
    l_xy = holds[rng.integers(0, 5, 20)][runs] + [0, 0.028]
    r_xy = holds[rng.integers(0, 5, 20)][runs] - [0, 0.028]
    zmp = rng.uniform(-0.12, 0.12, (n, 2))
    fast = zmp_margin(zmp, phase, l_xy, r_xy, rect, rect)
    mixed = zmp_margin(zmp, phase[rng.permutation(n)], l_xy, r_xy, rect, rect)  # no runs: brute force
    assert np.isfinite(mixed).all()
    brute = hull_margin(support_points(phase, l_xy, r_xy, rect, rect), zmp)
    np.testing.assert_allclose(fast, brute, atol=1e-12)
    # a point in a single-support rectangle: distance to its nearest edge
    m = zmp_margin(np.array([[0.01, 0.028 + 0.02]]), np.array(["left"]), np.array([[0.0, 0.028]]),
                   np.array([[0.0, -0.028]]), rect, rect)
    assert m[0] == pytest.approx(0.004)


def test_convex_hull_against_scipy(rng):
    from scipy.spatial import ConvexHull

    from robonova.dynamics.support import convex_hull

    for _ in range(50):
        pts = rng.uniform(-1, 1, (8, 2))
        pts[rng.integers(0, 8)] = pts[0]  # duplicates are allowed
        mine = convex_hull(pts)
        ref = pts[ConvexHull(pts).vertices]
        assert len(mine) == len(ref)
        assert set(map(tuple, np.round(mine, 9))) == set(map(tuple, np.round(ref, 9)))
        area = 0.5 * np.sum(mine[:, 0] * np.roll(mine[:, 1], -1) - np.roll(mine[:, 0], -1) * mine[:, 1])
        assert area > 0  # counter-clockwise
    rect = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    assert len(convex_hull(np.vstack([rect, rect + [0.5, 0]]))) == 4  # collinear points dropped
