"""Walks in every direction: footstep plans, backward and sideways steps, the feet's clearance
(docs/gait.md, "Footsteps: walking in every direction")."""

import json
import subprocess
import sys

import numpy as np
import pytest

from robonova.dynamics.feet import clearance
from robonova.errors import ConfigError, ParameterError
from robonova.planners import footsteps as fs
from robonova.planners import params, plan, walk
from robonova.verdict.check import Thresholds, judge

DEFAULT = params.load_preset("default")
THESIS = params.load_preset("thesis-2016")
RECT = np.array([[-0.042, -0.024], [0.042, -0.024], [0.042, 0.024], [-0.042, 0.024]])


def _thesis_walk(p, t):
    """The straight walk as the thesis's segments give it (walk.relative with START/FULL/END),
    placed at L_p a step: the reference the footstep placement must reproduce."""
    k = np.clip(np.floor(t / p.step_time + 1e-9).astype(int), 0, p.segments - 1)
    tau = np.round(t - k * p.step_time, 12)
    kind = np.where(k == 0, walk.START, np.where(k == p.segments - 1, walk.END, walk.FULL))
    first_support = "right" if p.first_foot == "left" else "left"
    support_left = (k % 2 == 0) == (first_support == "left")
    sig = np.where(support_left, 1.0, -1.0)
    sx = np.minimum(k, p.segments - 1) * p.step_length
    S = np.column_stack([sx, sig * p.hip_half_width, 0 * sx])
    body, swing = walk.relative(tau, kind, sig, p)
    return S + body, S + swing, support_left


@pytest.mark.parametrize("p", [DEFAULT, THESIS, DEFAULT.replace(first_foot="right", steps=3, weight_shift_time=0.3)])
def test_parametrized_walk_is_the_thesis_walk(p):
    """The footstep placement of equal steps reproduces the thesis's segments to 1e-12 m."""
    t = np.linspace(0, p.duration, 777)
    base, swing, support_left = _thesis_walk(p, t)
    task = walk.evaluate(p, t)
    np.testing.assert_allclose(task.base, base, atol=1e-12)
    np.testing.assert_allclose(np.where(support_left[:, None], task.r_sole, task.l_sole), swing, atol=1e-12)


def test_backward_walk_mirrors_the_forward_one():
    fwd, back = DEFAULT, DEFAULT.replace(step_length=-DEFAULT.step_length)
    a, b = walk.evaluate(fwd), walk.evaluate(back)
    mirror = np.array([-1.0, 1.0, 1.0])
    for x, y in ((a.base, b.base), (a.l_sole, b.l_sole), (a.r_sole, b.r_sole)):
        np.testing.assert_allclose(y, x * mirror, atol=1e-12)
    assert back.displacement == pytest.approx((-0.15, 0.0), abs=1e-12)
    assert back.distance == pytest.approx(0.15, abs=1e-12)


@pytest.mark.parametrize("m, first", [(0.02, "left"), (-0.02, "right"), (0.02, "right")])
def test_side_steps(m, first):
    p = DEFAULT.replace(step_length=0.0, side_step=m, first_foot=first)
    task = walk.evaluate(p)
    steps = fs.from_params(p).steps
    # the leading foot steps 2 m out, the other closes up: a first step by the trailing foot moves nothing
    lead_swings = sum(1 for s in steps if s.dy != 0)
    assert all(s.dy in (0.0, 2 * m) for s in steps)
    assert steps[-1].closing
    y = 2 * lead_swings * m  # each lead step and the closing step after it move the torso m
    assert task.base[-1, 1] == pytest.approx(y, abs=1e-12)
    assert p.displacement == pytest.approx((0.0, y), abs=1e-12)
    np.testing.assert_allclose(task.l_sole[-1, :2], [0, y + p.hip_half_width], atol=1e-12)
    np.testing.assert_allclose(task.r_sole[-1, :2], [0, y - p.hip_half_width], atol=1e-12)
    gap = task.l_sole[:, 1] - task.r_sole[:, 1]
    # the feet never closer than mid-swing's d_p; at rest never closer than 2 l_c
    assert gap.min() >= p.foot_separation - 1e-12
    down = (task.l_sole[:, 2] == 0) & (task.r_sole[:, 2] == 0)
    assert gap[down].min() >= 2 * p.hip_half_width - 1e-12
    assert np.all(task.base[:, 0] == 0)


