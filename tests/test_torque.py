"""Joint torques (robonova.dynamics.torque): statics by hand, Pinocchio's RNEA with external forces,
the double-support split against an independent QP, the table entry point, servo targets."""

import json
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog, minimize

import robonova
from robonova import ik
from robonova.dynamics import contact, torque
from robonova.errors import InvalidInput, ModelError
from robonova.joints import NAMES as JOINT_NAMES
from robonova.motion import Motion
from robonova.planners import params, plan, walk
from robonova.robot import GRAVITY, kk
from robonova.robot.robot_data import load as load_robot_data

SERVO = load_robot_data().servo
LEG = torque.LEG
H = 1e-4  # s, central differences of the random test motions


@pytest.fixture(scope="module")
def default_walk(robot_ff):
    # the walk the issue measured: the thesis's gait with 60 % double support, h = 17 cm (the
    # shipped default before its knee was straightened for torque)
    p = params.load_preset("default").replace(body_height=0.17, hip_rise=0.005, foot_height=0.02,
                                              body_overshoot=0.002)
    table = plan.plan(p, robot_ff)
    m = plan.joint_motion(p, table.t)
    prof = torque.torque_profile(robot_ff, m)
    return table, (m, m.q, m.dq, m.ddq, m.dbase, m.ddbase), prof


def motion(rng, soles, base0, acc=0.0, arms=0.0):
    """A motion with the soles fixed in the world: the base at base0 with a random velocity and
    acceleration (m/s²) up to ``acc``, the legs from the IK, arms and head at random angles."""
    v = rng.uniform(-0.05, 0.05, 3) if acc else np.zeros(3)
    a = rng.uniform(-acc, acc, 3)
    rest = np.zeros(18)
    rest[:8] = rng.uniform(-arms, arms, 8)
    qs = []
    for dt in (-H, 0.0, H):
        b = base0 + v * dt + 0.5 * a * dt * dt
        q = rest.copy()
        for side in ("left", "right"):
            q[LEG[side]] = ik.leg_ik(side, soles[side] - b)
        qs.append(q)
    return base0, v, a, qs[1], (qs[2] - qs[0]) / (2 * H), (qs[2] - 2 * qs[1] + qs[0]) / H**2


def profile_of(robot_ff, samples, phase, soles):
    b, v, a, q, dq, ddq = (np.array(x) for x in zip(*samples))
    n = len(b)
    return torque.torque_profile(robot_ff, Motion(
        t=np.arange(n) * 0.01, base=b, dbase=v, ddbase=a, q=q, dq=dq, ddq=ddq, phase=[phase] * n,
        l_sole=np.array([s["left"] for s in soles]), r_sole=np.array([s["right"] for s in soles])))


def random_feet(rng):
    return {"left": np.array([rng.uniform(-0.03, 0.03), 0.028 + rng.uniform(0, 0.01), 0.0]),
            "right": np.array([rng.uniform(-0.03, 0.03), -0.028 - rng.uniform(0, 0.01), 0.0])}


# --- statics by hand ----------------------------------------------------------------------


def static_torques(robot_ff, q, base, stance):
    """tau_j = z_j . sum (c_i - o_j) x (m_i g up) over the links beyond joint j (away from the
    torso), or minus the same over the links on the torso side for the stance leg's joints,
    with the K-K chains and the URDF's masses (no Pinocchio dynamics)."""
    qd = dict(zip(JOINT_NAMES, q))
    by_joint = {r.joint: r.frame for r in kk.rows() if r.joint}
    links = []
    m = robot_ff.model
    for jid in range(1, m.njoints):
        frame = "torso" if m.names[jid] == "root_joint" else by_joint[m.names[jid]]
        T = np.eye(4) if frame == "torso" else kk.fk(frame, qd)
        lever = np.asarray(m.inertias[jid].lever)
        chain = set() if frame == "torso" else {r.joint for r in kk.chain_rows(frame) if r.joint}
        links.append((float(m.inertias[jid].mass), base + T[:3, :3] @ lever + T[:3, 3], chain))
    out = np.empty(18)
    for j, name in enumerate(JOINT_NAMES):
        T = kk.fk(by_joint[name], qd)
        z, o = T[:3, 2], base + T[:3, 3]
        stance_leg = stance is not None and name.startswith(stance[0] + "_") and j in LEG[stance]
        picked = [(mass, c) for mass, c, chain in links if (name in chain) != stance_leg]
        moment = sum(np.cross(c - o, [0.0, 0.0, mass * GRAVITY]) for mass, c in picked)
        out[j] = (-1 if stance_leg else 1) * z @ moment
    return out


