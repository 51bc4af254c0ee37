"""The physical emulator and `robonova identify`: the servo model measured back from the bus."""

import math
import os
import signal
import threading

import numpy as np
import pytest

import robonova
from robonova.cli import main
from robonova.errors import InvalidInput, UnsafeTable
from robonova.joints import NAMES as JOINT_NAMES
from robonova.robot import calibration, robot_data
from robonova.servo import fit as F
from robonova.servo import identify as idf
from robonova.servo.bus import ServoBus
from robonova.servo.emulator import BusEmulator
from robonova.servo.physics import PhysicalServos, ServoPhysics, implicit_velocity

CALIB = calibration.load()
IDS = sorted(CALIB.ids.values())


@pytest.fixture(scope="module")
def hung():
    return robonova.load()  # the fixed-torso model: the robot hung by its torso


def physical(hung, **kw):
    return PhysicalServos(ServoPhysics(**{"gain": 10.0, **kw}), CALIB, hung)


# --- the physical emulator ------------------------------------------------------------------

def test_implicit_velocity_solves_the_damped_rubbed_step():
    rng = np.random.default_rng(3)
    a = rng.normal(0, 0.05, 1000)
    c, h, eps = 1.2, 0.02, 0.01
    v = implicit_velocity(a, c, h, eps)
    np.testing.assert_allclose(v * c + h * np.clip(v / eps, -1, 1), a, atol=1e-12)


def test_a_physical_servo_lags_sags_and_settles_where_its_gain_says(hung):
    """A step of 15 µs on the left knee: nothing moves within the latency, then it settles
    short of the target by the load's sag, g / kp (0.04 N·m / 10 N·m/rad: 2.3 µs), and the
    friction's dead band."""
    ps = physical(hung, latency=0.02)
    sid = CALIB["l_knee"].id
    j = JOINT_NAMES.index("l_knee")
    t0 = 100.0
    p0 = ps.read(sid, t0)
    ps.command(sid, 1500 + 15, t0)
    assert ps.read(sid, t0 + 0.019) == p0  # the dead time
    assert ps.read(sid, t0 + 0.03) > p0
    q_end = ps.position(sid, t0 + 1.0)
    u = CALIB.from_pulses(["l_knee"], [1515])[0]
    sag = float(ps.gravity(ps.q)[j]) / ps.kp
    assert abs(sag) > 0.003  # the knee carries its shank and foot
    assert q_end == pytest.approx(u - sag, abs=ps.friction / ps.kp * 1.01)
    # twice the gain, half the sag
    ps2 = physical(hung, gain=20.0)
    ps2.command(sid, 1515, t0)
    assert ps2.position(sid, t0 + 1.0) == pytest.approx(u - sag / 2, abs=ps2.friction / ps2.kp * 1.01)


def test_a_physical_servo_never_outruns_its_no_load_speed(hung):
    ps = physical(hung, gain=20.0)
    sid = CALIB["r_elbow"].id
    ps.command(sid, 1500 + 600, 10.0)  # 60°: the drive saturates
    a, b = ps.position(sid, 10.05), ps.position(sid, 10.1)
    speed = abs(b - a) / 0.05
    assert 0.8 * ps.stall / ps.damping < speed <= ps.stall / ps.damping * 1.01


def test_read_backs_come_from_the_motion_with_noise_and_resolution(hung):
    ps = physical(hung, noise=1.0, quantum=4.0, seed=7)
    sid = CALIB["head_yaw"].id
    reads = np.array([ps.read(sid, 50.0 + 0.01 * k) for k in range(200)])
    assert set(np.unique(reads % 4)) == {0}  # the resolution
    assert 1 <= len(np.unique(reads)) <= 4 and np.ptp(reads) <= 8  # noise of 1 µs on a 4 µs grid


def test_the_emulator_is_ideal_unless_asked_and_physical_on_the_bus(hung):
    with BusEmulator(ids=IDS) as em, ServoBus.open(em.path) as bus:
        bus.move(7, 1600)
        assert em.physics is None
    ps = physical(hung, latency=0.03)
    with BusEmulator(ids=IDS, physics=ps) as em, ServoBus.open(em.path) as bus:
        before = bus.read_position(7)
        bus.move(7, 1520)
        assert abs(bus.read_position(7) - before) <= 1  # within the latency: not the last command
        threading.Event().wait(0.5)
        assert 1514 <= bus.read_position(7) <= 1520


