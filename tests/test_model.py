"""The model contract: URDF FK = K-K chains = the thesis's closed forms (docs/model.md)."""

import numpy as np
import pytest

import robonova
from robonova.joints import NAMES as JOINT_NAMES
from robonova.robot import kk, masses

L = kk.LENGTHS
FLIP = np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0.0]])  # frame 10 -> sole (z up)


def q_of(**joints):
    q = np.zeros(18)
    for name, v in joints.items():
        q[JOINT_NAMES.index(name)] = v
    return q


def test_joint_names_are_the_contract():
    assert JOINT_NAMES == (
        "head_yaw", "head_pitch", "l_shoulder_pitch", "l_shoulder_roll", "l_elbow",
        "r_shoulder_pitch", "r_shoulder_roll", "r_elbow", "l_hip_roll", "l_hip_pitch", "l_knee",
        "l_ankle_pitch", "l_ankle_roll", "r_hip_roll", "r_hip_pitch", "r_knee", "r_ankle_pitch",
        "r_ankle_roll")


def test_thesis_example_eq_2_38(robot):
    """docs/model.md: left leg at 10, 20, -30, 40, -10 degrees."""
    deg = np.radians([10, 20, -30, 40, -10])
    q = q_of(**{f"l_{j}": v for j, v in zip(robonova.ik.LEG_JOINTS, deg)})
    T = robot.frame_placement(q, "l_sole")
    np.testing.assert_allclose(T[:3, 3] * 1000, [-37.5477, 58.4243, -184.5448], atol=1e-4)
    R10 = T[:3, :3] @ FLIP.T
    np.testing.assert_allclose(R10, [[-0.4924, -0.0868, 0.8660], [-0.0229, 0.9960, 0.0868],
                                     [-0.8701, 0.0229, -0.4924]], atol=1e-4)


def test_zero_pose_hangs_straight(robot):
    q = np.zeros(18)
    for side, s in (("l", 1), ("r", -1)):
        np.testing.assert_allclose(robot.frame_placement(q, f"{side}_sole")[:3, 3], [0, s * 0.028, -0.1984], atol=1e-12)
        np.testing.assert_allclose(robot.frame_placement(q, f"{side}_sole")[:3, :3], np.eye(3), atol=1e-12)
        np.testing.assert_allclose(robot.frame_placement(q, f"{side}_hand")[:3, 3], [0, s * 0.073, -0.0723], atol=1e-12)


def _eq_2_7(s, t1, t2, t3):
    c1, s1, c23, s23 = np.cos(t1), np.sin(t1), np.cos(t2 + t3), np.sin(t2 + t3)
    reach = L["l4"] * np.cos(t2) + L["l5"] * c23
    R = np.array([[-c23 * s1, s1 * s23, c1], [s23, c23, 0 * t1], [-c1 * c23, c1 * s23, -s1]])
    p = np.array([-s1 * reach, s * L["l2"] + L["l4"] * np.sin(t2) + L["l5"] * s23, L["l3"] - c1 * reach])
    return R, p


def _eq_2_8(s, t4, t5, t6, t7, t8):
    """Eq. 2.8 with a_ij read as column i, row j (docs/model.md)."""
    c, sn = np.cos, np.sin
    t567 = t5 + t6 + t7
    a = {
        11: -c(t8) * sn(t567), 12: c(t567) * c(t8) * sn(t4) + c(t4) * sn(t8),
        13: -c(t4) * c(t567) * c(t8) + sn(t4) * sn(t8),
        21: sn(t8) * sn(t567), 22: c(t4) * c(t8) - c(t567) * sn(t8) * sn(t4),
        23: sn(t4) * c(t8) + c(t567) * sn(t8) * c(t4),
        31: c(t567), 32: sn(t4) * sn(t567), 33: -c(t4) * sn(t567),
    }
    chain = L["l7"] + L["l8"] * c(t5) + L["l9"] * c(t5 + t6) + L["l10"] * c(t567) + L["l11"] * c(t567) * c(t8)
    p = [-L["l8"] * sn(t5) - (L["l9"] * sn(t5 + t6) + (L["l10"] + L["l11"] * c(t8)) * sn(t567)),
         L["l6"] * s + chain * sn(t4) + L["l11"] * c(t4) * sn(t8),
         -c(t4) * chain + L["l11"] * sn(t4) * sn(t8)]
    R = np.array([[a[11], a[21], a[31]], [a[12], a[22], a[32]], [a[13], a[23], a[33]]])
    return R, np.array(p)