@pytest.mark.parametrize("stance", ["left", "right"])
def test_still_single_support_equals_statics(robot_ff, rng, stance):
    for _ in range(5):
        feet = random_feet(rng)
        swing = "right" if stance == "left" else "left"
        base = feet[stance] + [rng.uniform(-0.02, 0.02), -0.028 * (1 if stance == "left" else -1), 0.165]
        feet[swing] = base + [rng.uniform(-0.03, 0.03), 0.03 * (1 if swing == "left" else -1), -0.14]
        sample = motion(rng, feet, base, arms=1.0)
        prof = profile_of(robot_ff, [sample], stance, [feet])
        np.testing.assert_allclose(prof.tau[0], static_torques(robot_ff, sample[3], base, stance), atol=1e-6)
        # at rest the stance foot's centre of pressure is under the CoM
        np.testing.assert_allclose(prof.cop[stance][0], robot_ff.com(sample[3], base)[:2], atol=1e-9)


# --- Pinocchio's RNEA with the split as external forces -----------------------------------


def rnea_with_contacts(robot_ff, prof, base, v, a, q, dq, ddq, i):
    """Pinocchio's RNEA (armature set) with the profile's foot wrenches as fext: (tau (18), base rows (6))."""
    m = pin.Model(robot_ff.model)
    m.armature[robot_ff._vidx] = SERVO.armature
    d = m.createData()
    Q = robot_ff.q(q[i], base[i])
    pin.framesForwardKinematics(m, d, Q)
    fext = pin.StdVec_Force()
    for _ in range(m.njoints):
        fext.append(pin.Force.Zero())
    for side in ("left", "right"):
        fid = m.getFrameId(f"{side[0]}_sole")
        jid = m.frames[fid].parentJoint
        at_sole = pin.SE3(np.eye(3), d.oMf[fid].translation)
        w = prof.wrench[side][i]
        fext[jid] = fext[jid] + d.oMi[jid].actInv(at_sole.act(pin.Force(w[:3], w[3:])))
    tau = pin.rnea(m, d, Q, robot_ff.v(dq[i], v[i]), robot_ff.v(ddq[i], a[i]), fext)
    return tau[robot_ff._vidx], tau[:6]


def test_walk_torques_equal_rnea_with_fext_and_balance_exactly(robot_ff, default_walk):
    table, (task, q, dq, ddq, db, ddb), prof = default_walk
    assert {"double", "left", "right"} <= set(task.phase)
    for i in range(0, len(table.t), 3):
        tau, base_rows = rnea_with_contacts(robot_ff, prof, task.base, db, ddb, q, dq, ddq, i)
        np.testing.assert_allclose(prof.tau[i], tau, atol=1e-9)
        np.testing.assert_allclose(base_rows, 0.0, atol=1e-9)  # the feet supply the total wrench
        swing = {"left": "right", "right": "left"}.get(task.phase[i])
        if swing:
            assert np.all(prof.wrench[swing][i] == 0.0)


def test_double_support_split_respects_the_cones(robot_ff, default_walk):
    table, _, prof = default_walk
    dbl = table.phase == "double"
    assert not prof.infeasible.any()
    for side in ("left", "right"):
        C, c = contact.contact_cone(robot_ff.sole_rectangle(side))
        r = np.zeros((dbl.sum(), 3))
        r[:, :2] = -c  # sole point - rectangle centre (sole frame = world axes)
        w = contact.transport(prof.wrench[side][dbl], r)
        assert (w @ C.T).min() >= -1e-9
        assert (w[:, 2] > 0).all()


