"""The public Python API refuses bad arguments with RobonovaError subclasses that name them, never
TypeError, KeyError, IndexError or Boost.Python's ArgumentError (the README's promise), and never
computes silently on NaN."""

import math

import numpy as np
import pytest

import robonova
from robonova import ik, margins
from robonova import table as gait_table
from robonova.planners import params, plan
from robonova.robot import calibration

NAN18 = np.full(18, np.nan)


@pytest.fixture(scope="module")
def robot():
    return robonova.load()


@pytest.fixture(scope="module")
def calib():
    return calibration.load("default")


def refused(call, needle, kind=robonova.RobonovaError):
    with pytest.raises(kind) as e:
        call()
    assert needle in str(e.value), str(e.value)
    assert "\n" not in str(e.value)
    return e.value


@pytest.mark.parametrize("name,call,needle", [
    ("com of NaN", lambda r: r.com(NAN18), "joint values must be finite numbers: nan at index 0"),
    ("com of inf", lambda r: r.com(np.r_[np.zeros(17), np.inf]), "inf at index 17"),
    ("com of text", lambda r: r.com("abc"), "joint values must be numbers"),
    ("com of None", lambda r: r.com(None), "expected 18 joint values"),
    ("com of 5 values", lambda r: r.com(np.zeros(5)), "got shape (5,)"),
    ("com of a 3-d array", lambda r: r.com(np.zeros((2, 2, 18))), "got shape (2, 2, 18)"),
    ("placement of NaN", lambda r: r.frame_placement(NAN18, "l_sole"), "must be finite"),
    ("placement of a frame number", lambda r: r.frame_placement(np.zeros(18), 5), "no frame named 5"),
    ("placement of no frame", lambda r: r.frame_placement(np.zeros(18), "nope"), "no frame named 'nope'"),
    ("Jacobian of many", lambda r: r.frame_jacobian(np.zeros((3, 18)), "l_sole"), "one configuration"),
    ("CoM Jacobian of many", lambda r: r.com_jacobian(np.zeros((3, 18))), "one configuration"),
    ("CoM Jacobian of NaN", lambda r: r.com_jacobian(NAN18), "must be finite"),
    ("sole of no side", lambda r: r.sole_rectangle("up"), "side must be 'left' or 'right'"),
    ("joint names as values", lambda r: r.q(["a"] * 18), "joint values must be numbers"),
])
def test_robot_refuses_bad_joint_values(robot, name, call, needle):
    refused(lambda: call(robot), needle, robonova.InvalidInput)


def test_robot_com_at_finite_values_still_works(robot):
    c = robot.com(np.zeros(18))
    assert c.shape == (3,) and np.all(np.isfinite(c))
    assert robot.com(np.zeros((4, 18))).shape == (4, 3)


