"""The MuJoCo simulator (robonova.sim): model, bus timing, verdicts, robustness, CLI.

Real MuJoCo runs, kept short: still poses of about a second and one one-step walk.
Tolerances are stated where they are used.
"""

import json
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from robonova import ik
from robonova import table as gait_table
from robonova.cli import main as cli_main
from robonova.commands.simulate import SCHEMA, SCHEMA_VERSION
from robonova.errors import InvalidInput, RobonovaError
from robonova.joints import NAMES as JOINT_NAMES
from robonova.planners import params, plan
from robonova.preview.simulated import pin_configuration
from robonova.robot import calibration, robot_data
from robonova.servo import sender
from robonova.servo.protocol import COMMANDS_PER_S
from robonova.servo.sender import plan_frames
from robonova.sim import SimParams, metrics, play, robust, simulate
from robonova.sim.model import build

FAST = SimParams(settle_time=0.5, hold_time=0.5)  # shorter settle/hold: the tests' runs


@pytest.fixture(scope="module")
def walk():
    """One full step of the default walk (3 s)."""
    return plan.plan(params.load_preset("default").replace(steps=1))


def still(table, seconds=1.0, joints=None, base=None):
    """A table that holds one pose: the table's first row, or ``joints`` at ``base``."""
    n = round(seconds / 0.05) + 1
    rows = lambda a: np.tile(a, (n, 1))
    j = table.joints[0] if joints is None else joints
    b = table.base[0] if base is None else base
    return replace(table, t=np.arange(n) * 0.05, phase=np.array(["double"] * n), base=rows(b),
                   l_sole=rows(table.l_sole[0]), r_sole=rows(table.r_sole[0]), com=rows(table.com[0]),
                   zmp=rows(table.zmp[0]), joints=rows(j), meta={}, targets=None, yaw=None)


def write_table(table, path):
    gait_table.write(table.with_meta(urdf_sha256=walk_hash()), path)
    return str(path)


def walk_hash():
    import robonova

    return robonova.load().hash


# --- the model ------------------------------------------------------------------------

def test_model_carries_the_servo_record_and_only_soles_collide():
    servo = robot_data.load().servo
    sm = build()
    m = sm.model
    assert m.nu == 18 and [m.actuator(i).name for i in range(18)] == list(JOINT_NAMES)
    np.testing.assert_allclose(m.actuator_gainprm[:, 0], servo.position_gain)
    np.testing.assert_allclose(m.actuator_biasprm[:, 1], -servo.position_gain)
    np.testing.assert_allclose(m.actuator_forcerange[:, 1], servo.stall_torque())
    dofs = sm.dof_adr
    np.testing.assert_allclose(m.dof_damping[dofs], servo.stall_torque() / servo.no_load_speed())
    np.testing.assert_allclose(m.dof_armature[dofs], servo.armature)
    np.testing.assert_allclose(m.dof_frictionloss[dofs], servo.friction_loss)
    assert not m.jnt_actfrclimited.any()  # the URDF's effort limit is lifted: the actuator clamps
    colliding = {m.geom(i).name for i in range(m.ngeom) if m.geom_contype[i] or m.geom_conaffinity[i]}
    assert colliding == {"floor", "l_sole_plate", "r_sole_plate"}
    for b in ("l_sole", "r_sole", "camera", "l_hand"):  # fusestatic off: fixed links survive
        assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, b) >= 0
    assert sm.mass == pytest.approx(1.61, abs=1e-9)


def test_voltage_scales_the_clamp_and_the_back_emf():
    servo = robot_data.load().servo
    hi = servo.voltage_range[1]
    sm = build(params=SimParams(voltage=hi, position_gain=15.0))
    np.testing.assert_allclose(sm.model.actuator_forcerange[:, 1], servo.stall_torque(hi))
    np.testing.assert_allclose(sm.model.actuator_gainprm[:, 0], 15.0)
    assert servo.stall_torque(hi) > servo.stall_torque()
    with pytest.raises(InvalidInput, match="voltage"):
        build(params=SimParams(voltage=12.0))