def test_contact_cone_equals_its_generators(robot_ff, rng):
    """The face form (Caron et al.) against the span of the corners' friction pyramids."""
    rect = robot_ff.sole_rectangle("left")
    mu = 0.5
    C, c = contact.contact_cone(rect, mu)
    u = mu / np.sqrt(2)
    gens = []
    for corner in rect - c:
        p = np.r_[corner, 0.0]
        for fx, fy in ((u, u), (u, -u), (-u, u), (-u, -u)):  # the pyramid's edges
            f = np.array([fx, fy, 1.0])
            gens.append(np.r_[f, np.cross(p, f)])
    G = np.array(gens).T  # (6, 16)
    inside = G @ rng.exponential(size=(16, 200))
    assert (C @ inside).min() >= -1e-12  # every wrench the pressure can make is in the face form
    w0 = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # and the face form is no larger: along random
    for _ in range(100):  # rays from w0, 1 % inside its boundary is in the span, 1 % out is not
        d = rng.normal(size=6) * [0.5, 0.5, 0.0, 0.03, 0.03, 0.02]
        cd = C @ d
        t_h = np.min(-(C @ w0)[cd < 0] / cd[cd < 0])
        for t, expected in ((0.99 * t_h, True), (1.01 * t_h, False)):
            w = w0 + t * d
            lp = linprog(np.zeros(16), A_eq=G, b_eq=w, bounds=(0, None), method="highs")
            assert (lp.status == 0) == expected, (w, t_h)


# --- the split against an independent QP --------------------------------------------------


def slsqp_split(robot_ff, base, v, a, q, dq, ddq, mu=torque.DEFAULT_MU):
    """Least-torque split by SLSQP on both feet's wrenches (12 variables) with the balance as
    6 equality constraints, torques from Pinocchio's RNEA and frame Jacobians."""
    m = pin.Model(robot_ff.model)
    m.armature[robot_ff._vidx] = SERVO.armature
    d = m.createData()
    Q = robot_ff.q(q, base)
    tau0 = pin.rnea(m, d, Q, robot_ff.v(dq, v), robot_ff.v(ddq, a))
    pin.computeJointJacobians(m, d, Q)
    pin.framesForwardKinematics(m, d, Q)
    J = [pin.getFrameJacobian(m, d, m.getFrameId(f), pin.LOCAL_WORLD_ALIGNED) for f in ("l_sole", "r_sole")]
    cones = [contact.contact_cone(robot_ff.sole_rectangle(s), mu)[0] for s in ("left", "right")]
    legs = robot_ff._vidx[LEG["left"] + LEG["right"]]
    s = SERVO.stall_torque()

    def tau(x):
        return tau0 - J[0].T @ x[:6] - J[1].T @ x[6:]

    res = minimize(lambda x: 0.5 * np.sum((tau(x)[legs] / s) ** 2), np.tile([0, 0, tau0[2] / 2, 0, 0, 0], 2),
                   method="SLSQP", options={"ftol": 1e-15, "maxiter": 1000},
                   constraints=[{"type": "eq", "fun": lambda x: tau(x)[:6]},
                                {"type": "ineq", "fun": lambda x: np.r_[cones[0] @ x[:6], cones[1] @ x[6:]]}])
    return res, tau(res.x)[robot_ff._vidx]


def test_split_equals_an_independent_qp(robot_ff, rng):
    samples, feet = [], []
    while len(samples) < 8:
        f = random_feet(rng)
        base = np.r_[(f["left"][:2] + f["right"][:2]) / 2, 0.165] + rng.uniform(-1, 1, 3) * [0.03, 0.03, 0.005]
        samples.append(motion(rng, f, base, acc=2.0, arms=0.5))
        feet.append(f)
    prof = profile_of(robot_ff, samples, "double", feet)
    active = 0
    for i, smp in enumerate(samples):
        res, ref = slsqp_split(robot_ff, *smp)
        if not res.success:  # no admissible split: the ZMP outside both feet
            assert prof.infeasible[i]
            continue
        assert not prof.infeasible[i]
        C = contact.contact_cone(robot_ff.sole_rectangle("left"))[0]
        active += int(np.sum(np.r_[C @ prof.wrench["left"][i], C @ prof.wrench["right"][i]] < 1e-6))
        # the optimal torques are unique; the solver's tie-breaker moves them by < 2e-6 N·m
        np.testing.assert_allclose(prof.tau[i], ref, atol=1e-5)
    assert active >= 5  # the cones matter in these samples