def test_emulate_refuses_physical_flags_without_a_gain(capsys):
    assert main(["emulate", "--servo-latency", "0.02", "--serve-for", "0"]) == 2
    assert "--servo-latency needs --servo-gain" in capsys.readouterr().err
    assert main(["emulate", "--servo-gain", "12", "--servo-latency", "0.02", "--servo-noise", "1",
                 "--serve-for", "0"]) == 0
    err = capsys.readouterr().err
    assert "physical servos (gain 12 N·m/rad, latency 20 ms" in err


# --- the fit --------------------------------------------------------------------------------

def test_the_fit_recovers_the_figures_of_its_own_model(hung):
    """Noise-free read-backs of the model itself: the fit finds its figures back."""
    joint = "l_knee"
    j = JOINT_NAMES.index(joint)
    servo = robot_data.load().servo
    pose = CALIB.from_pulses(list(JOINT_NAMES), [1500] * 18)
    load = F.joint_load(hung, joint, pose, servo.armature, float(hung.lower[j]), float(hung.upper[j]))
    rate = idf.frame_rate(hung)
    sig = idf.Signal(repeats=1, chirp_time=1.0)
    q = pose[j] + sig.block(rate, float(hung.velocity_limit[j]))
    t = np.arange(len(q)) / rate
    keep = np.r_[True, np.diff(q) != 0]
    rec = F.Record(joint, -0.01, float(q[0]), float(q[0]) - 0.004, t[keep], q[keep], t + 0.004, np.zeros(len(t)))
    truth = (14.0, 0.13, 0.015, 0.023)
    read = F.response(rec, load, servo.stall_torque(), *truth)
    rec = F.Record(joint, rec.t0, rec.u0, rec.q_start, rec.cmd_t, rec.cmd_q, rec.read_t, read)
    got = F.fit(rec, load, servo.stall_torque(), (10.0, 0.114, 0.02, 0.0))
    assert got.position_gain == pytest.approx(14.0, rel=0.02)
    assert got.damping == pytest.approx(0.13, rel=0.05)
    assert got.latency == pytest.approx(0.023, abs=0.001)
    assert got.rms < math.radians(0.01)


# --- send's rules ---------------------------------------------------------------------------

def test_identify_keeps_inside_the_limits_and_under_the_servos_speed(hung):
    rate = idf.frame_rate(hung)
    j = JOINT_NAMES.index("l_knee")
    lo, hi = float(hung.lower[j]), float(hung.upper[j])
    sig = idf.Signal()
    c = idf.centre_of("l_knee", lo - 1.0, hung, sig)  # the knee found beyond its limit: centred inside
    q = c + sig.block(rate, float(hung.velocity_limit[j]))
    assert q.min() >= lo + sig.margin - 1e-9 and q.max() <= hi
    idf.check_moves("l_knee", q, rate, hung, sig.margin)
    with pytest.raises(UnsafeTable, match="outside"):
        idf.check_moves("l_knee", q - (c - lo) - 0.01, rate, hung, sig.margin)
    fast = q.copy()
    fast[5:] += 0.2  # one step of 0.2 rad in a frame (during the first hold): 12.5 rad/s
    with pytest.raises(UnsafeTable, match="faster than the servo"):
        idf.check_moves("l_knee", fast, rate, hung, sig.margin)
    # the ramps run under the servo's speed
    assert np.abs(np.diff(q)).max() * rate <= 0.8 * float(hung.velocity_limit[j]) + 1e-9


def test_identify_reads_every_servo_before_anything_moves(tmp_path, capsys):
    from robonova.servo.emulator import Faults

    out = tmp_path / "mine.toml"
    with BusEmulator(ids=IDS, faults=Faults(mute=frozenset({12}))) as em:
        assert main(["identify", "--port", em.path, "--timeout", "1", "--joints", "l_knee", "-o", str(out)]) == 1
        moves = [f for _, f in em.log if f[1] <= 0x7F]
    assert moves == [] and not out.exists()
    assert "servo 12" in capsys.readouterr().err