@pytest.mark.parametrize("side,s", [("l", 1), ("r", -1)])
def test_closed_forms_eq_2_7_and_2_8_against_pinocchio(robot, rng, side, s):
    for _ in range(20):
        qa = rng.uniform(-1.5, 1.5, 3)
        ql = rng.uniform(-1.5, 1.5, 5)
        q = q_of(**{f"{side}_{j}": v for j, v in zip(robonova.ik.ARM_JOINTS, qa)},
                 **{f"{side}_{j}": v for j, v in zip(robonova.ik.LEG_JOINTS, ql)})
        R, p = _eq_2_7(s, *qa)
        T = robot.frame_placement(q, f"{side}_hand")
        np.testing.assert_allclose(T[:3, 3], p, atol=1e-10)
        np.testing.assert_allclose(T[:3, :3], R, atol=1e-10)
        R, p = _eq_2_8(s, *ql)
        T = robot.frame_placement(q, f"{side}_sole")
        np.testing.assert_allclose(T[:3, 3], p, atol=1e-10)
        np.testing.assert_allclose(T[:3, :3] @ FLIP.T, R, atol=1e-10)


def _elementary_product(rows, q):
    """An independent K-K product: Rz(β) Tz(b) Rx(α) Tx(d) Rz(θ) Tz(r) as six 4x4 matrices."""
    def Rz(a):
        T = np.eye(4)
        T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        return T

    def Rx(a):
        T = np.eye(4)
        T[1:3, 1:3] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        return T

    def Tr(axis, v):
        T = np.eye(4)
        T[axis, 3] = v
        return T

    T = np.eye(4)
    for r in rows:
        theta = r.theta0 + (q[r.joint] if r.joint else 0.0)
        T = T @ Rz(r.beta) @ Tr(2, r.b) @ Rx(r.alpha) @ Tr(0, r.d) @ Rz(theta) @ Tr(2, r.r)
        if r.post_ry:
            c, sn = np.cos(r.post_ry), np.sin(r.post_ry)
            Ry = np.eye(4)
            Ry[:3, :3] = [[c, 0, sn], [0, 1, 0], [-sn, 0, c]]
            T = T @ Ry
    return T


@pytest.mark.parametrize("frame", ["camera", "l_hand", "r_hand", "l_sole", "r_sole",
                                   "l_forearm", "r_thigh", "neck"])
def test_urdf_fk_equals_kk_product(robot, rng, frame):
    for q in rng.uniform(-np.pi, np.pi, (25, 18)):
        expected = _elementary_product(kk.chain_rows(frame), dict(zip(JOINT_NAMES, q)))
        np.testing.assert_allclose(robot.frame_placement(q, frame), expected, atol=1e-9)
        np.testing.assert_allclose(kk.fk(frame, dict(zip(JOINT_NAMES, q))), expected, atol=1e-12)


def test_vectorised_fk_matches_loop(rng):
    Q = rng.uniform(-1, 1, (7, 18))
    T = kk.fk("r_sole", dict(zip(JOINT_NAMES, Q.T)))
    for i in range(7):
        np.testing.assert_allclose(T[i], kk.fk("r_sole", dict(zip(JOINT_NAMES, Q[i]))), atol=1e-15)


@pytest.mark.parametrize("frame", ["l_sole", "r_hand", "camera"])
def test_frame_jacobian_against_finite_differences(robot, rng, frame):
    q = rng.uniform(-1, 1, 18)
    J = robot.frame_jacobian(q, frame)
    T0 = robot.frame_placement(q, frame)
    h = 1e-6
    for i in range(18):
        dq = np.zeros(18)
        dq[i] = h
        Tp, Tm = robot.frame_placement(q + dq, frame), robot.frame_placement(q - dq, frame)
        np.testing.assert_allclose(J[:3, i], (Tp[:3, 3] - Tm[:3, 3]) / (2 * h), atol=1e-8)
        dR = (Tp[:3, :3] - Tm[:3, :3]) / (2 * h) @ T0[:3, :3].T  # skew(ω)
        np.testing.assert_allclose(J[3:, i], [dR[2, 1], dR[0, 2], dR[1, 0]], atol=1e-8)