@pytest.mark.parametrize("call,needle,kind", [
    (lambda: robonova.load(5), "urdf_path must be a file path", robonova.InvalidInput),
    (lambda: robonova.load("/nonexistent/robot.urdf"), "no such file", robonova.ModelError),
    (lambda: robonova.load(free_flyer="yes"), "free_flyer must be True or False", robonova.InvalidInput),
    (lambda: gait_table.read(5), "a gait table's path must be a file path", robonova.InvalidInput),
    (lambda: gait_table.read(None), "not None", robonova.InvalidInput),
    (lambda: gait_table.write("x", "walk.csv"), "table must be a GaitTable, not str", robonova.InvalidInput),
    (lambda: ik.leg_ik("up", [0, 0, -0.1]), "side must be 'left' or 'right'", robonova.InvalidInput),
    (lambda: ik.leg_ik("left", "abc"), "position must be numbers", robonova.InvalidInput),
    (lambda: ik.leg_ik("left", [0.0, math.nan, -0.15]), "non-finite", robonova.InvalidInput),
    (lambda: margins.margins(np.zeros(5), np.zeros(18), np.ones(18)), "shape (..., 18)", robonova.InvalidInput),
    (lambda: margins.margins(NAN18, np.zeros(18), np.ones(18)), "must be finite", robonova.InvalidInput),
    (lambda: margins.singular_margin("tail", np.zeros(18)), "no limb 'tail'", robonova.UnknownName),
    (lambda: params.load_preset("default").replace(foo=1), "parameter foo = 1 must be one of the gait parameters",
     robonova.ParameterError),
    (lambda: params.load_preset("default").replace(step_length="x"), "step_length = 'x'", robonova.ParameterError),
    (lambda: params.load_preset("default").replace(steps=float("nan")), "steps = nan", robonova.ParameterError),
    (lambda: params.load_preset(5), "unknown preset 5", robonova.ConfigError),
    (lambda: plan.plan("x"), "p must be GaitParams", robonova.InvalidInput),
    (lambda: plan.plan(params.load_preset("default"), robonova.load()), "robot_ff must be a free-flyer Robot",
     robonova.InvalidInput),
    (lambda: calibration.load(5), "unknown calibration '5'", robonova.ConfigError),
])
def test_api_refuses_bad_arguments(call, needle, kind):
    refused(call, needle, kind)


def test_names_are_unknown_name_errors_and_still_key_errors(calib):
    e = refused(lambda: calib["tail"], "no joint 'tail' in calibration default", robonova.UnknownName)
    assert isinstance(e, KeyError) and isinstance(e, robonova.InvalidInput)
    assert str(e).startswith("no joint")  # a sentence, not KeyError's quoted key
    refused(lambda: calib.to_pulses(["tail"], [0.0]), "no joint 'tail'", robonova.UnknownName)


def test_pulses_need_one_value_per_joint(calib):
    refused(lambda: calib.to_pulses(["l_knee"], [0.0, 1.0, 2.0]), "the last axis must have one per joint")
    refused(lambda: calib.from_pulses(["l_knee", "r_knee"], [1500]), "one per joint")
    assert calib.to_pulses(["l_knee"], [[0.5], [0.6]]).shape == (2, 1)


def test_a_table_names_an_unknown_joint():
    p = params.load_preset("default").replace(steps=0)
    t = plan.plan(p)
    refused(lambda: t.joint("tail"), "no joint 'tail'", robonova.UnknownName)
    assert t.joint("l_knee").shape == (len(t),)


@pytest.mark.parametrize("kwargs,needle", [
    ({"min_zmp_margin": float("nan")}, "threshold min_zmp_margin = nan must be a finite number"),
    ({"min_singular": float("inf")}, "threshold min_singular = inf"),
    ({"min_limit_margin": "x"}, "threshold min_limit_margin = 'x'"),
    ({"max_torque_ratio": 0.0}, "max_torque_ratio = 0.0 must be > 0"),
])
def test_thresholds_refuse_non_finite_values(kwargs, needle):
    from robonova.verdict.check import Thresholds

    refused(lambda: Thresholds(**kwargs), needle, robonova.InvalidInput)


def test_the_optimiser_refuses_non_finite_settings_before_building():
    from robonova.planners.optimize import Optimizer

    ff = robonova.load(free_flyer=True)
    refused(lambda: Optimizer(ff, limit_margin=float("nan")), "limit_margin = nan must be a finite number",
            robonova.InvalidInput)
    refused(lambda: Optimizer(ff, max_torque_ratio=float("inf")), "max_torque_ratio = inf", robonova.InvalidInput)
    opt = Optimizer.__new__(Optimizer)  # solve's argument checks come before any graph is built
    refused(lambda: Optimizer.solve(opt, params.load_preset("default"), zmp_margin=float("nan")),
            "zmp_margin = nan must be a finite number", robonova.InvalidInput)
    refused(lambda: Optimizer.solve(opt, "walk"), "p0 must be GaitParams", robonova.InvalidInput)