def test_ctrl_c_stops_identify_at_a_frame_boundary_and_writes_nothing(tmp_path, hung, capsys):
    out = tmp_path / "mine.toml"
    with BusEmulator(ids=IDS, physics=physical(hung)) as em:
        threading.Timer(1.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        code = main(["identify", "--port", em.path, "--timeout", "1", "--joints", "l_knee", "-o", str(out)])
        frames = list(em.log)
    assert code == 130 and not out.exists()
    assert "stopped by SIGINT at a frame boundary" in capsys.readouterr().err
    assert any(f[1] == 7 for _, f in frames)  # it had started moving the knee


# --- identify against the physical emulator -------------------------------------------------

@pytest.mark.parametrize(("gain", "joints"), [(7.0, ("l_knee", "r_shoulder_pitch")), (20.0, ("l_knee",))])
def test_identify_recovers_the_hidden_gain_and_latency(tmp_path, hung, gain, joints, capsys):
    """With noise (1 µs) and a 2 µs read-back resolution, three repeats a joint (a joint's figure
    is the median of its repeats: one repeat the loaded host stalled does not move it): the gain
    within ±15 %, the latency within ±10 ms; the file it writes is robot data. Two joints at the
    soft gain (the robot's figure from both), one at the stiff gain (a different hidden gain is
    found, not a constant: each joint takes about 6 s of the emulator's real time)."""
    latency = 0.025
    out = tmp_path / "my-servos.toml"
    ps = physical(hung, gain=gain, latency=latency, noise=1.0, quantum=2.0, seed=int(gain))
    with BusEmulator(ids=IDS, physics=ps) as em:
        # --max-late and --timeout: a machine shared with other jobs stalls the emulator's thread at times
        code = main(["identify", "--port", em.path, "--timeout", "1", "--joints", ",".join(joints),
                     "--repeats", "3", "--max-late", "5", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    data = robot_data.load(out)
    assert data.servo.position_gain == pytest.approx(gain, rel=0.15)
    assert data.servo.latency == pytest.approx(latency, abs=0.010)
    assert data.servo.no_load_speed() == pytest.approx(ps.stall / ps.damping, rel=0.15)
    assert sorted(data.identified) == sorted(joints)
    for joint in joints:
        fig = data.identified[joint]
        assert fig["position_gain"] == pytest.approx(gain, rel=0.25), joint  # one joint, three repeats
        assert fig["latency"] == pytest.approx(latency, abs=0.010), joint
        assert fig["repeats"] == 3 and 0 < fig["rms_deg"] < 0.5
    assert "RMS" in err and f"wrote {out}" in err
    # the Robot, and so every command, takes it
    assert robonova.load(robot_data=out).servo.position_gain == data.servo.position_gain


def test_joints_must_be_joints():
    from robonova.commands.identify import joints_of

    assert joints_of("l_knee, r_knee,l_knee") == ["l_knee", "r_knee"]
    with pytest.raises(InvalidInput, match="l_kneee"):
        joints_of("l_kneee")


# --- read-back during a walk ----------------------------------------------------------------

@pytest.fixture(scope="module")
def short_walk(gate_walk):
    return gate_walk  # tests/conftest.py: short, and balanced enough for the gate


def test_send_record_names_a_servo_that_departs_from_the_servo_model(tmp_path, short_walk, capsys):
    """An emulated knee that takes its commands and never moves (stalled): send --record
    reports every joint's largest departure from the model's prediction, and names the knee in
    the summary and in the record's figure; the other servos stay within the bound."""
    from robonova import table as gait_table
    from robonova.figures.record import plot_record
    from robonova.servo.emulator import Faults
    from robonova.servo.record import DEPARTURE_BOUND, read_record

    walk = tmp_path / "walk.csv"
    gait_table.write(short_walk, walk)
    pulses = CALIB.to_pulses(list(CALIB.ids), short_walk.commanded[0])
    start = {CALIB[j].id: int(p) for j, p in zip(CALIB.ids, pulses)}
    knee = CALIB["l_knee"].id
    start[knee] -= 150  # it stalled 15° short of the walk's first row
    rec = tmp_path / "meas.csv"
    with BusEmulator(ids=IDS, pulses=start, faults=Faults(stuck=frozenset({knee}))) as em:
        code = main(["send", str(walk), "--port", em.path, "--record", str(rec),
                     "--departure-bound", "8"])
    err = capsys.readouterr().err
    assert code == 0, err
    summary = next(line for line in err.splitlines() if line.startswith("read-back against the servo model"))
    assert "l_knee" in summary and "r_knee" in summary and "l_hip_pitch" in summary
    warnings = [line for line in err.splitlines() if "beyond the 8° bound" in line]
    assert len(warnings) == 1 and "l_knee (servo 7)" in warnings[0]
    rows = read_record(rec)
    assert DEPARTURE_BOUND == pytest.approx(math.radians(5))  # the default, not the 8° asked for
    assert float(rows[0]["departure_bound_rad"]) == pytest.approx(math.radians(8), abs=1e-6)
    assert plot_record(rec, tmp_path / "meas.png") == ["l_knee"]
    assert (tmp_path / "meas.png").stat().st_size > 1000
