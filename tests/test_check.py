"""`robonova check` and `robonova sweep`: failures named, JSON schema, serial = parallel."""

import csv
import json

import numpy as np
import pytest

from robonova import table as gait_table
from robonova.cli import main
from robonova.joints import NAMES as JOINT_NAMES
from robonova.planners import params, plan
from robonova.sweeps import executors, sweep


@pytest.fixture(scope="module")
def default_table():
    return plan.plan(params.load_preset("default").replace(steps=1))


def write(tmp_path, table, name="walk.csv"):
    path = tmp_path / name
    gait_table.write(table, path)
    return path


def test_default_walk_passes(tmp_path, default_table, capsys):
    path = write(tmp_path, default_table)
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and "left_leg" in out and "l_knee" in out


def test_joint_pushed_past_limit_fails_naming_joint_and_time(tmp_path, default_table, capsys, robot):
    tab = default_table
    k = JOINT_NAMES.index("l_knee")
    q = tab.joints.copy()
    i = len(q) // 2
    q[i, k] = robot.upper[k] + 0.1
    path = write(tmp_path, tab.__class__(**{**tab.__dict__, "joints": q}))
    assert main(["check", str(path), "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    fails = [f for f in report["tables"][0]["failures"] if f["check"] == "joint_limit"]
    assert fails[0]["name"] == "l_knee"
    assert fails[0]["t"] == pytest.approx(tab.t[i])
    assert fails[0]["value"] == pytest.approx(-0.1, abs=1e-9)
    assert fails[0]["threshold"] == pytest.approx(0.035)
    assert main(["check", str(path)]) == 1
    assert f"l_knee is -0.1000 rad from its limit at t = {tab.t[i]:.3f} s" in capsys.readouterr().out


def test_nearly_straight_leg_fails_on_singularity(tmp_path, capsys):
    p = params.load_preset("default").replace(steps=1, body_height=0.194, hip_rise=0.001)
    path = write(tmp_path, plan.plan(p))
    assert main(["check", str(path), "--json", "--min-limit-margin", "0"]) == 1
    report = json.loads(capsys.readouterr().out)["tables"][0]
    sing = [f for f in report["failures"] if f["check"] == "singular"]
    assert sing and sing[0]["name"] in ("left_leg", "right_leg")
    assert "knee straight" in sing[0]["message"]
    assert report["limbs"]["left_arm"]["moving"] is False  # held arms are reported, not judged
    assert all(f["name"] not in ("left_arm", "right_arm") for f in report["failures"])


def test_json_schema(tmp_path, default_table, capsys):
    path = write(tmp_path, default_table)
    assert main(["check", str(path), str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema"] == "robonova-check" and doc["version"] == 3 and doc["ok"] is True
    assert set(doc["thresholds"]) == {"min_limit_margin", "min_singular", "min_zmp_margin", "max_torque_ratio",
                                      "min_feet_clearance"}
    assert len(doc["tables"]) == 2
    t = doc["tables"][0]
    assert set(t) == {"file", "ok", "duration", "distance", "steps", "min_zmp_margin", "min_joint_limit_margin",
                      "min_singular_margin", "peak_joint_speed", "peak_torque_ratio", "bus", "fk_error_m", "failures",
                      "joints", "limbs", "min_feet_clearance"}
    # one Report: the table's sidecar stores the same form
    assert set(t) - {"file", "ok"} == set(json.loads(path.with_suffix(".json").read_text())["summary"])
    assert t["distance"] == pytest.approx(default_table.summary.distance) and t["steps"] == default_table.summary.steps
    assert list(t["joints"]) == list(JOINT_NAMES)
    assert set(t["joints"]["l_knee"]) == {"min_limit_margin", "t", "peak_speed", "t_peak_speed", "peak_torque",
                                          "peak_torque_ratio", "t_peak_torque_ratio", "speed_without_torque"}
    assert t["joints"]["l_knee"]["speed_without_torque"] is None
    tq = t["peak_torque_ratio"]
    assert set(tq) == {"value", "joint", "t", "torque", "available", "stall", "speed", "no_load_speed"}
    assert tq["speed"] is None and tq["no_load_speed"] == pytest.approx(np.radians(364.5))
    assert 0 < tq["value"] <= doc["thresholds"]["max_torque_ratio"] == 0.8
    assert set(t["limbs"]) == {"left_leg", "right_leg", "left_arm", "right_arm"}
    assert set(t["limbs"]["left_leg"]) >= {"min_singular_margin", "t", "condition", "moving"}
    assert set(t["min_zmp_margin"]) == {"value", "t"} and t["fk_error_m"] < 1e-9
    assert t["bus"]["fits"] is True


def test_thesis_table_fails_zmp_and_bus(tmp_path, capsys):
    path = write(tmp_path, plan.plan(params.load_preset("thesis-2016")))
    assert main(["check", str(path), "--json"]) == 1
    checks = {f["check"] for f in json.loads(capsys.readouterr().out)["tables"][0]["failures"]}
    assert checks == {"zmp", "bus", "torque"}  # the stance knee of the thesis's crouch: 0.95 of its servo


def test_unusable_input_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,phase\n0,double\n")
    assert main(["check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "missing" in err and "Traceback" not in err


def test_sweep_grid_with_unreachable_points(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    argv = ["sweep", "--preset", "default", "--steps", "0", "--param", "step_length=0.01:0.05:3",
            "--param", "body_height=0.15:0.197:3", "--json", "-o", str(out)]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    results = doc["results"]
    assert len(results) == 9 and [r["point"] for r in results] == list(range(9))
    high = [r for r in results if r["params"]["body_height"] == pytest.approx(0.197)]
    assert all(r["status"] == "invalid" and r["reason"].startswith("parameter body_height") for r in high)
    ok = [r for r in results if r["status"] != "invalid"]
    assert all({"zmp", "joint_limit", "singular", "peak_joint_speed"} <= set(r["margins"]) for r in ok)
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 9 and rows[0]["step_length"] == "0.01" and rows[-1]["status"] == "invalid"
    assert main(["plot", str(out), "-o", str(tmp_path / "sweep.png")]) == 0
    assert (tmp_path / "sweep.png").read_bytes()[:4] == b"\x89PNG"


def in_grid_order(spec, executor=None):
    try:
        return sorted(sweep.run(spec, executor), key=lambda r: r.point)
    finally:
        if executor is not None:
            executor.shutdown()


def test_serial_and_parallel_sweeps_agree():
    base = params.load_preset("default").replace(steps=0)
    axes = (sweep.parse_axis("step_length=0.01:0.04:4"), sweep.parse_axis("double_support_time=0.2:0.6:2"))
    spec = sweep.SweepSpec(base.as_dict(), axes)
    serial = in_grid_order(spec)
    parallel = in_grid_order(spec, executors.local(2))
    assert serial == parallel and len(serial) == 8 and [r.point for r in serial] == list(range(8))
    assert [r.params for r in serial] == [spec.point(i) for i in range(8)]


@pytest.mark.parametrize("spec,needle", [("step_length", "expected name=start:stop:count"),
                                         ("stride=0:1:2", "unknown gait parameter 'stride'"),
                                         ("steps=0:1:3", "steps takes whole numbers"),
                                         ("step_length=0:0.1:x", "count a whole number")])
def test_bad_axis(spec, needle, capsys):
    assert main(["sweep", "--param", spec]) == 2
    assert needle in capsys.readouterr().err


def test_optimized_sweep_serial_equals_parallel():
    base = params.load_preset("thesis-2016").replace(steps=0)
    spec = sweep.SweepSpec(base.as_dict(), (sweep.parse_axis("step_length=0.02:0.03:2"),),
                           optimize={"zmp_margin": 0.005})
    serial = in_grid_order(spec)
    parallel = in_grid_order(spec, executors.local(2))
    assert serial == parallel
    assert all(r.status == "pass" and r.margins["zmp"] >= 0.005 for r in serial)


def test_stance_knee_over_the_torque_line_fails_naming_joint_and_time(tmp_path, capsys):
    # a 15 cm torso height: each stance knee needs about all its servo has at that speed
    crouch = plan.plan(params.load_preset("default").replace(steps=1, body_height=0.15))
    path = write(tmp_path, crouch)
    assert main(["check", str(path)]) == 1
    out = capsys.readouterr().out
    i = int(abs(crouch.t - crouch.summary.peak_torque_ratio.t).argmin())
    assert crouch.summary.peak_torque_ratio.joint == "r_knee" and crouch.summary.peak_torque_ratio.value > 1.0
    assert crouch.phase[i] == "right"  # single support on the right foot: its stance knee
    line = next(s for s in out.splitlines() if s.strip().startswith("FAIL torque: r_knee"))
    assert f"at t = {crouch.t[i]:.3f} s" in line and "threshold 0.8" in line
    # passes with a threshold above its peak: the torque is what failed it
    assert main(["check", str(path), "--max-torque-ratio", "1.1"]) == 0