# --- issue 20: every public function refuses a bad argument with a RobonovaError naming it ------

@pytest.fixture(scope="module")
def walk():
    return plan.plan(params.load_preset("default").replace(steps=0))


def _replaced(table, **changes):
    import dataclasses

    return dataclasses.replace(table, **changes)


def _phase_x(table):
    ph = table.phase.copy()
    ph[3] = "x"
    return _replaced(table, phase=ph)


def _nan_time(table):
    t = table.t.copy()
    t[2] = np.nan
    return _replaced(table, t=t)


@pytest.mark.parametrize("edit,needle", [
    (lambda w: _replaced(w, joints=w.joints[:, :5]), "table.joints must have shape (41, 18)"),
    (_phase_x, "table.phase[3] = 'x' is not one of double, left, right"),
    (_nan_time, "table.t must be finite numbers: nan at sample 2"),
    (lambda w: _replaced(w, t=w.t[::-1].copy()), "table.t must increase"),
    (lambda w: _replaced(w, t=w.t ** 1.01), "table.t must have a uniform step"),
    (lambda w: _replaced(w, zmp=w.zmp[:3]), "table.zmp must have shape (41, 2)"),
    (lambda w: _replaced(w, targets=np.full_like(w.joints, np.inf)), "table.targets must be finite numbers: inf"),
    (lambda w: _replaced(w, phase=w.phase[:-1]), "table.phase must have 41 entries"),
    # the sidecar: read refuses a number of more than 40 characters or NaN there (files.loads_json)
    (lambda w: _replaced(w, meta={**w.meta, "seed": 10**50}), "table.meta must be JSON read can read back: "
                                                             "a number of 51 characters"),
    (lambda w: _replaced(w, meta={**w.meta, "x": math.nan}), "table.meta must be JSON read can read back: "
                                                            "Out of range float"),
])
def test_table_write_writes_only_tables_read_reads(walk, tmp_path, edit, needle):
    refused(lambda: gait_table.write(edit(walk), tmp_path / "walk.csv"), needle, robonova.InvalidInput)
    assert list(tmp_path.iterdir()) == []


def test_table_write_refuses_a_folder_path_and_what_it_writes_reads_back(walk, tmp_path):
    (tmp_path / "dir.csv").mkdir()
    refused(lambda: gait_table.write(walk, tmp_path / "dir.csv"), "dir.csv: is a folder", robonova.InvalidInput)
    gait_table.write(walk, tmp_path / "walk.csv")
    back = gait_table.read(tmp_path / "walk.csv")
    assert np.allclose(back.joints, walk.joints, atol=1e-11) and list(back.phase) == list(walk.phase)


def test_gait_params_refuse_missing_and_unknown_keywords():
    e = refused(lambda: params.GaitParams(step_length=0.03), "parameter step_time = None must be given",
                robonova.ParameterError)
    assert "missing: step_time, double_support_time" in str(e) and "step_length" not in str(e).split("missing:")[1]
    refused(lambda: params.GaitParams(**{**params.load_preset("default").as_dict(), "stride": 1}),
            "parameter stride = 1 must be one of the gait parameters", robonova.ParameterError)
    refused(lambda: params.GaitParams(0.03, step_length=0.03), "parameter step_length = 0.03 must be given once",
            robonova.ParameterError)
    assert params.GaitParams(**params.load_preset("default").as_dict()) == params.load_preset("default")