def min_violation(robot_ff, smp, feet):
    """The smallest uniform relaxation sigma (N) of both feet's cone rows that admits a split
    balancing the RNEA's total wrench: a linear programme over both wrenches (HiGHS)."""
    b, v, a, q, dq, ddq = smp
    W = pin.rnea(robot_ff.model, robot_ff.data, robot_ff.q(q, b), robot_ff.v(dq, v), robot_ff.v(ddq, a))[:6]
    cones = [contact.contact_cone(robot_ff.sole_rectangle(s)) for s in ("left", "right")]
    assert all(np.allclose(c, 0) for _, c in cones)  # the plates are centred on the sole points
    C = [Cs for Cs, _ in cones]
    X = [np.block([[np.eye(3), np.zeros((3, 3))], [pin.skew(feet[s] - b), np.eye(3)]]) for s in ("left", "right")]
    A_ub = np.block([[-C[0], np.zeros((16, 6)), -np.ones((16, 1))], [np.zeros((16, 6)), -C[1], -np.ones((16, 1))]])
    lp = linprog(np.r_[np.zeros(12), 1.0], A_ub=A_ub, b_ub=np.zeros(32), A_eq=np.c_[X[0], X[1], np.zeros(6)],
                 b_eq=W, bounds=[(None, None)] * 12 + [(0, None)], method="highs")
    assert lp.status == 0
    return lp.x[-1]


def test_infeasible_samples_get_the_least_violating_split_and_a_flag(robot_ff, rng):
    f = {"left": np.array([0.0, 0.03, 0.0]), "right": np.array([0.0, -0.03, 0.0])}
    smp = motion(rng, f, np.array([0.0, 0.0, 0.165]))
    samples = [(smp[0], smp[1], np.array([-4.0, 0.0, 0.0]), *smp[3:])]  # braking hard: the ZMP past the toes
    feet = [f]
    while len(samples) < 12:  # and violent random ones, most of them without a split
        f = random_feet(rng)
        base = np.r_[(f["left"][:2] + f["right"][:2]) / 2, 0.165] + rng.uniform(-1, 1, 3) * [0.04, 0.04, 0.005]
        samples.append(motion(rng, f, base, acc=4.0, arms=0.5))
        feet.append(f)
    prof = profile_of(robot_ff, samples, "double", feet)
    assert prof.infeasible[0] and prof.infeasible.sum() >= 5
    arrays = [np.array(x) for x in zip(*samples)]
    for i, (smp, f) in enumerate(zip(samples, feet)):
        _, base_rows = rnea_with_contacts(robot_ff, prof, *arrays, i)
        np.testing.assert_allclose(base_rows, 0.0, atol=1e-9)  # balanced exactly, split or not
        assert prof.violation[i] == pytest.approx(min_violation(robot_ff, smp, f), abs=1e-6)
        assert prof.infeasible[i] == (prof.violation[i] > 1e-6)


# --- armature, available torque, summary --------------------------------------------------


def test_armature_adds_rotor_inertia_times_acceleration(robot_ff, default_walk):
    table, (m, q, dq, ddq, db, ddb), prof = default_walk
    off = torque.torque_profile(robot_ff, m, armature=False)
    single = table.phase != "double"  # the contact wrench is unique there: armature only adds I_a q''
    np.testing.assert_allclose((prof.tau - off.tau)[single], SERVO.armature * ddq[single], atol=1e-10)


