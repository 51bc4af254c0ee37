"""Turning: a step's dtheta turns the robot by a scissor of the soles in double support
(docs/gait.md, "Turning"), through the walk, the table's yaw columns, the dynamics, the verdict,
the preview and the simulator."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import as_old_version

from robonova import table as gait_table
from robonova.cli import main
from robonova.dynamics.feet import clearance
from robonova.dynamics.torque import torque_profile
from robonova.dynamics.zmp import com_and_zmp, zmp_from_rates
from robonova.errors import ParameterError, TableError
from robonova.planners import footsteps as fs
from robonova.planners import params, plan, walk
from robonova.sim import SimParams, simulate
from robonova.verdict.summary import sole_fk_error

TURN = params.load_preset("turn-left")


@pytest.fixture(scope="module")
def turning(robot_ff):
    return plan.plan_evaluated(TURN, robot_ff, preset="turn-left")


def test_the_plan_turns_by_the_steps_dtheta_with_the_feet_parallel_and_apart(turning, robot_ff):
    table, ev = turning
    steps = fs.from_params(TURN)
    assert len(steps.steps) == TURN.steps + 1 == 7
    np.testing.assert_allclose(table.base_yaw[-1], 7 * TURN.turn, atol=1e-12)
    np.testing.assert_allclose(steps.turn(), 7 * TURN.turn, atol=1e-12)
    assert np.all(np.diff(table.base_yaw) >= -1e-12)  # counter-clockwise only
    # the three yaw columns are one (no hip yaw)
    np.testing.assert_array_equal(table.yaws[:, 1], table.base_yaw)
    # at the end the feet are side by side again, 2 l_c apart across the final heading
    d = table.l_sole[-1, :2] - table.r_sole[-1, :2]
    psi = table.base_yaw[-1]
    np.testing.assert_allclose(d, 2 * TURN.hip_half_width * np.array([-math.sin(psi), math.cos(psi)]), atol=1e-9)
    # the soles never collide, measured in their common yaw
    rects = robot_ff.sole_rectangle("left"), robot_ff.sole_rectangle("right")
    assert clearance(table.l_sole, table.r_sole, *rects, yaw=table.base_yaw).min() > 0.0015  # check: 1 mm
    assert table.summary.ok, table.summary
    # the sole columns are the joints' FK turned by the yaw (the verdict's FK test, and the table's own)
    assert ev.fk_error < 1e-9 and sole_fk_error(table) < 1e-9


def test_a_scissor_slides_the_soles_in_double_support_only(turning):
    table, _ = turning
    for side in ("left", "right"):
        sole = table.sole(side)
        on = sole[:, 2] == 0
        moved = np.linalg.norm(np.diff(sole[:, :2], axis=0), axis=1) > 1e-9
        # where a sole on the ground moves, the phase is double support (it slides, planned)
        assert np.all(table.phase[1:][moved & on[1:] & on[:-1]] == "double")
        assert (moved & on[1:] & on[:-1]).any()


def test_rates_of_a_turning_walk_are_the_derivatives_of_its_positions():
    p = params.load_preset("default").replace(turn=math.radians(5.0), steps=2)
    t = np.linspace(0.0131, walk.duration(p) - 0.0137, 613)  # no sample within h of a phase boundary
    h = 1e-5
    plus, minus, mid = walk.evaluate(p, t + h), walk.evaluate(p, t - h), walk.evaluate(p, t)
    rate, acc = walk.evaluate(p, t, 1), walk.evaluate(p, t, 2)
    for name in ("base", "l_sole", "r_sole", "yaw"):
        d1 = (getattr(plus, name) - getattr(minus, name)) / (2 * h)
        d2 = (getattr(plus, name) - 2 * getattr(mid, name) + getattr(minus, name)) / h ** 2
        np.testing.assert_allclose(getattr(rate, name), d1, atol=1e-5, err_msg=name)
        np.testing.assert_allclose(getattr(acc, name), d2, atol=2e-3, err_msg=name)


def _turned(x, psi):
    c, s = np.cos(psi), np.sin(psi)
    out = np.array(x, dtype=float, copy=True)
    out[:, 0], out[:, 1] = c * x[:, 0] - s * x[:, 1], s * x[:, 0] + c * x[:, 1]
    return out


def test_a_walk_turned_as_a_whole_has_the_same_torques_and_its_zmp_turned(robot_ff):
    """Gravity is vertical: a straight walk turned by a constant yaw about the origin has the
    same torques and its CoM and ZMP turned (a sign error in the yaw frame breaks it)."""
    m = plan.joint_motion(params.load_preset("default").replace(steps=1), np.arange(0, 3.0, 0.05))
    psi = np.full(len(m.t), 0.7)
    turned = replace(m, base=_turned(m.base, psi), dbase=_turned(m.dbase, psi), ddbase=_turned(m.ddbase, psi),
                     l_sole=_turned(m.l_sole, psi), r_sole=_turned(m.r_sole, psi), yaw=psi)
    com, zmp = com_and_zmp(robot_ff, m)
    com2, zmp2 = com_and_zmp(robot_ff, turned)
    np.testing.assert_allclose(com2, _turned(com, psi), atol=1e-12)
    np.testing.assert_allclose(zmp2, _turned(zmp, psi[:, None].repeat(1, 1)[:, 0]), atol=1e-10)
    a, b = torque_profile(robot_ff, m), torque_profile(robot_ff, turned)
    np.testing.assert_allclose(b.tau, a.tau, atol=1e-9)
    for s in ("left", "right"):
        ok = np.isfinite(a.cop[s][:, 0])
        np.testing.assert_allclose(b.cop[s][ok], _turned(a.cop[s][ok], psi[ok]), atol=1e-9)


def test_the_zmp_of_a_turning_walk_matches_the_world_frame_momentum(robot_ff):
    """The ZMP computed in each sample's yaw frame (with the yaw rate) against the one from the
    world-frame centroidal momentum of Pinocchio's free flyer turned by its quaternion,
    differentiated numerically."""
    import pinocchio as pin

    p = params.load_preset("turn-left").replace(steps=1)
    t = np.arange(0.05, walk.duration(p) - 0.05, 0.05)
    h = 1e-5
    m = plan.joint_motion(p, t)
    _, zmp = com_and_zmp(robot_ff, m)
    hg = []
    for dt in (-h, h):
        mm = plan.joint_motion(p, t + dt)
        row = []
        for i in range(len(t)):
            c, s = math.cos(mm.yaw[i]), math.sin(mm.yaw[i])
            R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            q = robot_ff.q(mm.q[i], mm.base[i], mm.yaw[i])
            v = robot_ff.v(mm.dq[i], R.T @ mm.dbase[i], [0.0, 0.0, mm.dyaw[i]])
            pin.computeCentroidalMomentum(robot_ff.model, robot_ff.data, q, v)
            row.append(np.r_[robot_ff.data.hg.linear, robot_ff.data.hg.angular, robot_ff.data.com[0]])
        hg.append(np.array(row))
    dh = (hg[1][:, :6] - hg[0][:, :6]) / (2 * h)
    com = (hg[0][:, 6:] + hg[1][:, 6:]) / 2
    world = zmp_from_rates(com, dh, robot_ff.mass)
    assert np.abs(np.diff(m.yaw)).max() > 1e-3  # it does turn
    np.testing.assert_allclose(zmp, world, atol=2e-5)


def test_table_version_4_carries_the_yaw_and_versions_3_still_read(turning, tmp_path):
    table, _ = turning
    path, side = gait_table.write(table, tmp_path / "turn.csv")
    back = gait_table.read(path)
    np.testing.assert_allclose(back.yaws, table.yaws, atol=1e-9)
    assert json.loads(side.read_text())["version"] == 4
    # a version-3 pair (no yaw columns) reads as a walk that does not turn
    straight = plan.plan(params.load_preset("default").replace(steps=0))
    path3, side3 = gait_table.write(straight, tmp_path / "v3.csv")
    as_old_version(path3, 3)
    old = gait_table.read(path3)
    assert old.yaw is None and not old.base_yaw.any()
    np.testing.assert_allclose(old.joints, straight.joints, atol=1e-11)
    # a version-3 sidecar beside a CSV with yaw columns, and soles turned apart from the torso
    meta3 = json.loads(side.read_text())
    meta3["version"] = 3
    side.write_text(json.dumps(meta3))
    with pytest.raises(TableError, match="version 3 does not match"):
        gait_table.read(path)
    bad = replace(table, yaw=table.yaws + np.array([0.0, 0.01, 0.0]))
    p2, _ = gait_table.write(bad, tmp_path / "bad.csv")
    with pytest.raises(TableError, match="l_sole_yaw"):
        gait_table.read(p2)


def test_the_simulator_judges_the_turn_against_the_plan(turning):
    """The nominal run of turn-left turns by its 45.5° within 20 %; the same motion judged against a
    plan that does not turn fails on its yaw (a scissor of the wrong sign, or none, fails the first)."""
    table, _ = turning
    r = simulate(table, SimParams())
    assert abs(r.planned_yaw - 7 * TURN.turn) < 1e-9
    assert not r.fell and r.walked, r.reasons
    assert abs(r.yaw - r.planned_yaw) <= 0.2 * r.planned_yaw, math.degrees(r.yaw)  # 45.6° in the nominal run
    flat = replace(table, yaw=None)
    r0 = simulate(flat, SimParams())
    assert not r0.walked and any("yaw" in x for x in r0.reasons)


def test_turn_flag_is_in_degrees_and_bounded(tmp_path, capsys):
    out = tmp_path / "t.csv"
    assert main(["plan", "--step-length", "0", "--steps", "1", "--turn", "5", "-o", str(out)]) == 0
    t = gait_table.read(out)
    np.testing.assert_allclose(t.base_yaw[-1], 2 * math.radians(5.0), atol=1e-9)
    capsys.readouterr()
    assert main(["plan", "--turn", "30", "-o", str(tmp_path / "u.csv")]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "turn" in err[0] and "Traceback" not in err[0]


def test_the_footstep_example_walks_forward_sidesteps_and_turns_in_one_table(robot_ff):
    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    steps = fs.load(root / "examples" / "footsteps-turn.toml", TURN)
    table = plan.plan(TURN, robot_ff, footsteps=steps)
    assert table.summary.ok, table.summary
    kinds = {("forward" if s.dx > 0 else "side" if s.dy else "turn" if s.dtheta else "close") for s in steps.steps}
    assert {"forward", "side", "turn"} <= kinds
    np.testing.assert_allclose(table.base_yaw[-1], steps.turn(), atol=1e-12)
    assert math.degrees(steps.turn()) == pytest.approx(26.0, abs=0.01)
    # the forward steps move x, the side steps y, before any turn (the yaw is 0 until the first turning step)
    first_turn = int(np.argmax(table.base_yaw > 1e-9))
    assert table.base[first_turn, 0] > 0.05 and table.base[first_turn, 1] > 0.07


def test_a_turning_steps_scissor_time_must_fit_the_samples():
    p = params.load_preset("default").replace(scissor_time=0.33)  # not a multiple of 0.05 s: fine, it does not turn
    with pytest.raises(ParameterError, match="scissor_time"):
        p.replace(turn=0.1)
    plan_ = fs.FootstepPlan((fs.Step(dtheta=0.1),), "left")
    with pytest.raises(ParameterError, match="step 1 dtheta.*scissor_time"):
        fs.validate(plan_, p)
    fs.validate(plan_, p.replace(scissor_time=0.35))