def test_frames_evaluation_and_simulation_refuse_what_is_not_theirs(walk, calib, robot):
    from robonova.servo.sender import plan_frames
    from robonova.sim import SimParams, simulate
    from robonova.verdict.summary import evaluate

    refused(lambda: plan_frames(walk, calib, rate="x"), "rate must be a finite number of frames/s", robonova.InvalidInput)
    refused(lambda: plan_frames(walk, calib, rate=float("nan")), "rate must be a finite number", robonova.InvalidInput)
    refused(lambda: plan_frames(walk, calib, rate=10**400), "rate must be a finite number", robonova.InvalidInput)
    refused(lambda: plan_frames(None, calib), "table must be a GaitTable", robonova.InvalidInput)
    refused(lambda: plan_frames(walk, None), "calib must be a Calibration", robonova.InvalidInput)
    refused(lambda: plan_frames(walk, calib, read=True, reads_per_frame="2"), "reads_per_frame must be a whole number",
            robonova.InvalidInput)
    refused(lambda: evaluate(robonova.load(free_flyer=True), None), "table must be a GaitTable, not NoneType",
            robonova.InvalidInput)
    refused(lambda: evaluate(None, walk), "robot must be a free-flyer Robot (robonova.load(free_flyer=True)), not NoneType",
            robonova.InvalidInput)
    refused(lambda: simulate(None), "table must be a GaitTable", robonova.InvalidInput)
    refused(lambda: simulate(walk, params={"timestep": 0.001}), "params must be SimParams", robonova.InvalidInput)
    refused(lambda: SimParams(timestep="x"), "SimParams timestep must be a finite number, not 'x'", robonova.InvalidInput)
    refused(lambda: SimParams(solref=(0.01,)), "SimParams solref must be 2 finite numbers", robonova.InvalidInput)
    refused(lambda: SimParams(voltage="6"), "SimParams voltage must be a finite number", robonova.InvalidInput)


@pytest.mark.parametrize("data", ["\x80\x01\x02\x03\x04\x05\x06", None, 5, [0x80] * 7])
def test_protocol_decode_refuses_what_is_not_bytes(data):
    from robonova.errors import ProtocolError
    from robonova.servo import protocol

    refused(lambda: protocol.decode(data), "a frame is 7 bytes, not a", ProtocolError)


@pytest.mark.parametrize("rows,needle", [
    (5, "rows must be a list of (t, servo_id, joint, desired_us, measured_us)"),
    ([(0.0, 1, "l_knee", 1500)], "rows[0] must be (t, servo_id, joint, desired_us, measured_us)"),
    ([(float("nan"), 1, "l_knee", 1500, None)], "rows[0]: t = nan must be a finite number"),
    ([(0.0, 1, "tail", 1500, None)], "rows[0]: joint 'tail' is not one of the calibration's joints"),
    ([(0.0, 1, "l_knee", 1500, None), (0.1, 1, "l_knee", "1500", None)], "rows[1]: desired_us = '1500'"),
    ([(0.0, 1, "l_knee", 1500, 1500.5)], "rows[0]: measured_us = 1500.5 must be a whole number of µs (or None"),
    ([(0.0, "1", "l_knee", 1500, None)], "rows[0]: servo_id = '1' must be a whole number"),
])
def test_write_record_refuses_bad_rows(calib, tmp_path, rows, needle):
    from robonova.servo.record import write_record

    refused(lambda: write_record(tmp_path / "rec.csv", rows, calib), needle, robonova.InvalidInput)
    assert list(tmp_path.iterdir()) == []


def test_parse_axis_coerce_and_leg_ik_name_their_bad_argument():
    from robonova.sweeps.sweep import parse_axis
    from robonova.tune.session import coerce

    refused(lambda: parse_axis(5), "--param 5: expected the text name=start:stop:count", robonova.InvalidInput)
    refused(lambda: parse_axis(None), "--param None: expected the text", robonova.InvalidInput)
    refused(lambda: coerce({"step_length": 10**400}), "parameter step_length = 100000000000… (401 digits)",
            robonova.InvalidInput)
    refused(lambda: ik.leg_ik(["left"], [0, 0, -0.15]), "side must be 'left' or 'right', not ['left']",
            robonova.InvalidInput)
    refused(lambda: ik.leg_ik({"left": 1}, [0, 0, -0.15]), "side must be 'left' or 'right'", robonova.InvalidInput)