def _plan(*steps, first="left", **step_kw):
    return fs.FootstepPlan(tuple(fs.Step(*s, **step_kw) if isinstance(s, tuple) else s for s in steps), first)


def test_footstep_plan_timing_and_continuity():
    plan_ = _plan((0.03, 0.0), fs.Step(0.03, 0.0, step_time=1.2, double_support_time=0.8), (0.0, 0.0), (0.0, 0.0),
                  (0.0, 0.04), (0.0, 0.0), (-0.02, 0.0))
    p = DEFAULT
    segs = walk.segments(p, plan_)
    assert len(segs) == 8  # a closing step added
    assert [s.step_time for s in segs] == [1.0, 1.2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    assert walk.duration(p, plan_) == pytest.approx(8.2)
    assert [s.t0 for s in segs][2] == pytest.approx(2.2)
    # positions and velocities continuous across every step boundary (the steps start and end at rest)
    for s in segs[1:]:
        for d, tol in ((0, 1e-9), (1, 1e-6)):
            before = walk.evaluate(p, [s.t0 - 1e-9], d=d, footsteps=plan_)
            after = walk.evaluate(p, [s.t0 + 1e-9], d=d, footsteps=plan_)
            for x, y in ((before.base, after.base), (before.l_sole, after.l_sole), (before.r_sole, after.r_sole)):
                np.testing.assert_allclose(x, y, atol=tol)
    task = walk.evaluate(p, footsteps=plan_)
    # the slower step's double support: 0.4 s at each end, starting at t = 1.0
    i = np.searchsorted(task.t, [1.35, 1.45, 2.15 - 1e-9])
    assert list(task.phase[i]) == ["double", "left", "double"]
    dx, dy = plan_.displacement(p)
    np.testing.assert_allclose(task.base[-1, :2], [dx, dy], atol=1e-12)
    assert (dx, dy) == pytest.approx((0.04, 0.04), abs=1e-12)


def test_footstep_file_and_its_errors(tmp_path):
    good = tmp_path / "steps.toml"
    good.write_text('first_foot = "right"\n[[step]]\ndx = 0.02\n[[step]]\ndx = 0.02\ndy = 0.0\nstep_time = 1.5\n')
    plan_ = fs.load(good, DEFAULT)
    assert plan_.first_foot == "right" and plan_.steps[1] == fs.Step(0.02, 0.0, step_time=1.5)
    for text, needle in (('[[step]]\ndz = 0.1\n', "unknown key 'dz'"),
                         ('[[step]]\ndtheta = 0.5\n', "step 1 dtheta"),
                         ('[[step]]\ndx = 0.5\n', "step 1 dx"),
                         ('[[step]]\ndx = 0.01\n[[step]]\nstep_time = 1.03\n', "step 2 step_time"),
                         ('[[step]]\ndouble_support_time = 1.5\n', "step 1 double_support_time"),
                         ('first_foot = "up"\n[[step]]\ndx = 0.01\n', "first_foot"),
                         ('dx = 0.01\n', "unknown key"),
                         ('description = "x"\n', "[[step]]"),
                         ('[[step]]\ndx = "far"\n', "finite number")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        with pytest.raises(ConfigError, match=None) as e:
            fs.load(bad, DEFAULT)
        assert needle in str(e.value) and str(bad) in str(e.value)


def test_clearance_of_two_soles():
    def c(l, r):
        return float(clearance(np.array([l]), np.array([r]), RECT, RECT)[0])

    assert c((0, 0.028), (0, -0.028)) == pytest.approx(0.008, abs=1e-12)  # side by side: 56 - 48 mm
    assert c((0.1, 0.0), (0, 0.0)) == pytest.approx(0.016, abs=1e-12)  # one ahead of the other, same line
    assert c((0.1, 0.06), (0, 0.0)) == pytest.approx(np.hypot(0.016, 0.012), abs=1e-12)  # corner to corner
    assert c((0, 0.02), (0, -0.02)) == pytest.approx(-0.008, abs=1e-12)  # overlapping by 8 mm
    assert c((0.1, -0.03), (0, 0.03)) < 0  # crossed, even though apart in x
    assert c((0, -0.03), (0, 0.03)) < 0  # crossed


def test_check_fails_soles_that_collide(robot_ff):
    """A right foot landing 2 cm into the left foot's side: the `feet` check fails, naming the time."""
    plan_ = _plan((0.0, 0.0), (0.0, 0.02))  # the right foot's dy: +2 cm towards the left foot
    table, ev = plan.plan_evaluated(DEFAULT, robot_ff, footsteps=plan_)
    rep = judge(ev, Thresholds())
    assert "feet" in rep.failed_checks()
    f = next(f for f in rep.failures if f.check == "feet")
    # landed: 56 - 20 - 48 mm; a little more while its mid-swing inward bump meets the sideways travel
    assert -0.013 < f.value <= -0.012 + 1e-9 and "collide" in f.message
    assert rep.min_feet_clearance.value == f.value
    ok = judge(plan.plan_evaluated(DEFAULT, robot_ff)[1], Thresholds())
    assert ok.ok and ok.min_feet_clearance.value == pytest.approx(0.002, abs=1e-9)  # the default walk's mid-swing gap
    assert not judge(ev, Thresholds(min_feet_clearance=0.0025)).ok


@pytest.mark.parametrize("preset, displacement", [("backward", (-0.15, 0.0)), ("side-left", (0.0, 0.12)),
                                                   ("side-right", (0.0, -0.12))])
def test_presets_pass_check_at_their_targets(preset, displacement, robot_ff):
    p = params.load_preset(preset)
    table, ev = plan.plan_evaluated(p, robot_ff, preset=preset)
    rep = judge(ev, Thresholds())
    assert rep.ok, [f.message for f in rep.failures]
    np.testing.assert_allclose(table.base[-1, :2] - table.base[0, :2], displacement, atol=1e-12)
    speed = np.hypot(*displacement) / table.duration
    assert speed >= (0.02 if preset == "backward" else 0.015)
    assert table.summary.distance == pytest.approx(np.hypot(*displacement), abs=1e-12)


def test_reach_bounds_backward_and_sideways():
    with pytest.raises(ParameterError, match="step_length"):
        DEFAULT.replace(step_length=-0.125)  # its own range
    with pytest.raises(ParameterError, match="step_length"):
        DEFAULT.replace(step_length=-0.119, body_height=0.19)  # the step boundary's reach, either direction
    DEFAULT.replace(step_length=-0.05)
    with pytest.raises(ParameterError, match="side_step"):
        DEFAULT.replace(side_step=0.06)


def test_cli_plans_side_steps_and_footstep_files(tmp_path):
    steps = tmp_path / "s.toml"
    steps.write_text("[[step]]\ndx = 0.02\n[[step]]\ndx = 0.02\n[[step]]\ndy = 0.03\n")
    for args, dy in ((["--side-step", "-0.015", "--step-length", "0", "--first-foot", "right"], -0.09),
                     (["--footsteps", str(steps)], 0.03)):
        out = tmp_path / "w.csv"
        done = subprocess.run([sys.executable, "-m", "robonova", "plan", *args, "-o", str(out)], capture_output=True,
                              text=True, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        meta = json.loads(out.with_suffix(".json").read_text())
        rows = np.genfromtxt(out, delimiter=",", names=True, dtype=None, encoding="utf-8")
        assert rows["base_y"][-1] - rows["base_y"][0] == pytest.approx(dy, abs=1e-9)
        out.unlink()
        out.with_suffix(".json").unlink()
    assert meta["footsteps"]["steps"][-1] == {"dx": 0.0, "dy": 0.0, "dtheta": 0.0}  # the closing step added
    # the speed objective frees the step length: a footstep plan's steps are held (tests/test_optimize_steps.py)
    bad = subprocess.run([sys.executable, "-m", "robonova", "plan", "--footsteps", str(steps), "--optimize",
                          "--objective", "speed", "-o", str(tmp_path / "x.csv")], capture_output=True, text=True,
                         cwd=tmp_path)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr and "a footstep plan" in bad.stderr
    assert len(bad.stderr.splitlines()) == 1 and not (tmp_path / "x.csv").exists()


def _still_with_planned_travel(table, dx, dy):
    """The table's first pose held for 1 s, its base column planned to travel (dx, dy)."""
    from dataclasses import replace

    n = 21
    rows = lambda a: np.tile(a, (n, 1))  # noqa: E731
    s = np.linspace(0, 1, n)[:, None]
    base = rows(table.base[0]) + s * np.array([dx, dy, 0.0])
    return replace(table, t=np.arange(n) * 0.05, phase=np.array(["double"] * n), base=base,
                   l_sole=rows(table.l_sole[0]), r_sole=rows(table.r_sole[0]), com=rows(table.com[0]),
                   zmp=rows(table.zmp[0]), joints=rows(table.joints[0]), meta={}, targets=None, yaw=None)


def test_simulate_judges_each_walk_against_its_own_plan():
    """A robot standing still has not walked a plan backward or sideways (the x criterion used to
    waive any plan that did not go forward); it has walked a plan that stays put."""
    from robonova.sim import SimParams, simulate

    fast = SimParams(settle_time=0.3, hold_time=0.2)
    table = plan.plan(DEFAULT.replace(steps=0))
    r = simulate(_still_with_planned_travel(table, 0.0, 0.0), fast, ideal=True)
    assert r.walked, r.reasons
    back = simulate(_still_with_planned_travel(table, -0.05, 0.0), fast, ideal=True)
    assert not back.walked and back.planned_distance == pytest.approx(-0.05, abs=1e-9)
    assert any("in x" in m for m in back.reasons)
    side = simulate(_still_with_planned_travel(table, 0.0, 0.1), fast, ideal=True)
    assert not side.walked and side.planned_side_distance == pytest.approx(0.1, abs=1e-9)
    assert any("lateral drift" in m for m in side.reasons)
    # within 20 % of the planned displacement's length: 4 cm of 5 cm sideways is within, as the old 3 cm drift bound
    near = simulate(_still_with_planned_travel(table, 0.0, 0.025), fast, ideal=True)
    assert near.walked, near.reasons


def test_a_side_step_walks_in_the_simulator():
    """One side step of the side-left preset (the left foot 4 cm out, the right closing up):
    the torso ends within 20 % of the planned 4 cm, upright."""
    from robonova.sim import SimParams, simulate

    table = plan.plan(params.load_preset("side-left").replace(steps=0))
    assert table.base[-1, 1] - table.base[0, 1] == pytest.approx(0.04, abs=1e-12)
    r = simulate(table, SimParams(settle_time=0.3, hold_time=0.5))
    assert r.walked and not r.fell, r.reasons
    assert abs(r.side_distance - 0.04) <= 0.2 * 0.04


def test_the_new_parameter_has_its_flag_slider_and_sweep_axis(capsys):
    from robonova.cli import main
    from robonova.sweeps.sweep import parse_axis
    from robonova.tune.session import FLOAT_NAMES, parameter_info

    info = {i["name"]: i for i in parameter_info()}
    assert info["side_step"]["slider"] == [-0.03, 0.03] and info["side_step"]["kind"] == "float"
    assert info["step_length"]["lo"] == -0.12 and info["step_length"]["slider"][0] < 0  # backward on the slider
    assert "side_step" in FLOAT_NAMES
    assert parse_axis("side-step=-0.02:0.02:3").values == pytest.approx((-0.02, 0.0, 0.02))
    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    out = capsys.readouterr().out
    assert "--side-step M" in out and "--footsteps FILE" in out
    assert params.INFO["side_step"].lo == -0.05


def test_readme_direction_examples_plan_and_check(tmp_path):
    """The README's "Walking in every direction" block: its plan and check commands run as written."""
    import re
    import shutil
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text(encoding="utf-8")
    block = re.search(r"^## Walking in every direction\s*```sh\n(.*?)^```", text, re.M | re.S).group(1)
    shutil.copytree(root / "examples", tmp_path / "examples")
    lines = [ln.split("#")[0].strip() for ln in block.splitlines()]
    run = [ln for ln in lines if ln.startswith(("robonova plan", "robonova check"))]
    assert len(run) == 10
    for line in run:
        done = subprocess.run([sys.executable, "-m", "robonova", *line.split()[1:]], cwd=tmp_path, capture_output=True,
                              text=True)
        assert done.returncode == 0, (line, done.stdout[-2000:], done.stderr)
    assert (tmp_path / "footsteps.json").exists() and (tmp_path / "diagonal.csv").exists()
    assert (tmp_path / "turn-left.csv").exists() and (tmp_path / "footsteps-turn.csv").exists()


def test_preview_footprints_follow_the_plan(robot_ff):
    """The preview's footprints are where a side-stepping plan puts the feet, and its top view
    frames them all."""
    from robonova import preview

    p = params.load_preset("side-left").replace(steps=2)
    table = plan.plan(p, robot_ff)
    pv = preview.Preview(robot_ff, window=preview.SceneRecorder())
    prints = pv.footprints(table)
    lc = p.hip_half_width
    # the left foot at rest: start, 4 cm out, 8 cm out (after 2 lead steps); the right closes up behind it
    np.testing.assert_allclose(sorted(prints["left"][:, 1]), [lc, lc + 0.04, lc + 0.08], atol=1e-6)
    np.testing.assert_allclose(sorted(prints["right"][:, 1]), [-lc, -lc + 0.04, -lc + 0.08], atol=1e-6)
    box = pv.ground_box(table)
    assert box.lo[1] <= -lc - 0.024 + 1e-9 and box.hi[1] >= lc + 0.08 + 0.024 - 1e-9


def test_exact_rates_of_a_footstep_plan_equal_central_differences():
    """``joint_motion`` with a footstep plan of side steps, a backward step and steps of their
    own timing (0.8, 1.2, 1.4 s; double support 0.3-1.0 s; the torso's shift as smooth steps)
    against central differences of ``walk.evaluate``'s positions through the IK (h = 1e-4 s),
    as tests/test_motion.py does for the straight walk: away from the knots within 1e-5 rad/s,
    1e-4 rad/s², 1e-6 m/s, 1e-5 m/s² (the differences' truncation, h² x'''/6 and h² x''''/12:
    1.4e-7 m/s and 3.3e-6 m/s² on the 0.3 s smooth shift, 100 times less at h = 1e-5 s); on every
    sample, the knots and the step boundaries too, within 5e-3 rad/s, 0.05 rad/s², 1e-4 m/s and
    2e-4 m/s² (where an acceleration steps the differences are off themselves)."""
    S = fs.Step
    p = DEFAULT.replace(weight_shift_time=0.3)
    steps = _plan(S(0.03), S(0.03, 0.0, step_time=1.2, double_support_time=0.8), S(0.0),
                  S(0.0, 0.04, step_time=0.8, double_support_time=0.3), S(0.0, 0.0, step_time=1.4, double_support_time=1.0),
                  S(-0.02, 0.0), S(0.0, -0.03), first="right")
    fs.validate(steps, p)
    steps = steps.closed()
    end, h = walk.duration(p, steps), 1e-4

    def differences(t):
        tasks = [walk.evaluate(p, np.clip(t + d, 0.0, end), footsteps=steps) for d in (-h, 0.0, h)]
        q = [plan.joints_from_task(x) for x in tasks]
        b = [x.base for x in tasks]
        return ((q[2] - q[0]) / (2 * h), (q[2] - 2 * q[1] + q[0]) / h**2,
                (b[2] - b[0]) / (2 * h), (b[2] - 2 * b[1] + b[0]) / h**2)

    for t, tol in ((np.arange(0.0123, end - 0.05, 0.0731), (1e-5, 1e-4, 1e-6, 1e-5)),
                   (walk.sample_times(p, steps), (5e-3, 0.05, 1e-4, 2e-4))):
        m = plan.joint_motion(p, t, footsteps=steps)
        for exact, diff, atol in zip((m.dq, m.ddq, m.dbase, m.ddbase), differences(t), tol):
            np.testing.assert_allclose(exact, diff, atol=atol)
    assert np.abs(m.ddq).max() > 10 and np.abs(m.dbase[:, 1]).max() > 0.01  # it moves, sideways too
    # the sideways rate of the torso over the 4 cm side step is the side step's, not a straight step's
    i = (m.t > 3.2) & (m.t < 4.0)
    assert np.abs(m.dbase[i, 1]).max() > 0.03


def test_a_plan_that_stays_put_is_not_walked_by_a_robot_that_walks_off():
    """A walk whose base column plans no travel (stepping in place, or a turn in place) is judged
    against that: a robot that walks 6 cm forward has not walked it. The x criterion used to be
    waived below 1 cm of planned displacement (20 % of nothing), y held to the 3 cm drift bound:
    x is now held to the same 3 cm."""
    from dataclasses import replace

    from robonova.sim import SimParams, simulate

    table = plan.plan(DEFAULT.replace(steps=1))
    travel = table.base[-1] - table.base[0]
    assert travel[0] == pytest.approx(0.06, abs=1e-12)
    s = ((table.t - table.t[0]) / (table.t[-1] - table.t[0]))[:, None]
    put = replace(table, base=table.base - s * np.array([travel[0], 0.0, 0.0]))  # the same joints, no planned travel
    r = simulate(put, SimParams(settle_time=0.3, hold_time=0.2), ideal=True)
    assert not r.fell and r.distance > 0.04  # the joints walk it forward
    assert r.planned_distance == 0.0
    assert not r.walked and any("in x" in m for m in r.reasons), r.reasons


def test_a_footstep_out_of_reach_is_named_by_its_step(robot_ff):
    """A plan's step the legs cannot reach is named (its number, dx and dy), in one line, with a
    hint for a plan rather than the parameters' step_length."""
    from robonova.errors import OutOfReach

    for steps, which in ((_plan((0.01, 0.0), (0.12, 0.0)), "step 2 of the footstep plan (dx = 0.12 m, dy = 0 m)"),
                         (_plan((0.01, 0.0), (0.1, 0.08)), "the closing step")):
        with pytest.raises(OutOfReach) as e:
            plan.plan_evaluated(DEFAULT, robot_ff, footsteps=steps)
        msg = str(e.value)
        assert msg.startswith(which) and "out of reach at t = " in msg, msg
        assert "step_length" not in msg and "\n" not in msg and e.value.side in ("left", "right")
    with pytest.raises(OutOfReach, match="step_length"):  # the parametrized walk keeps its hint
        plan.plan_evaluated(DEFAULT.replace(step_length=0.11, body_height=0.175), robot_ff)


def test_the_optimisers_speed_objective_refuses_walks_whose_steps_it_holds(robot_ff):
    """``Optimizer.solve`` (not only the CLI) refuses the speed objective on a backward or
    sideways start: speed frees the step length within its forward bounds (a backward start
    would be clipped into them), the other objectives hold the steps (tests/test_optimize_steps.py)."""
    from robonova.planners.optimize import Optimizer

    opt = Optimizer(robot_ff)
    for p in (params.load_preset("backward"), params.load_preset("side-left")):
        with pytest.raises(ParameterError, match="speed frees step_length"):
            opt.solve(p, objective="speed")


def test_a_footstep_plans_summary_counts_steps_as_the_parametrized_walk(robot_ff):
    """The summary's ``steps`` are full steps (all but the first and the closing one) for a
    footstep plan too: the parametrized walk given as its footstep plan has the same summary."""
    p = DEFAULT.replace(steps=2)
    a = plan.plan(p, robot_ff).summary
    b = plan.plan(p, robot_ff, footsteps=fs.from_params(p)).summary
    assert a.steps == b.steps == 2 and b.distance == pytest.approx(a.distance, abs=1e-12)
    three = plan.plan(p, robot_ff, footsteps=_plan((0.02, 0.0), (0.02, 0.0), (0.0, 0.0))).summary
    assert three.steps == 1
