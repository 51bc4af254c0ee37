"""A joint past the speed where its servo has no torque left is said as such, never as a torque
ratio of 1e9 (issue 23): check's text and --json, the gate, the sweep CSV, the tuner's readout."""

import csv
import json

import numpy as np
import pytest
from conftest import as_old_version

from robonova.cli import main
from robonova.planners import params, plan
from robonova.robot import load
from robonova.verdict.check import Thresholds, judge
from robonova.verdict.summary import Summary, evaluate

FAST = params.load_preset("default").replace(step_length=0.07, body_height=0.15)


@pytest.fixture(scope="module")
def fast(tmp_path_factory):
    path = tmp_path_factory.mktemp("fast") / "fast.csv"
    assert main(["plan", "--step-length", "0.07", "--body-height", "0.15", "-o", str(path)]) == 0
    return path


def test_check_says_the_speed_a_joint_needs(fast, capsys):
    capsys.readouterr()
    assert main(["check", str(fast)]) == 1
    out = capsys.readouterr().out
    assert "1000000000" not in out and "1e+09" not in out and "inf" not in out
    assert "FAIL torque: l_ankle_pitch needs 9.03 rad/s at t = 4.500 s; the servo does 6.36 unloaded, and has no " \
           "torque left past 6.19" in out, out
    assert "peak torque: none left for l_ankle_pitch, which needs 9.03 rad/s" in out


def test_check_json_has_null_and_the_speed(fast, capsys):
    capsys.readouterr()
    assert main(["check", str(fast), "--json"]) == 1
    text = capsys.readouterr().out
    assert "1000000000" not in text and "1e+09" not in text
    t = json.loads(text)["tables"][0]
    tq = t["peak_torque_ratio"]
    assert tq["value"] is None and tq["joint"] == "l_ankle_pitch"
    assert tq["speed"] == pytest.approx(9.03, abs=0.005) and tq["no_load_speed"] == pytest.approx(np.radians(364.5))
    j = t["joints"]["l_ankle_pitch"]
    assert j["peak_torque_ratio"] is None and j["speed_without_torque"] == pytest.approx(9.03, abs=0.005)
    head = t["joints"]["head_yaw"]
    assert head["peak_torque_ratio"] is not None and head["speed_without_torque"] is None
    f = [f for f in t["failures"] if f["check"] == "torque" and f["name"] == "l_ankle_pitch"][0]
    assert f["value"] == pytest.approx(9.03, abs=0.005) and f["threshold"] == pytest.approx(6.19, abs=0.005)


def test_the_gate_says_it_too(fast):
    # send refuses this walk on its frames' speed first; its balance judge says the same as check
    from robonova import table as gait_table
    from robonova.errors import UnsafeTable
    from robonova.servo import gate

    with pytest.raises(UnsafeTable) as e:
        gate.check_balance(load(free_flyer=True), gait_table.read(fast), Thresholds())
    msg = str(e.value)
    assert "needs 9.03 rad/s at t = 4.500 s; the servo does 6.36 unloaded" in msg and "1000000000" not in msg, msg
    assert e.value.value == pytest.approx(9.03, abs=0.005) and e.value.limit == pytest.approx(6.19, abs=0.005)


def test_the_summary_and_its_sidecar_have_no_placeholder(fast):
    from robonova import table as gait_table

    s = gait_table.read(fast).summary
    assert s.peak_torque_ratio.value is None and s.peak_torque_ratio.ratio == float("inf")
    assert s.peak_torque_ratio.speed == pytest.approx(9.03, abs=0.005)
    assert "1000000000" not in fast.with_suffix(".json").read_text()
    assert "needs 9.03 rad/s" in s.peak_torque_ratio.text()


def test_an_older_sidecar_summary_still_reads(fast):
    d = json.loads(fast.with_suffix(".json").read_text())["summary"]
    d["peak_torque_ratio"] = {k: v for k, v in d["peak_torque_ratio"].items() if k not in ("speed", "no_load_speed")}
    d["peak_torque_ratio"]["value"] = 0.5
    s = Summary.from_json(d)
    assert s.peak_torque_ratio.value == 0.5 and s.peak_torque_ratio.speed is None


def test_the_sweep_csv_leaves_the_ratio_empty(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    assert main(["sweep", "--preset", "default", "--param", "step_length=0.07:0.07:1", "--param",
                 "body_height=0.15:0.15:1", "-o", str(out)]) == 0
    capsys.readouterr()
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 1 and rows[0]["status"] == "fail" and rows[0]["peak_torque_ratio"] == ""
    assert "torque" in rows[0]["failed_checks"] and "1e+09" not in out.read_text()


def test_the_tuners_readout_says_the_speed():
    from robonova.tune.session import Planned, readouts

    robot = load(free_flyer=True)
    table, ev = plan.plan_evaluated(FAST, robot)
    r = {x["key"]: x for x in readouts(Planned(1, FAST, table, ev, judge(ev, Thresholds())), Thresholds())}["torque"]
    assert r["label"] == "speed without torque" and r["unit"] == "rad/s" and r["fail"] is True
    assert r["value"] == pytest.approx(9.03, abs=0.005) and "the servo does 6.36 unloaded" in r["detail"]
    assert evaluate(robot, table).no_torque_speed == pytest.approx(6.19, abs=0.005)


def test_a_version_2_sidecar_still_reads(tmp_path):
    # a sidecar written before the one Report: version 2, its summary without failures, joints, limbs or speeds
    from robonova import table as gait_table

    t = plan.plan(params.load_preset("default").replace(steps=0))
    path = tmp_path / "walk.csv"
    gait_table.write(t, path)
    as_old_version(path, 2)  # a version-2 pair: no yaw columns
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    s = meta["summary"]
    for k in ("failures", "joints", "limbs"):
        del s[k]
    for k in ("speed", "no_load_speed"):
        del s["peak_torque_ratio"][k]
    side.write_text(json.dumps(meta))
    r = gait_table.read(path).summary
    assert r.failures is None and r.joints is None and not r.ok  # not judged: no verdict of its own
    assert r.min_zmp_margin.value == pytest.approx(t.summary.min_zmp_margin.value)
    assert main(["check", str(path)]) == 0  # check judges it again