def test_params_are_validated():
    with pytest.raises(InvalidInput, match="timestep"):
        SimParams(timestep=0.002)
    with pytest.raises(InvalidInput, match="solref"):
        SimParams(timestep=0.001, solref=(0.0015, 1.0))
    with pytest.raises(InvalidInput, match="cone"):
        SimParams(cone="round")


def test_sole_rectangles_are_the_planners(robot):
    rect = metrics.sole_rectangles(build())
    for side in ("left", "right"):
        np.testing.assert_allclose(rect[side], robot.sole_rectangle(side), atol=1e-9)


# --- the bus --------------------------------------------------------------------------

def test_commands_arrive_in_their_bus_slots(walk):
    calib = calibration.load()
    fp = plan_frames(walk, calib)
    sch = play.schedule(walk, calib, latency=0.007)
    col = {int(i): j for j, i in enumerate(fp.ids)}
    n = 0
    for k in (1, 2, len(fp.t) // 2, len(fp.t) - 1):
        cmds = fp.commands(k)
        sel = np.isclose(sch.frame_time, fp.t[k] - walk.t[0], atol=1e-12)
        assert sel.sum() == len(cmds) > 0
        for slot, (sid, pulse) in enumerate(cmds):  # the k-th command: t_f + (k + 1) / 249.35 + latency
            i = np.flatnonzero(sel)[slot]
            assert sch.slot[i] == slot
            assert sch.time[i] == pytest.approx(fp.t[k] - walk.t[0] + (slot + 1) / COMMANDS_PER_S + 0.007, abs=1e-12)
            assert JOINT_NAMES[sch.joint[i]] == fp.joints[col[sid]]
            assert sch.value[i] == pytest.approx(calib.from_pulses([fp.joints[col[sid]]], [pulse])[0], abs=1e-12)
            n += 1
    assert n > 10
    # whole µs: every target is a pulse of the calibration
    names = [JOINT_NAMES[j] for j in sch.joint[:50]]
    for name, v in zip(names, sch.value[:50]):
        p = (calib.to_pulses([name], [v])[0])
        assert calib.from_pulses([name], [p])[0] == pytest.approx(v, abs=1e-12)
    # the targets a servo holds: the last command that has arrived (a step, not a ramp)
    i = int(np.flatnonzero(sch.slot == 3)[5])
    j = sch.joint[i]
    before, at = sch.targets_at(np.array([sch.time[i] - 1e-6, sch.time[i]]))[:, j]
    assert at == sch.value[i] and before != at


def test_every_command_carries_the_target_for_when_its_servo_acts(walk):
    """A command arrives (k + 1) commands into its frame (play.schedule's bus model, which knows
    nothing of the lead): its value is the table's curve at that arrival, to the pulse's
    resolution, in every frame that carries all the moving servos. Without the per-slot lead
    (sender.arrival_lead) the last leg servo would act 40 ms behind the plan."""
    from robonova.interp import ClampedCubic

    calib = calibration.load()
    fp = plan_frames(walk, calib)
    sch = play.schedule(walk, calib)  # no drawn latency; the shipped servo record's is 0
    curve = ClampedCubic(walk.t, walk.commanded)
    full = [k for k in range(1, len(fp.t)) if len(fp.commands(k)) == int(fp.moving.sum())]
    assert len(full) > len(fp.t) // 2
    worst = 0.0
    for k in full:
        for i in np.flatnonzero(np.isclose(sch.frame_time, fp.t[k] - walk.t[0], atol=1e-12)):
            want = curve(min(walk.t[0] + sch.time[i], walk.t[-1]))[sch.joint[i]]
            worst = max(worst, abs(sch.value[i] - want))
    assert worst < np.radians(0.1)  # a whole µs is about 0.09°; a slot (4 ms) of a 5 rad/s knee is 1.1°
    # the lead itself: k + 1 commands for the k-th moving servo, plus the servo's latency
    lead = sender.arrival_lead([True, False, True, True], 250.0, latency=0.01)
    np.testing.assert_allclose(lead, [0.014, 0.0, 0.018, 0.022], atol=1e-15)
    assert np.all(np.diff(fp.lead[fp.moving]) > 0) and np.all(fp.lead[~fp.moving] == 0)


def test_targets_override_the_tables_joints(walk):
    calib = calibration.load()
    shifted = walk.joints + np.radians(1.0)
    a = play.schedule(walk, calib, targets=shifted)
    b = play.schedule(replace(walk, targets=shifted), calib)
    np.testing.assert_array_equal(a.value, b.value)
    # the planner's table commands its target_ columns (the planned angles plus the servos' sag)
    assert walk.targets is not None and np.abs(walk.targets - walk.joints).max() > np.radians(1.0)
    np.testing.assert_allclose(play.commanded(walk), walk.targets)
    np.testing.assert_allclose(play.commanded(replace(walk, targets=None)), walk.joints)
    with pytest.raises(InvalidInput, match="shape"):
        play.commanded(walk, walk.joints[:, :5])


# --- verdicts -------------------------------------------------------------------------

def test_still_pose_stands_and_its_cop_is_the_com_projection(walk, robot_ff):
    r, tr = simulate(still(walk), FAST, return_trace=True)
    assert r.walked and r.feet_flat and not r.fell
    assert r.peak_tilt < np.radians(5.0) and r.foot_slip < 0.001 and r.clamp_share == 0.0
    q = pin_configuration(robot_ff, tr.joints[-1], tr.qpos[-1, :3], tr.qpos[-1, 3:7])
    com = pin.centerOfMass(robot_ff.model, robot_ff.data, q)  # Pinocchio's, independent of MuJoCo
    assert np.linalg.norm(tr.cop[-1] - com[:2]) < 0.002  # 2 mm
    assert tr.sole_force[-1].sum() == pytest.approx(1.61 * 9.81, rel=0.01)


def leaning(walk, robot_ff):
    """A pose whose CoM is past the toes: the feet 65 mm behind the torso, the arms forward."""
    base = np.array([0.0, 0.0, 0.165])
    joints = walk.joints[0].copy()
    for side, p in (("left", "l_"), ("right", "r_")):
        sole = (walk.l_sole if side == "left" else walk.r_sole)[0] - base - [0.065, 0.0, 0.0]
        joints[[JOINT_NAMES.index(p + j) for j in ik.LEG_JOINTS]] = ik.leg_ik(side, sole)
    joints[[JOINT_NAMES.index("l_shoulder_pitch"), JOINT_NAMES.index("r_shoulder_pitch")]] = -1.57
    toe = robot_ff.frame_placement(joints, "l_sole", base)[0, 3] + 0.042  # the 84 mm plate's front edge
    assert robot_ff.com(joints, base)[0] > toe + 0.01  # 10 mm past it
    return joints, base


def test_leaning_the_com_past_the_toes_falls_forward(walk, robot_ff):
    joints, base = leaning(walk, robot_ff)
    r = simulate(still(walk, joints=joints, base=base), FAST)
    assert r.fell and not r.walked and "forward" in r.fall_cause
    assert r.fall_time < 1.0


def test_halving_the_timestep_keeps_the_verdicts(walk):
    for table in (still(walk), walk):
        a = simulate(table, FAST)
        b = simulate(table, FAST.replace(timestep=0.0005))
        assert (a.walked, a.feet_flat, a.fell) == (b.walked, b.feet_flat, b.fell)
        assert abs(a.peak_tilt - b.peak_tilt) < np.radians(1.0)
        assert abs(a.distance - b.distance) < 0.003  # 3 mm
        assert abs(a.cop_rms - b.cop_rms) < 0.002
    assert a.walked  # the one-step walk stands up


def test_ideal_playback_uses_the_rows(walk):
    t = np.array([-0.5, 0.0, 0.025, walk.duration, walk.duration + 1])
    q = play.ideal_targets(walk, t)
    cmd = walk.commanded
    np.testing.assert_allclose(q[0], cmd[0])
    np.testing.assert_allclose(q[2], 0.5 * (cmd[0] + cmd[1]))
    np.testing.assert_allclose(q[-1], cmd[-1])
    r = simulate(still(walk), FAST, ideal=True)
    assert r.walked and r.feet_flat and r.ideal


def test_result_json_round_trips(walk):
    r = simulate(still(walk, 0.2), FAST.replace(settle_time=0.2, hold_time=0.1))
    d = json.loads(json.dumps(r.to_json()))
    assert d["walked"] is True and d["params"]["timestep"] == 0.001 and isinstance(d["reasons"], list)


def test_html_shows_the_simulated_pose_beside_the_plan(walk, robot_ff):
    from robonova.preview import ROBOT_NODE
    from robonova.preview import simulated as html

    _, tr = simulate(walk, FAST, return_trace=True)
    rec, anim = html.scene(tr, walk, robot_ff, from_time=0.0)
    clips = {str(path.lower()): clip for path, clip in anim.clips.items()}
    sim = clips[f"/meshcat/{ROBOT_NODE}/visuals/torso_0"]
    planned = clips[f"/meshcat/{html.PLANNED_NODE}/visuals/torso_0"]
    f = len(sim.tracks["quaternion"].values) // 2
    i = int(np.searchsorted(tr.t, f / html.FPS))
    w, x, y, z = tr.qpos[i, 3:7]
    assert abs(np.dot(sim.tracks["quaternion"].values[f], [x, y, z, w])) == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(planned.tracks["quaternion"].values[f], [0, 0, 0, 1], atol=1e-12)
    visual = [c for c in rec.commands() if b"transparent" in c]
    assert visual  # the planned robot is translucent


def test_sag_compensation_removes_the_servo_sag_of_a_still_pose(walk, robot_ff):
    # the planner's torque model (Pinocchio RNEA, least-torque split) against MuJoCo's servos
    from robonova.dynamics.torque import commanded_targets, torque_profile_from_table

    table = still(walk, 0.5)
    table = replace(table, zmp=np.tile(table.com[0, :2], (len(table), 1)))  # at rest: ZMP = CoM
    profile = torque_profile_from_table(robot_ff, table)
    knees = [JOINT_NAMES.index("l_knee"), JOINT_NAMES.index("r_knee")]
    assert np.all(np.abs(profile.tau[:, knees]) > 0.1)  # the knees carry the robot
    params = FAST.replace(settle_time=1.0)
    plain = simulate(table, params, ideal=True, return_trace=True)[1]
    targets = commanded_targets(profile, table.joints, np.zeros_like(table.joints))
    ff = simulate(table, params, ideal=True, targets=targets, return_trace=True)[1]
    sag = np.abs(plain.joints[-1] - table.joints[0]).max()
    left = np.abs(ff.joints[-1] - table.joints[0]).max()
    assert sag > np.radians(0.5) and left < np.radians(0.05)  # 1.4° of sag -> under 0.05°


# --- robustness -----------------------------------------------------------------------

def test_robustness_runs_are_the_same_serial_and_parallel(walk):
    table = still(walk, 0.3)
    base = SimParams(settle_time=0.3, hold_time=0.2)
    serial = robust.run_many(table, 3, seed=7, base=base)
    with ThreadPoolExecutor(max_workers=2) as ex:
        threads = robust.run_many(table, 3, seed=7, base=base, executor=ex)
    procs = robust.run_many(table, 3, seed=7, base=base, jobs=2)
    assert [r.to_json() for r in serial.runs] == [r.to_json() for r in threads.runs] == \
        [r.to_json() for r in procs.runs]
    other = robust.run_many(table, 3, seed=8, base=base)
    assert [r.params for r in other.runs] != [r.params for r in serial.runs]


def test_draws_stay_in_their_ranges():
    servo = robot_data.load().servo
    ps = robust.draws(SimParams(), 40, seed=3, servo=servo)
    assert ps == robust.draws(SimParams(), 40, seed=3, servo=servo)
    for p in ps:
        assert 0.5 <= p.friction <= 1.0 and 1.0 <= p.impratio <= 10.0 and p.cone in ("pyramidal", "elliptic")
        assert max(0.005, 2 * p.timestep) <= p.solref[0] <= 0.02 and 0.8 <= p.torso_mass_scale <= 1.2
        assert servo.position_gain_range[0] <= p.position_gain <= servo.position_gain_range[1]
        assert servo.voltage_range[0] <= p.voltage <= servo.voltage_range[1] and 0 <= p.latency <= 0.02
    assert {p.cone for p in ps} == {"pyramidal", "elliptic"}
    with pytest.raises(InvalidInput):
        robust.draws(SimParams(), 0, seed=3, servo=servo)


# --- the command ----------------------------------------------------------------------

def test_cli_exit_codes_and_json_schema(walk, tmp_path, capsys, robot_ff):
    ok = write_table(still(walk, 0.5), tmp_path / "still.csv")
    assert cli_main(["simulate", ok, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["schema"] == SCHEMA == "robonova-simulate" and out["version"] == SCHEMA_VERSION == 2
    assert out["ok"] is True and out["mode"] == "sent" and out["robustness"] is None
    for key in ("walked", "feet_flat", "peak_tilt", "distance", "yaw", "lateral_drift", "foot_slip",
                "clamp_share", "cop_rms", "fall_time", "fall_cause", "edge_share"):
        assert key in out["nominal"]
    assert out["criteria"]["flat_margin"] == 0.002

    joints, base = leaning(walk, robot_ff)
    falls = write_table(still(walk, 0.5, joints=joints, base=base), tmp_path / "lean.csv")
    assert cli_main(["simulate", falls]) == 1
    assert "DID NOT WALK" in capsys.readouterr().out

    assert cli_main(["simulate", ok, "--runs", "2", "--seed", "1", "--json", "--html", str(tmp_path / "s.html")]) == 0
    cap = capsys.readouterr()
    out = json.loads(cap.out)
    assert out["robustness"]["runs"] == 2 and len(out["robustness"]["results"]) == 2
    assert "simulate: 2/2 runs" in cap.err
    page = (tmp_path / "s.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "robonova simulate" in page

    bad = tmp_path / "bad.csv"
    bad.write_text("t,phase\n0,double\n")
    assert cli_main(["simulate", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("robonova simulate: error:") and "bad.csv" in err and "\n" not in err
    assert cli_main(["simulate", ok, "--timestep", "0.005"]) == 2
    assert "timestep" in capsys.readouterr().err
    assert cli_main(["simulate", str(tmp_path / "missing.csv")]) == 2


def test_errors_are_robonova_errors():
    assert issubclass(InvalidInput, RobonovaError)


def test_sag_compensation_keeps_the_loaded_stance_leg_at_its_planned_length(walk, robot):
    """Single support, the stance leg carrying the whole robot: the sole's height under the
    torso (forward kinematics of the simulated joints) within 1 mm of the plan with the table's
    sag-compensated targets, and 2-4 mm short of it with the planned angles sent as they are."""
    m = robot.model
    data = m.createData()
    torso = m.getFrameId("torso")

    def sole_height(q, side):
        sole = m.getFrameId(f"{side[0]}_sole")
        out = []
        for row in q:
            pin.framesForwardKinematics(m, data, robot.q(row))
            out.append((data.oMf[torso].inverse() * data.oMf[sole]).translation[2])
        return np.array(out)

    errors = {}
    for label, targets in (("compensated", None), ("as planned", walk.joints)):
        _, tr = simulate(walk, FAST, targets=targets, return_trace=True)
        for side in ("left", "right"):
            rows = np.flatnonzero(walk.phase == side)  # that foot alone on the ground
            k = np.searchsorted(tr.t, walk.t[rows])
            errors[label, side] = sole_height(tr.joints[k], side) - sole_height(walk.joints[rows], side)
    for side in ("left", "right"):
        assert np.abs(errors["compensated", side]).max() < 0.001
        assert np.abs(errors["as planned", side]).max() > 0.002
        assert errors["as planned", side].mean() > 0.001  # the leg sags: the sole rides up towards the torso
