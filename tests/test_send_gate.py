"""`robonova send` as a safety gate: what it refuses before the first byte, and how it stops."""

import os
import signal
import threading
import time

import numpy as np
import pytest

from robonova import table as gait_table
from robonova.cli import main
from robonova.joints import INDEX
from robonova.planners import params, plan
from robonova.robot import calibration
from robonova.servo import protocol as P
from robonova.servo import sender
from robonova.servo.emulator import BusEmulator, Faults

CALIB = calibration.load("default")
IDS = sorted(CALIB.ids.values())


@pytest.fixture(scope="module")
def walk(gate_walk):
    return gate_walk  # tests/conftest.py: short, and balanced enough for the gate


def write(tmp_path, table, name="walk.csv"):
    path = tmp_path / name
    gait_table.write(table, path)
    return path


def edited(table, joint, rows, value):
    q = table.joints.copy()
    q[rows, INDEX[joint]] = value
    return table.__class__(**{**table.__dict__, "joints": q, "targets": None})  # commanded = edited joints


def start_pulses(table):
    pulses = CALIB.to_pulses(list(CALIB.ids), table.joints[0])
    return {CALIB[j].id: int(p) for j, p in zip(CALIB.ids, pulses)}


def refused(capsys, argv):
    code = main(argv)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.mark.parametrize("joint,rows,value,needle", [
    ("head_yaw", slice(10, None), 1.0, "head_yaw steps +39.9° between the frames at t = 0.467 and 0.519 s: "
                                       "13.42 rad/s, the servo turns at most 6.36 rad/s"),
    ("l_knee", slice(5, 8), -0.1, "l_knee = -0.1000 rad at t = 0.250 s is outside its limits"),
    ("head_pitch", slice(3, 4), -1.2, "head_pitch = -1.2000 rad at t = 0.150 s is outside its limits"),
])
def test_dry_run_refuses_before_any_frame(tmp_path, capsys, walk, joint, rows, value, needle):
    path = write(tmp_path, edited(walk, joint, rows, value))
    code, out, err = refused(capsys, ["send", str(path), "--dry-run"])
    assert code == 2 and out == "", out[:200]
    assert needle in err and err.count("\n") == 1, err


def test_no_flag_overrides_limits_or_speed(tmp_path, capsys, walk):
    path = write(tmp_path, edited(walk, "head_yaw", slice(10, None), 1.0))
    code, out, err = refused(capsys, ["send", str(path), "--dry-run", "--unbalanced-ok", "--resample-tolerance", "10"])
    assert code == 2 and out == "" and "head_yaw steps" in err


def test_a_cubic_overshoot_past_the_stop_is_refused(tmp_path, capsys, walk):
    # every row inside the knee's range, but the resampling cubic overshoots its lower stop (0)
    q = walk.joints.copy()
    k = INDEX["l_knee"]
    q[:, k] = 0.3
    q[8:, k] = 0.0005  # a sharp drop to just above the stop
    path = write(tmp_path, walk.__class__(**{**walk.__dict__, "joints": q, "targets": None}))
    code, out, err = refused(capsys, ["send", str(path), "--dry-run", "--rate", "17"])
    assert code == 2 and out == ""
    assert "sent at 17.00 frames/s: l_knee = -0.0" in err and "outside its limits" in err


def test_low_rate_resampling_is_refused(tmp_path, capsys, walk):
    path = write(tmp_path, walk)
    code, out, err = refused(capsys, ["send", str(path), "--dry-run", "--rate", "2"])
    assert code == 2 and out == ""
    assert "sent at 2.00 frames/s" in err and "departs from the table by" in err and "tolerance 0.50°" in err


def test_the_ramp_never_jumps_at_a_low_rate(walk):
    frames = sender.plan_frames(walk, CALIB, rate=2.0)
    start = CALIB.to_pulses(list(CALIB.ids), np.zeros(18))
    times, pulses = sender.ramp_frames(start, frames.joints, frames.q[0], CALIB, sender.ramp_rate(frames))
    q = CALIB.from_pulses(list(frames.joints), np.vstack([start, pulses]))
    step = np.abs(np.diff(q, axis=0)).max()
    rate = sender.ramp_rate(frames)  # the bus's rate for every servo, not the walk's 2 frames/s
    # eased in and out (3 s² - 2 s³): at most 1.5 times the ramp's mean speed, far under the servo's
    assert rate > 10 and step <= 1.5 * sender.RAMP_SPEED / rate + np.radians(0.1) < np.radians(364.5) / rate


