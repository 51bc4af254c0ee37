"""Robot data is passed in, never read at import: a partial --robot-data over robot.toml reaches
every command through the Robot, and a table's sidecar records which data it was planned with."""

import json
import subprocess
import sys

import numpy as np
import pytest

import robonova
from robonova import table as gait_table
from robonova.cli import main
from robonova.errors import ConfigError
from robonova.planners import params, plan
from robonova.robot import robot_data


@pytest.fixture(scope="module")
def one_step():
    return plan.plan(params.load_preset("default").replace(steps=1))


def write_data(tmp_path, text, name="mine.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_partial_file_replaces_only_the_keys_it_gives(tmp_path):
    shipped = robot_data.load()
    mine = robot_data.load(write_data(tmp_path, "[servo]\nposition_gain = 14.0\nlatency = 0.012\n"))
    assert mine.servo.position_gain == 14.0 and mine.servo.latency == 0.012
    assert shipped.servo.position_gain == 10.0 and shipped.servo.latency == 0.0
    # everything else is the shipped file's
    assert mine.servo.stall_torque() == shipped.servo.stall_torque()
    assert mine.bus == shipped.bus and mine.foot == shipped.foot and mine.mechanical == shipped.mechanical
    assert mine.sha256 != shipped.sha256 and len(mine.sha256) == 64
    assert shipped.shipped and not mine.shipped
    # a file that repeats the shipped value changes nothing, and hashes the same
    same = robot_data.load(write_data(tmp_path, "[servo]\nposition_gain = 10.0\n", "same.toml"))
    assert same.sha256 == shipped.sha256 and same.shipped


@pytest.mark.parametrize("text, needle", [
    ("[servo]\nposition_gian = 3.0\n", "position_gian"),
    ("[servo]\nposition_gain = 30.0\n", "outside position_gain_range"),
    ("[servo]\nlatency = -0.01\n", "latency"),
    ("[sevro]\nposition_gain = 9.0\n", "sevro"),
])
def test_a_bad_file_is_refused_naming_it_and_the_key(tmp_path, text, needle):
    path = write_data(tmp_path, text, "bad.toml")
    with pytest.raises(ConfigError) as e:
        robot_data.load(path)
    assert str(path) in str(e.value) and needle in str(e.value)


def test_no_module_reads_the_robot_data_when_imported():
    code = ("from robonova.robot import robot_data\n"
            "import robonova, robonova.cli, robonova.servo.protocol, robonova.servo.sender, robonova.servo.emulator\n"
            "import robonova.servo.gate, robonova.planners.problem, robonova.planners.optimize, robonova.sim.play\n"
            "robonova.cli.build_parser()\n"
            "print(robot_data._load.cache_info().misses)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "0"


def test_the_robot_carries_its_data_through_the_python_api(tmp_path, one_step):
    path = write_data(tmp_path, "[servo]\nposition_gain = 20.0\n[bus]\nbaud = 38400\n")
    robot = robonova.load(free_flyer=True, robot_data=path)
    assert robot.servo.position_gain == 20.0 and robot.bus.baud == 38400
    table = plan.plan(params.load_preset("default").replace(steps=1), robot)
    assert table.meta["robot_data_sha256"] == robot.robot_data.sha256
    assert one_step.meta["robot_data_sha256"] == robot_data.load().sha256
    # the servo targets make up for the sag of the robot's servos: twice as stiff, half the sag
    sag_shipped = one_step.targets - one_step.joints
    sag_stiff = table.targets - table.joints
    np.testing.assert_allclose(sag_stiff, sag_shipped * 10.0 / 20.0, atol=1e-9)
    # the sender's budget is the robot's line: twice the baud, twice the commands a second
    from robonova.robot import calibration
    from robonova.servo import sender

    fp = sender.plan_frames(table, calibration.load(), data=robot.robot_data)
    assert fp.commands_per_s == pytest.approx(2 * robot_data.load().bus.commands_per_s)


def test_half_the_stall_torque_doubles_the_torque_ratio_in_check(tmp_path, one_step, capsys):
    walk = tmp_path / "walk.csv"
    gait_table.write(one_step, walk)
    s = robot_data.load().servo
    half = write_data(tmp_path, f"[servo]\nstall_torque_kgcm = [{s.stall_torque_kgcm[0] / 2}, "
                                f"{s.stall_torque_kgcm[1] / 2}]\nfriction_loss = {s.friction_loss / 2}\n", "half.toml")
    assert main(["check", str(walk), "--json"]) == 0
    captured = capsys.readouterr()
    full = json.loads(captured.out)["tables"][0]
    assert "robot data" not in captured.err  # planned with the shipped data: nothing to say
    # the same walk planned for the weaker servos: the same joints and torques, their own targets
    weak = plan.plan(params.load_preset("default").replace(steps=1),
                     robonova.load(free_flyer=True, robot_data=robot_data.load(half)))
    np.testing.assert_array_equal(weak.joints, one_step.joints)
    walk_weak = tmp_path / "weak.csv"
    gait_table.write(weak, walk_weak)
    assert main(["check", str(walk_weak), "--json", "--robot-data", str(half)]) == 1  # the knees now need too much
    captured = capsys.readouterr()
    halved = json.loads(captured.out)["tables"][0]
    assert "robot data" not in captured.err
    # available = stall (1 - v / w0) - friction: halving stall and friction halves it, the ratio doubles
    for j, v in full["joints"].items():
        assert halved["joints"][j]["peak_torque_ratio"] == pytest.approx(2 * v["peak_torque_ratio"], rel=1e-9), j
    assert halved["peak_torque_ratio"]["stall"] == pytest.approx(full["peak_torque_ratio"]["stall"] / 2, rel=1e-12)
    # the walk planned for the shipped servos, judged for the weaker ones: its targets are not theirs
    assert main(["check", str(walk), "--json", "--robot-data", str(half)]) == 1
    captured = capsys.readouterr()
    failed = {f["check"] for f in json.loads(captured.out)["tables"][0]["failures"]}
    assert {"targets", "torque"} <= failed, failed  # the sag of weaker servos is not the one its targets make up for
    notes = [line for line in captured.err.splitlines() if "planned with other robot data" in line]
    assert len(notes) == 1 and str(walk) in notes[0] and "half.toml" in notes[0]


def test_send_and_simulate_say_when_given_other_data_than_planned(tmp_path, one_step, capsys):
    walk = tmp_path / "walk.csv"
    gait_table.write(one_step, walk)
    mine = write_data(tmp_path, "[servo]\nposition_gain = 12.0\n")
    assert main(["send", str(walk), "--dry-run"]) == 0
    assert "other robot data" not in capsys.readouterr().err
    # (its targets are not the stiffer servos': refused on balance, so sent anyway to read the note)
    assert main(["send", str(walk), "--dry-run", "--unbalanced-ok", "--robot-data", str(mine)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert len([e for e in err if "robonova send: note:" in e and "other robot data" in e]) == 1
    # planned with the same data: no note
    robot = robonova.load(free_flyer=True, robot_data=mine)
    walk2 = tmp_path / "walk2.csv"
    gait_table.write(plan.plan(params.load_preset("default").replace(steps=1), robot), walk2)
    assert main(["send", str(walk2), "--dry-run", "--robot-data", str(mine)]) == 0
    assert "other robot data" not in capsys.readouterr().err
    from robonova.commands.args import note_robot_data

    assert note_robot_data(one_step, robot, "simulate", "walk.csv", file=sys.stderr) is not None
    assert note_robot_data(one_step, robonova.load(free_flyer=True), "simulate") is None


def test_the_simulator_takes_the_robot_data_and_its_latency(tmp_path, one_step):
    from robonova.robot import calibration
    from robonova.sim import play
    from robonova.sim.model import build

    mine = robot_data.load(write_data(tmp_path, "[servo]\nposition_gain = 17.0\nlatency = 0.015\n"))
    sm = build(params=None, robot_data=mine)
    assert sm.servo.kp == 17.0 and sm.servo.latency == 0.015
    assert build().servo.kp == 10.0 and build().servo.latency == 0.0
    calib = calibration.load()
    base = play.schedule(one_step, calib)
    late = play.schedule(one_step, calib, latency=sm.servo.latency)
    np.testing.assert_allclose(late.time - base.time, 0.015, atol=1e-12)


def test_simulate_changes_its_verdict_with_the_robot_data(tmp_path, one_step, capsys):
    """The servo figures of --robot-data reach the simulated actuators: servos of a fifth of the
    stall torque cannot carry the walk (it falls), the shipped ones walk it."""
    walk = tmp_path / "walk.csv"
    gait_table.write(one_step, walk)
    s = robot_data.load().servo
    weak = write_data(tmp_path, f"[servo]\nstall_torque_kgcm = [{s.stall_torque_kgcm[0] / 5}, "
                                f"{s.stall_torque_kgcm[1] / 5}]\n", "weak.toml")
    assert main(["simulate", str(walk), "--json"]) == 0
    nominal = json.loads(capsys.readouterr().out)["nominal"]
    assert nominal["walked"] and nominal["clamp_share"] < 0.5
    assert main(["simulate", str(walk), "--json", "--robot-data", str(weak)]) == 1
    captured = capsys.readouterr()
    weak_run = json.loads(captured.out)["nominal"]
    assert not weak_run["walked"] and weak_run["fell"] and not nominal["fell"]
    assert "planned with other robot data" in captured.err


def test_sweep_plans_every_point_with_the_robot_data(tmp_path, capsys):
    """Twice the gain: the points' servo targets (and so the sweep's fingerprint) change; the
    workers' robot carries the data."""
    from robonova.sweeps import sweep as sw

    stiff = write_data(tmp_path, "[servo]\nposition_gain = 20.0\n")
    args = ["sweep", "--steps", "0", "--param", "step_length=0.01:0.02:2", "--json"]
    assert main(args) == 0
    shipped = json.loads(capsys.readouterr().out)
    assert main(args + ["--robot-data", str(stiff)]) == 0
    mine = json.loads(capsys.readouterr().out)
    assert [r["status"] for r in mine["results"]] == [r["status"] for r in shipped["results"]]
    spec = sw.SweepSpec({}, (), robot_data=robot_data.load(stiff))
    assert spec.fingerprint() != sw.SweepSpec({}, ()).fingerprint()
    ctx = sw._Context(None, False, robot_data.load(stiff))
    assert ctx.robot.servo.position_gain == 20.0