def test_com_is_mass_weighted_sum_and_jacobian(robot, rng):
    table = masses.load()
    q = rng.uniform(-1, 1, 18)
    total, moment = 0.0, np.zeros(3)
    for link, e in table.items():
        T = np.eye(4) if link == "torso" else robot.frame_placement(q, link)
        moment += e.mass * (T[:3, :3] @ np.array(e.com) + T[:3, 3])
        total += e.mass
    np.testing.assert_allclose(robot.mass, total, rtol=1e-12)
    np.testing.assert_allclose(robot.com(q), moment / total, atol=1e-12)
    J = robot.com_jacobian(q)
    h = 1e-6
    for i in range(18):
        dq = np.zeros(18)
        dq[i] = h
        np.testing.assert_allclose(J[:, i], (robot.com(q + dq) - robot.com(q - dq)) / (2 * h), atol=1e-9)


def test_mass_model_is_sourced_and_near_published_total():
    table = masses.load()
    assert all(e.source for e in table.values())
    assert set(table) == set(masses.moving_links())
    assert abs(masses.total_mass(table) - 1.6) < 0.05  # the kit's quoted 1.6 kg


def test_limits_velocity_effort(robot):
    assert robot.velocity_limit == pytest.approx(np.full(18, np.radians(364.5)))
    assert robot.effort_limit == pytest.approx(np.full(18, 7.4 * 9.80665 / 100))
    lim = robot.limits()
    assert lim["l_knee"][0] == pytest.approx(0.0) and lim["r_knee"][0] == pytest.approx(0.0)
    assert np.all(robot.lower < robot.upper)
    # servo range ±95° through the default calibration bounds every joint
    for j, (lo, hi) in lim.items():
        assert hi - lo <= np.radians(190) + 1e-12, j
    # roll joints mirror
    assert lim["r_hip_roll"] == pytest.approx((-lim["l_hip_roll"][1], -lim["l_hip_roll"][0]))


def test_sole_rectangle_in_sole_plane(robot):
    for side in ("left", "right"):
        rect = robot.sole_rectangle(side)
        assert rect.shape == (4, 2)
        np.testing.assert_allclose(np.ptp(rect, axis=0), [0.084, 0.048], atol=1e-12)


def test_free_flyer_base_moves_everything(robot_ff, rng):
    q = rng.uniform(-1, 1, 18)
    base = np.array([0.1, -0.2, 0.17])
    T = robot_ff.frame_placement(q, "l_sole", base_position=base)
    T0 = robonova.load().frame_placement(q, "l_sole")
    np.testing.assert_allclose(T[:3, 3], T0[:3, 3] + base, atol=1e-12)
    np.testing.assert_allclose(robot_ff.com(q, base), robonova.load().com(q) + base, atol=1e-12)


def test_configuration_maps_both_ways(robot, robot_ff, rng):
    q = rng.uniform(-1, 1, (4, 18))
    for r in (robot, robot_ff):
        np.testing.assert_array_equal(r.joints_of(r.q(q)), q)
    assert robot_ff.q(q[0], [0.1, 0.2, 0.3])[:7].tolist() == [0.1, 0.2, 0.3, 0, 0, 0, 1]


def test_clamped_cubic_is_scipys(rng):
    from scipy.interpolate import CubicSpline

    from robonova.interp import ClampedCubic

    t = np.cumsum(rng.uniform(0.01, 0.1, 40))
    y = rng.normal(size=(40, 3))
    x = np.r_[t[0] - 1, np.linspace(t[0], t[-1], 501), t[-1] + 1]  # clamped to the span outside
    ref = CubicSpline(t, y, axis=0, bc_type="clamped")
    for nu, tol in ((0, 1e-12), (1, 1e-10), (2, 1e-8)):
        np.testing.assert_allclose(ClampedCubic(t, y)(x[1:-1], nu), ref(x[1:-1], nu), atol=tol)
    np.testing.assert_allclose(ClampedCubic(t, y)(x[[0, -1]]), y[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(ClampedCubic(t, y)(t[[0, -1]], 1), 0.0, atol=1e-12)  # at rest at both ends
