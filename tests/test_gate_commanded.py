"""The gate judges the stream it sends (issue 20): the targets it commands, the soles, phases and
ZMP those derive from the joints and the base, and the servo's speed limit; never the table's own
zmp, phase or sole columns. Each edit below passed ``send --dry-run`` before, and fell in
``robonova simulate``."""

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from robonova import table as gait_table
from robonova.cli import main
from robonova.errors import RobonovaError, UnsafeTable
from robonova.joints import INDEX, NAMES
from robonova.robot import calibration, load
from robonova.servo import gate, sender
from robonova.verdict import commanded
from robonova.verdict.check import Thresholds, judge
from robonova.verdict.summary import evaluate

CALIB = calibration.load("default")
HIP_ROLLS = [INDEX["l_hip_roll"], INDEX["r_hip_roll"]]
LEFT = [INDEX[n] for n in NAMES if n.startswith("l_")]
RIGHT = [INDEX["r_" + n[2:]] for n in NAMES if n.startswith("l_")]


@pytest.fixture(scope="module")
def walk(gate_walk):
    return gate_walk  # tests/conftest.py: short, and balanced enough for the gate


def send(capsys, path, *flags):
    code = main(["send", str(path), "--dry-run", *flags])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def write(tmp_path, table, name="walk.csv"):
    path = tmp_path / name
    gait_table.write(table, path)
    return path


def with_targets(table, targets):
    return replace(table, targets=targets)


def test_the_unedited_walk_is_sent(tmp_path, capsys, walk):
    code, out, err = send(capsys, write(tmp_path, walk))
    assert code == 0 and err == "" and out.count("\n") > 100


def _hip_rolls(walk, d=0.4):
    tg = walk.targets.copy()
    tg[:, HIP_ROLLS] += d  # 7× the largest sag
    return with_targets(walk, tg)


def _knees(walk):
    tg = walk.targets.copy()
    tg[:, [INDEX["l_knee"], INDEX["r_knee"]]] -= 0.5
    return with_targets(walk, tg)


def _shifted(walk):
    k = int(round(0.5 / walk.sample_period))
    tg = np.vstack([walk.targets[k:], np.repeat(walk.targets[-1:], k, axis=0)])  # 0.5 s ahead
    return with_targets(walk, tg)


def _swapped(walk):
    tg = walk.targets.copy()
    tg[:, LEFT], tg[:, RIGHT] = walk.targets[:, RIGHT], walk.targets[:, LEFT]
    return with_targets(walk, tg)


@pytest.mark.parametrize("edit", [_hip_rolls, _knees, _shifted, _swapped])
def test_edited_targets_are_refused_with_the_hash_recomputed(tmp_path, capsys, walk, edit):
    path = write(tmp_path, edit(walk))  # written by robonova itself: its csv_sha256 matches
    code, out, err = send(capsys, path)
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert "--unbalanced-ok" in err or "outside its limits" in err, err


def test_edited_targets_are_refused_with_the_hash_deleted(tmp_path, capsys, walk):
    path = write(tmp_path, walk)
    text = path.read_text().splitlines()
    header = text[0].split(",")
    cols = [header.index("target_l_hip_roll"), header.index("target_r_hip_roll")]
    rows = []
    for line in text[1:]:
        cells = line.split(",")
        for c in cols:
            cells[c] = repr(float(cells[c]) + 0.4)
        rows.append(",".join(cells))
    path.write_text("\n".join([text[0], *rows]) + "\n")
    side = gait_table.sidecar(path)
    meta = json.loads(side.read_text())
    del meta["csv_sha256"]
    side.write_text(json.dumps(meta))
    code, out, err = send(capsys, path)
    assert code == 2 and out == "" and "--unbalanced-ok" in err, err
    assert main(["check", str(path)]) == 1


def test_hip_rolls_moved_in_joints_and_targets_are_refused(tmp_path, capsys, walk):
    q, tg = walk.joints.copy(), walk.targets.copy()
    q[:, HIP_ROLLS] += 0.15
    tg[:, HIP_ROLLS] += 0.15
    path = write(tmp_path, replace(walk, joints=q, targets=tg))
    code, out, err = send(capsys, path)
    assert code == 2 and out == "" and "departs from the servo model's target" in err and "--unbalanced-ok" in err, err
    # check fails it on the same judge: the targets, and the soles the joints they reach put off the floor
    assert main(["check", str(path), "--json"]) == 1
    failed = {f["check"] for f in json.loads(capsys.readouterr().out)["tables"][0]["failures"]}
    assert {"targets", "fk", "contact"} <= failed, failed


def test_hip_rolls_moved_with_the_sole_columns_rewritten_to_match_are_refused(tmp_path, capsys, walk, robot_ff):
    # the sole columns where the moved joints put the soles: the FK test passes, the soles are off the floor
    q, tg = walk.joints.copy(), walk.targets.copy()
    q[:, HIP_ROLLS] += 0.15
    edited = replace(walk, joints=q, targets=None)
    m = commanded.derive(robot_ff, edited)
    tg = m.model_targets
    edited = replace(edited, l_sole=m.soles["left"], r_sole=m.soles["right"], targets=tg)
    path = write(tmp_path, edited)
    code, out, err = send(capsys, path)
    assert code == 2 and out == "" and "no foot stands flat on the ground" in err, err


