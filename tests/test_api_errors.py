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