def test_available_torque_ratio_and_summary(default_walk):
    table, (_, _, dq, *_), prof = default_walk
    avail = SERVO.stall_torque() * (1 - dq * np.sign(prof.tau) / SERVO.no_load_speed()) - SERVO.friction_loss
    np.testing.assert_allclose(prof.available, avail, rtol=1e-12)
    np.testing.assert_allclose(prof.ratio, np.abs(prof.tau) / avail, rtol=1e-12)
    s = json.loads(prof.to_json())
    i, j = np.unravel_index(np.argmax(prof.ratio), prof.ratio.shape)
    assert s["worst"]["joint"] == JOINT_NAMES[j] and s["worst"]["t"] == pytest.approx(table.t[i])
    knee = s["joints"]["l_knee"]
    assert knee["peak_torque"] == pytest.approx(np.abs(prof.tau[:, JOINT_NAMES.index("l_knee")]).max())
    assert 0.7 < knee["peak_stall_ratio"] < 0.85  # the 0.77 of stall
    assert s["infeasible_samples"] == 0


# --- the table entry point ----------------------------------------------------------------


def test_table_entry_point_agrees_with_the_arrays(robot_ff, default_walk):
    """The planner's rates are the continuous walk's; the table's come from a clamped cubic
    spline through 20 Hz samples, which rounds off the acceleration jumps at phase changes
    and at the ends: 0.03 N·m (4 % of stall) at worst, 0.003 N·m RMS, peak ratios within 0.015."""
    table, _, prof = default_walk
    tab = torque.torque_profile_from_table(robot_ff, table)
    d = np.abs(tab.tau - prof.tau)
    assert d.max() < 0.03 and np.sqrt(np.mean(d**2)) < 0.003
    for name, v in tab.peaks().items():
        assert v["peak_ratio"] == pytest.approx(prof.peaks()[name]["peak_ratio"], abs=0.015)


def test_table_entry_point_of_a_written_table(robot_ff, default_walk, tmp_path):
    from robonova import table as gait_table

    table, *_ = default_walk
    path, _ = gait_table.write(table, tmp_path / "walk.csv")
    back = torque.torque_profile_from_table(robot_ff, gait_table.read(path))
    np.testing.assert_allclose(back.tau, torque.torque_profile_from_table(robot_ff, table).tau, atol=1e-7)


# --- servo targets ------------------------------------------------------------------------


def test_commanded_targets_make_the_servo_model_give_the_torque(default_walk):
    _, (_, q, dq, *_), prof = default_walk
    target = torque.commanded_targets(prof, q, dq, SERVO)
    k, b, f = SERVO.position_gain, SERVO.back_emf_damping(), SERVO.friction_loss
    out = k * (target - q) - b * dq - f * np.clip(dq / torque.FRICTION_VELOCITY, -1, 1)
    np.testing.assert_allclose(out, prof.tau, atol=1e-12)
    still = torque.commanded_targets(prof, q, np.zeros_like(dq), SERVO)  # at rest: sag = tau / k
    np.testing.assert_allclose(still - q, prof.tau / k, atol=1e-15)
    knee = JOINT_NAMES.index("l_knee")
    assert np.abs(target - q)[:, knee].max() > 0.03  # rad: the sag is worth compensating


# --- errors -------------------------------------------------------------------------------


def test_user_errors(robot, robot_ff, default_walk):
    table, (m, q, dq, ddq, db, ddb), prof = default_walk
    with pytest.raises(ModelError, match="free-flyer"):
        torque.torque_profile(robot, m)
    with pytest.raises(InvalidInput, match="motion must be a robonova.motion.Motion"):
        torque.torque_profile(robot_ff, (m.t, m.base))
    with pytest.raises(InvalidInput, match=r"q must be finite numbers of shape \(\d+, 18\)"):
        replace(m, q=q[:, :10])
    with pytest.raises(InvalidInput, match="ddbase must be finite"):
        replace(m, ddbase=np.where(table.t[:, None] > 1, np.nan, db))
    with pytest.raises(InvalidInput, match="left sole column is 1.00 mm"):
        torque.torque_profile(robot_ff, replace(m, l_sole=m.l_sole + [0.001, 0, 0]))
    with pytest.raises(InvalidInput, match="phase"):
        replace(m, phase=np.where(m.phase == "left", "lift", m.phase))
    with pytest.raises(InvalidInput, match="mu"):
        torque.torque_profile(robot_ff, m, mu=0.0)
    with pytest.raises(InvalidInput, match="shape"):
        torque.commanded_targets(prof, q[:3], dq[:3])