@pytest.fixture(scope="module")
def short_double(tmp_path_factory):
    """``plan --double-support-time 0.2``: its ZMP leaves the support polygon's margin."""
    path = tmp_path_factory.mktemp("ds") / "walk.csv"
    assert main(["plan", "--double-support-time", "0.2", "-o", str(path)]) == 0
    return gait_table.read(path)


def _relabelled(t):
    return replace(t, phase=np.full(len(t), "double"))


def _centre(side):
    r = load().sole_rectangle(side)
    return (r.min(axis=0) + r.max(axis=0)) / 2


def _zmp_centred(t):
    # the ZMP at the centre of the foot (or feet) the phase column says carry the robot
    left, right = t.l_sole[:, :2] + _centre("left"), t.r_sole[:, :2] + _centre("right")
    zmp = np.where((t.phase == "left")[:, None], left, np.where((t.phase == "right")[:, None], right, (left + right) / 2))
    return replace(t, zmp=zmp)


def _soles_under_zmp(t):
    # the sole columns put each foot's centre under the ZMP
    ls, rs = t.l_sole.copy(), t.r_sole.copy()
    ls[:, :2] = t.zmp - _centre("left")
    rs[:, :2] = t.zmp - _centre("right")
    return replace(t, l_sole=ls, r_sole=rs)


def test_the_edits_pass_a_judge_of_the_columns(short_double, robot_ff):
    # what the gate judged before: the ZMP column against the phase and sole columns
    from robonova.dynamics.support import zmp_margin

    rects = robot_ff.sole_rectangle("left"), robot_ff.sole_rectangle("right")
    for t, ok in [(short_double, False), (_relabelled(short_double), True), (_zmp_centred(short_double), True),
                  (_soles_under_zmp(short_double), True)]:
        m = zmp_margin(t.zmp, t.phase, t.l_sole[:, :2], t.r_sole[:, :2], *rects).min()
        assert (m >= Thresholds().min_zmp_margin) == ok, m


def test_the_short_double_support_walk_is_refused(tmp_path, capsys, short_double):
    code, out, err = send(capsys, write(tmp_path, short_double))
    assert code == 2 and out == "" and re.search(r"the ZMP is \d+\.\d mm (outside|inside)", err), err


@pytest.mark.parametrize("edit", [_relabelled, _zmp_centred, _soles_under_zmp])
def test_rewriting_phase_zmp_or_sole_columns_never_passes_it(tmp_path, capsys, short_double, edit):
    path = write(tmp_path, edit(short_double))
    code, out, err = send(capsys, path)
    assert code == 2 and out == "" and "--unbalanced-ok" in err, err


def test_the_speed_limit_is_the_servos_not_a_faster_urdf(tmp_path, capsys):
    text = Path(load().urdf_path).read_text()
    fast = tmp_path / "fast.urdf"
    fast.write_text(re.sub(r'velocity="[0-9.]+"', 'velocity="100"', text))
    path = tmp_path / "fast.csv"
    assert main(["plan", "--urdf", str(fast), "--step-length", "0.07", "--body-height", "0.15", "-o", str(path)]) == 0
    capsys.readouterr()
    code, out, err = send(capsys, path, "--urdf", str(fast), "--unbalanced-ok", "--rate", "20",
                          "--resample-tolerance", "5")
    assert code == 2 and out == "", out[:300]
    assert "the servo turns at most 6.36 rad/s" in err, err


def test_the_speed_limit_is_the_lower_of_servo_and_urdf(robot_ff):
    class Slow:
        def no_load_speed(self):
            return 100.0

    assert commanded.speed_limit(robot_ff) == pytest.approx(np.radians(364.5), rel=1e-9)
    assert commanded.speed_limit(robot_ff, Slow()) == pytest.approx(float(robot_ff.velocity_limit.min()))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_fast_step_either_way_is_refused(sign, walk):
    frames = sender.plan_frames(walk, CALIB)
    q = CALIB.from_pulses(list(frames.joints), frames.pulses).copy()
    k, j = len(frames.t) // 2, INDEX["head_yaw"]
    q[k + 1:, j] += sign * 7.0 * (frames.t[k + 1] - frames.t[k])  # one step at 7 rad/s > 6.36
    with pytest.raises(UnsafeTable) as e:
        gate.check_speed(frames, q, commanded.speed_limit(load(free_flyer=True)))
    assert e.value.joint == "head_yaw" and e.value.value == pytest.approx(7.0, rel=1e-6)
    assert f"{sign * np.degrees(7.0 * (frames.t[k + 1] - frames.t[k])):+.1f}°" in str(e.value)


def test_bad_arguments_are_refused_naming_them(walk, robot_ff):
    frames = sender.plan_frames(walk, CALIB)
    with pytest.raises(RobonovaError, match="tolerance"):
        gate.check(frames, walk, CALIB, robot_ff, tolerance="x")
    with pytest.raises(RobonovaError, match="table"):
        gate.prepare(None, CALIB, robot_ff)
    with pytest.raises(RobonovaError, match="calib"):
        gate.prepare(walk, None, robot_ff)
    with pytest.raises(RobonovaError, match="robot"):
        gate.prepare(walk, CALIB, None)
    with pytest.raises(RobonovaError, match="ev"):
        judge(None, Thresholds())
    with pytest.raises(RobonovaError, match="th"):
        judge(evaluate(robot_ff, walk), None)