def test_unbalanced_tables_need_the_flag(tmp_path, capsys):
    thesis = plan.plan(params.load_preset("thesis-2016"))  # its ZMP leaves the support polygon
    path = write(tmp_path, thesis)
    # sampled at 40 Hz, it is resampled to the 21 frames/s the bus carries, 1.3° from its rows
    code, out, err = refused(capsys, ["send", str(path), "--dry-run"])
    assert code == 2 and out == "" and "departs from the table by 1.28°" in err and "--resample-tolerance" in err
    code, out, err = refused(capsys, ["send", str(path), "--dry-run", "--resample-tolerance", "2"])
    assert code == 2 and out == "" and "the ZMP is 6.1 mm outside" in err and "--unbalanced-ok" in err
    assert main(["send", str(path), "--dry-run", "--unbalanced-ok", "--resample-tolerance", "2"]) == 0
    assert "80 " in capsys.readouterr().out


def test_a_joint_over_its_torque_needs_the_flag(tmp_path, capsys):
    # crouched lower, the stance knee needs more than 0.8 of what its servo has (its ZMP is fine)
    low = plan.plan(params.load_preset("default").replace(steps=0, body_height=0.15))
    assert low.summary.min_zmp_margin.value > 0.01 and low.summary.peak_torque_ratio.value > 1.0
    path = write(tmp_path, low)
    code, out, err = refused(capsys, ["send", str(path), "--dry-run"])
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "l_knee needs" in err and "its servo has at that speed (the check's bound is 0.80)" in err
    assert "--unbalanced-ok" in err
    assert main(["send", str(path), "--dry-run", "--unbalanced-ok"]) == 0
    assert "80 " in capsys.readouterr().out


def test_a_mute_servo_is_caught_before_the_first_move_even_without_ramp(tmp_path, capsys, walk):
    path = write(tmp_path, walk)
    mute = CALIB["r_knee"].id
    with BusEmulator(ids=IDS, pulses=start_pulses(walk), faults=Faults(mute=frozenset({mute}))) as em:
        code = main(["send", str(path), "--port", em.path, "--no-ramp"])
        log = list(em.log)
    err = capsys.readouterr().err
    assert code == 1 and f"servo {mute}" in err and "does not answer" in err
    assert not [f for _, f in log if f[1] <= P.MAX_ID], "a servo moved before the presence check failed"


def test_no_ramp_refuses_a_robot_far_from_the_first_row(tmp_path, capsys, walk):
    path = write(tmp_path, walk)
    with BusEmulator(ids=IDS) as em:  # every servo at 1500 µs, far from the walk's crouch
        code = main(["send", str(path), "--port", em.path, "--no-ramp"])
        log = list(em.log)
    err = capsys.readouterr().err
    assert code == 2 and "drop --no-ramp" in err
    assert not [f for _, f in log if f[1] <= P.MAX_ID]


def test_a_late_bus_stops_the_walk(tmp_path, capsys, walk):
    path = write(tmp_path, walk)
    faults = Faults(garbage_every=1)  # noise before every echo: the line carries less than planned
    with BusEmulator(ids=IDS, pulses=start_pulses(walk), real_timing=True, faults=faults) as em:
        code = main(["send", str(path), "--port", em.path, "--no-ramp", "--max-late", "0.05"])
    err = capsys.readouterr().err
    assert code == 1 and "behind its schedule (bound 50 ms" in err and "servos holding" in err


def frames_sent(log):
    return [(f[1], (f[2] << 8) | f[3]) for _, f in log if f[1] <= P.MAX_ID]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_stop_at_a_frame_boundary(tmp_path, capsys, walk, sig):
    path = write(tmp_path, walk)
    frames = sender.plan_frames(walk, CALIB)
    with BusEmulator(ids=IDS, real_timing=True, pulses=start_pulses(walk)) as em:
        def stop_mid_walk():  # once the walk streams (a loaded machine may take a while to get there)
            deadline = time.monotonic() + 60
            while len(frames_sent(list(em.log))) < 18 + 10 and time.monotonic() < deadline:
                time.sleep(0.01)
            os.kill(os.getpid(), sig)

        threading.Thread(target=stop_mid_walk, daemon=True).start()
        code = main(["send", str(path), "--port", em.path, "--no-ramp", "--release-on-exit"])
        log = list(em.log)
    err = capsys.readouterr().err
    assert code == 128 + sig
    assert f"stopped by {signal.Signals(sig).name} at a frame boundary" in err and err.count("\n") == 3
    assert log[-1][1][1] == 0xEF  # released
    moves = frames_sent(log)[18:]  # after setting every servo at the first row
    whole = []
    for k in range(1, len(frames.t)):  # the moves are exactly frames 1..m, for some m
        if len(whole) >= len(moves):
            break
        whole += frames.commands(k)
    assert moves == whole and 0 < len(moves) < sum(len(frames.commands(k)) for k in range(1, len(frames.t)))