# --- the optimiser's CasADi torques (planners.casadi_torque) ------------------------------


@pytest.fixture(scope="module")
def casadi_torques(robot_ff):
    """The optimiser's instant model, seen for its torques: (tau, qd, zmp) of
    (x, xd, xdd, base, base_dd, contact, yaw)."""
    import casadi as ca

    from robonova.planners import casadi_model, casadi_torque

    G = casadi_model.sample_model(robot_ff).F
    ins = [ca.SX.sym(n, G.size1_in(i)) for i, n in enumerate(G.name_in())]
    out = G(*ins)
    return casadi_torque, ca.Function("torques", ins, [out[5], out[3], out[0]])


def point_mass_robot(robot_ff):
    """The robot with every link's rotational inertia removed (what the CasADi model keeps)."""
    m = pin.Model(robot_ff.model)
    for j in range(m.njoints):
        m.inertias[j] = pin.Inertia(m.inertias[j].mass, m.inertias[j].lever, np.zeros((3, 3)))
    return robonova.Robot(m, m.createData(), robot_ff.urdf_path, robot_ff.urdf_text, True)


def casadi_along(ct, F, p, t):
    """The CasADi torques and joint rates along a walk, at the task rates of the planner's motion."""
    pos, vel, acc = walk.evaluate(p, t), walk.evaluate(p, t, 1), walk.acceleration(p, t)
    X, Xd, Xdd = (np.c_[k.l_sole - k.base, k.r_sole - k.base] for k in (pos, vel, acc))
    tau, qd, _ = F(X.T, Xd.T, Xdd.T, pos.base.T, acc.base.T, ct.contact_of(pos.phase).T, np.zeros((2, len(t))))
    return np.array(tau).T, np.array(qd).T


@pytest.mark.parametrize("preset", ["default", "thesis-2016"])
def test_casadi_torques_against_rnea(robot_ff, casadi_torques, preset):
    """Equal to the RNEA of the point-mass robot (same physics, same split: no cone row is
    active in these walks' double support) to 1e-6 N·m; within 0.005 N·m of the full robot
    (the links' rotational inertia is what it leaves out) and 0.01 in ratio."""
    ct, F = casadi_torques
    p = params.load_preset(preset).replace(steps=2)
    t = walk.sample_times(p)
    task = plan.joint_motion(p, t)
    dq = task.dq
    legs = LEG["left"] + LEG["right"]
    tau, qd = casadi_along(ct, F, p, t)
    pm = torque.torque_profile(point_mass_robot(robot_ff), task)
    full = torque.torque_profile(robot_ff, task)
    assert not pm.infeasible[task.phase == "double"].any()
    np.testing.assert_allclose(tau, pm.tau[:, legs], atol=1e-6)
    np.testing.assert_allclose(tau, full.tau[:, legs], atol=0.005)
    np.testing.assert_allclose(qd, dq[:, legs], atol=1e-4)
    ratio = np.abs(tau) / (SERVO.available_torque(qd, np.sign(tau)) - SERVO.friction_loss)
    np.testing.assert_allclose(ratio, full.ratio[:, legs], atol=0.01)


def test_torque_margins_are_the_ratio_constraint(rng, casadi_torques):
    import casadi as ca

    ct, _ = casadi_torques
    tau, qd = ca.SX.sym("tau", 10), ca.SX.sym("qd", 10)
    G = ca.Function("g", [tau, qd], [ct.torque_margins(tau, qd, SERVO, 0.8)])
    for _ in range(200):
        t_, v = rng.normal(size=10) * 0.5, rng.uniform(-6, 6, 10)
        g = np.array(G(t_, v)).ravel()
        ok = np.abs(t_) <= 0.8 * (SERVO.available_torque(v, np.sign(t_)) - SERVO.friction_loss)
        np.testing.assert_array_equal(np.minimum(g[:10], g[10:]) >= 0, ok)
