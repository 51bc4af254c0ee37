"""The real pyserial code against the bus emulator on a pseudo-terminal: pacing, faults, Ctrl-C.

Set ROBONOVA_TEST_PORT to a real port to rerun the bus tests that need no fault injection
against a robot (like pyserial's own tests with a port argument).
"""

import csv
import os
import re
import signal
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from robonova import table as gait_table
from robonova.cli import main
from robonova.planners import params, plan
from robonova.robot import calibration, load
from robonova.servo import protocol as P
from robonova.servo import sender
from robonova.servo.bus import BadEcho, BusError, BusTimeout, NoAnswer, PortError, ServoBus
from robonova.servo.emulator import BusEmulator, Faults

CALIB = calibration.load("default")
IDS = sorted(CALIB.ids.values())


@pytest.fixture(scope="module")
def short_table():
    # a walk that passes send's gate (its ZMP 5.9 mm inside), short: 1.6 s, 33 samples
    p = params.load_preset("default").replace(steps=0, step_time=0.8, double_support_time=0.48,
                                              step_length=0.02)
    return plan.plan(p)


@pytest.fixture
def table_file(tmp_path, short_table):
    path = tmp_path / "walk.csv"
    gait_table.write(short_table, path)
    return path


def start_pulses(table):
    """Emulated servos standing exactly at the table's first row (its servo targets)."""
    pulses = CALIB.to_pulses(list(CALIB.ids), table.commanded[0])
    return {CALIB[j].id: int(p) for j, p in zip(CALIB.ids, pulses)}


@pytest.fixture
def emu(request):
    kwargs = getattr(request, "param", {})
    em = BusEmulator(ids=IDS, **kwargs)
    em.start()
    yield em
    em.stop()


def test_transactions_and_answers(emu):
    with ServoBus.open(emu.path) as bus:
        assert bus.read_position(5) == 1500
        bus.move(5, 1600)
        time.sleep(0.05)  # the emulated servo turns at 364.5 °/s: 100 µs take 27 ms
        assert bus.read_position(5) == 1600
        assert bus.command("read_eeprom", 0x29) == 0  # the ids ANDed over the bus
        assert bus.command("write_ram", 3, 7) is None and bus.command("run", True) is None
        bus.release()
    assert emu.frames == 7 and all(not s.running for s in emu.servos.values())


def test_version_of_a_single_servo():
    with BusEmulator(ids=[9]) as em, ServoBus.open(em.path) as bus:
        assert bus.id_version() == (0x10, 9)


@pytest.mark.parametrize("emu", [{"faults": Faults(mute=frozenset({7}))}], indirect=True)
def test_mute_servo_named(emu):
    with ServoBus.open(emu.path) as bus:
        bus.read_position(6)
        with pytest.raises(NoAnswer) as e:
            bus.read_position(7)
    assert e.value.servo == 7 and "servo 7" in str(e.value) and emu.path in str(e.value)


@pytest.mark.parametrize("emu", [{"faults": Faults(garbage_every=2)}], indirect=True)
def test_resynchronises_after_garbage(emu):
    with ServoBus.open(emu.path) as bus:
        for k in range(20):
            bus.move(5, 1500 + k)
        assert bus.garbage_skipped > 0


@pytest.mark.parametrize("emu", [{"faults": Faults(corrupt_every=3)}], indirect=True)
def test_bad_checksum_in_echo(emu):
    with ServoBus.open(emu.path) as bus:
        bus.move(5, 1500)
        bus.move(5, 1500)
        with pytest.raises(BadEcho, match="bad checksum in the echo"):
            bus.move(5, 1500)


@pytest.mark.parametrize("emu", [{"faults": Faults(hangup_after=2)}], indirect=True)
def test_silent_bus_times_out(emu):
    with ServoBus.open(emu.path, timeout=0.05) as bus:
        bus.move(5, 1500)
        bus.move(5, 1500)
        bus.t = 1.25
        with pytest.raises(BusTimeout) as e:
            bus.move(5, 1500)
    assert "servo 5 at t = 1.250 s: no echo within 50 ms" in str(e.value)


@pytest.mark.parametrize("emu", [{"echo": False}], indirect=True)
def test_adapter_without_echo(emu):
    with ServoBus.open(emu.path, echo=False) as bus:
        assert bus.read_position(5) == 1500
    with ServoBus.open(emu.path, echo=True, timeout=0.05) as bus:
        with pytest.raises(BusError, match="did not come back|no echo"):
            bus.move(5, 1500)


def test_port_missing_and_busy(emu):
    with pytest.raises(PortError, match="no such port"):
        ServoBus.open("/dev/robonova-missing")
    with ServoBus.open(emu.path):
        with pytest.raises(PortError, match="busy"):
            ServoBus.open(emu.path)


PERMISSION_DENIED = "cannot open it: permission denied (add yourself to the dialout group, or run as a user who may use it)"


def _open_as(port: str, uid: int | None) -> str:
    """``ServoBus.open(port)``'s PortError message, in this process or (``uid``) in a forked
    child that gave up root for that user first."""
    if uid is None:
        with pytest.raises(PortError) as e:
            ServoBus.open(port)
        return str(e.value)
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: drop root, try the port, report, leave without pytest's cleanup
        code = 1
        try:
            os.close(r)
            os.setgroups([])
            os.setgid(uid)
            os.setuid(uid)
            try:
                ServoBus.open(port).close()
                os.write(w, b"opened")
            except PortError as e:
                os.write(w, str(e).encode())
            code = 0
        finally:
            os._exit(code)
    os.close(w)
    with os.fdopen(r, "rb") as f:
        message = f.read().decode()
    assert os.waitpid(pid, 0)[1] == 0
    return message


def test_permission_denied():
    """A port its user may not open (a dialout device to a user outside the group): one
    PortError naming it. Root may open any file, so as root (CI) the open runs in a forked
    child that became nobody: the same EACCES a user meets, from the real open(2)."""
    root = os.geteuid() == 0
    with tempfile.TemporaryDirectory(dir="/tmp") as d:
        Path(d).chmod(0o755)
        port = Path(d) / "ttyAMA0"
        port.write_text("")
        port.chmod(0o600 if root else 0)  # root's own file to nobody, or nobody's file at all
        message = _open_as(str(port), 65534 if root else None)
    assert message == f"{port}: {PERMISSION_DENIED}"


def test_permission_denied_message(monkeypatch):
    import serial

    def refuse(*a, **k):
        raise serial.SerialException("[Errno 13] could not open port /dev/ttyAMA0: [Errno 13] Permission denied")

    monkeypatch.setattr(serial, "serial_for_url", refuse)
    with pytest.raises(PortError, match="/dev/ttyAMA0: cannot open it: permission denied .*dialout"):
        ServoBus.open("/dev/ttyAMA0")


def test_frames_only_carry_changed_servos(short_table):
    plan_ = sender.plan_frames(short_table, CALIB)
    assert len(plan_.commands(0)) == 18  # every servo once
    later = [len(plan_.commands(k)) for k in range(1, len(plan_.t))]
    assert max(later) <= int(plan_.moving.sum()) == 10  # arms and head never again
    assert plan_.rate == pytest.approx(20.0)


def test_budget_refusal_names_the_maximum(short_table, table_file, capsys):
    with pytest.raises(sender.BudgetError) as e:
        sender.plan_frames(short_table, CALIB, rate=30)
    assert e.value.max_rate == pytest.approx(P.COMMANDS_PER_S / 10)
    assert main(["send", str(table_file), "--dry-run", "--rate", "30"]) == 2
    assert "at most 24.94 frames/s" in capsys.readouterr().err


def test_out_of_range_pulse_refused_before_the_first_byte(short_table, tmp_path, emu, capsys):
    """A table inside the joints' limits whose pulses leave the servo's range (a calibration
    whose zero offset puts the knee's crouch past 2450 µs) is refused before any byte."""
    knee = short_table.commanded[:, 10]
    k = int(np.argmax(knee))
    zero = (2460 - 1500) / 10 - np.degrees(knee[k])  # the deepest knee target at 2460 µs
    text = calibration.CALIBRATION_DIR.joinpath("default.toml").read_text()
    text, n = re.subn(r"(l_knee +=.*zero_deg = )-80\.0", rf"\g<1>{zero:.4f}", text)
    assert n == 1
    shifted = tmp_path / "shifted.toml"
    shifted.write_text(text)
    with pytest.raises(calibration.PulseRangeError) as e:  # what the servo map makes of the knee's targets
        calibration.load(shifted).to_pulses(["l_knee"], knee[:, None], times=short_table.t)
    assert "l_knee (servo 7)" in str(e.value) and "outside the servo's 550..2450 µs" in str(e.value)
    path = tmp_path / "walk.csv"
    gait_table.write(short_table, path)
    assert main(["send", str(path), "--port", emu.path, "--calibration", str(shifted)]) == 2
    assert capsys.readouterr().err == f"robonova send: error: {e.value}\n"
    assert emu.frames == 0


def test_joint_outside_its_limits_refused_before_the_first_byte(short_table, tmp_path, emu, capsys):
    """The gate's first check: a table row outside the joint's limits (the URDF's, which the
    default servo map's range sets), refused before any byte, naming joint, time and limits."""
    q = short_table.joints.copy()
    q[3, 10] = np.radians(179)  # l_knee: past its 150° limit (and 2490 µs with the default map)
    path = tmp_path / "bad.csv"
    gait_table.write(short_table.__class__(**{**short_table.__dict__, "joints": q}), path)
    assert main(["send", str(path), "--port", emu.path]) == 2
    lo, hi = load().limits()["l_knee"]
    assert capsys.readouterr().err == ("robonova send: error: the table: l_knee = 3.1241 rad at t = 0.150 s is outside "
                                       f"its limits [{lo:.4f}, {hi:.4f}] rad\n")
    assert emu.frames == 0
def test_dry_run_prints_time_id_hex(table_file, capsys):
    assert main(["send", str(table_file), "--dry-run"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("# ") and "frames/s" in lines[0]
    t, sid, *hexbytes = lines[2].split()
    assert float(t) == 0.0 and 0 <= int(sid) <= 17 and len(hexbytes) == 7 and hexbytes[0] == "80"
    frame = bytes.fromhex("".join(hexbytes))
    assert P.decode(frame).servo_id == int(sid)


def test_pacing_on_the_pty_at_real_byte_timing(short_table, table_file, capsys):
    with BusEmulator(ids=IDS, real_timing=True, pulses=start_pulses(short_table)) as em:
        t0 = time.monotonic()
        assert main(["send", str(table_file), "--port", em.path, "--no-ramp"]) == 0
        elapsed = time.monotonic() - t0
        times = np.array([t for t, f in em.log if f[1] <= P.MAX_ID])
    # the walk takes its planned time (never less; the command's own checks come on top, and
    # take a while on a loaded machine), and the frames come at 20 Hz
    assert short_table.duration * 0.98 < elapsed < short_table.duration * 1.1 + 5.0
    # each frame's first command, by the frames' own command counts (not by timing gaps, which
    # a loaded machine's scheduling blurs): frame 0 holds every servo, later ones the changed
    frames = sender.plan_frames(short_table, CALIB)
    counts = [len(frames.commands(k)) for k in range(len(frames.t))]
    assert len(times) == sum(counts)
    starts = times[np.cumsum([0] + counts[:-1])][[c > 0 for c in counts]]
    # the schedule is absolute (a monotonic clock), so the frames' mean period is the sender's
    # pacing; a single gap also holds the emulator thread's wake-up jitter on a loaded machine
    gaps = np.diff(starts[1:])
    assert abs((starts[-1] - starts[1]) / (len(starts) - 2) - 0.05) < 0.0025  # 5 %: the walk in its time
    assert abs(np.median(gaps) - 0.05) < 0.01
    assert "20.00 frames/s" in capsys.readouterr().err


def test_ramp_starts_where_the_robot_is(short_table, table_file):
    with BusEmulator(ids=IDS) as em:  # every servo at 1500 µs, far from the table's crouch
        assert main(["send", str(table_file), "--port", em.path]) == 0
        moves = [(f[1], (f[2] << 8) | f[3]) for _, f in em.log if f[1] <= P.MAX_ID]
        knee = CALIB["l_knee"].id
        knee_moves = [p for i, p in moves if i == knee]
        # the ramp ends at the first frame the walk sends: the table's servo targets (its
        # angles plus the stance knee's sag, 1.3° here), not its planned angles
        first = sender.plan_frames(short_table, CALIB).pulses[0, 10]
        assert first == CALIB.to_pulses(["l_knee"], [short_table.commanded[0, 10]])[0]
        assert first != CALIB.to_pulses(["l_knee"], [short_table.joints[0, 10]])[0]
        assert first != 1500 and first in knee_moves
        ramp = knee_moves[:knee_moves.index(first) + 1]
        # from 1500 µs, in small steps (no jump), to the table's first row
        assert len(ramp) > 10 and np.abs(np.diff([1500] + ramp)).max() < 40  # 4° a frame at most


def test_record_desired_vs_measured(short_table, table_file, tmp_path, capsys):
    out = tmp_path / "meas.csv"
    with BusEmulator(ids=IDS, pulses=start_pulses(short_table)) as em:
        # two reads a frame need 12 commands a frame: the walk is resampled (slower), hence the tolerance
        assert main(["send", str(table_file), "--port", em.path, "--record", str(out), "--no-ramp",
                     "--read-per-frame", "2", "--resample-tolerance", "3"]) == 0
    frames = len(sender.plan_frames(short_table, CALIB, read=True, reads_per_frame=2).t)
    rows = list(csv.DictReader(out.open()))
    assert set(rows[0]) == {"t", "servo_id", "joint", "desired_pulse_us", "measured_pulse_us", "desired_rad",
                            "measured_rad", "predicted_rad", "departure_bound_rad"}
    read = [r for r in rows if r["measured_pulse_us"]]
    assert len(rows) == 10 * frames and len(read) == 2 * frames
    err = [abs(int(r["measured_pulse_us"]) - int(r["desired_pulse_us"])) for r in read]
    assert np.median(err) < 30  # the emulated servos follow at 364.5 °/s
    assert main(["plot", str(out), "-o", str(tmp_path / "meas.png")]) == 0


def test_bus_hangs_up_mid_walk(short_table, table_file, tmp_path, capsys):
    out = tmp_path / "meas.csv"
    with BusEmulator(ids=IDS, pulses=start_pulses(short_table), faults=Faults(hangup_after=60)) as em:
        code = main(["send", str(table_file), "--port", em.path, "--no-ramp", "--record", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    line = [l for l in err.splitlines() if l.startswith("robonova send: error")][0]
    assert em.path in line and "servo" in line and "at t = " in line and "no echo" in line
    assert "Traceback" not in err and not out.exists()


def test_closed_line_mid_walk(short_table, table_file, capsys):
    """The emulator closes its end after 40 frames: the 41st command's read fails (EIO) and
    send stops with one line naming the port, that command's servo and walk time; exit 1."""
    plan_ = sender.plan_frames(short_table, CALIB)
    # read every servo back (18), set each once (18), then the frames from t = 0.05 s
    sent = [(int(i), None) for i in plan_.ids] + [(i, None) for i, _ in plan_.commands(0)]
    sent += [(i, float(plan_.t[k])) for k in range(1, len(plan_.t)) for i, _ in plan_.commands(k)]
    servo, t = sent[40]
    with BusEmulator(ids=IDS, pulses=start_pulses(short_table), faults=Faults(hangup_after=40, hangup="close")) as em:
        assert main(["send", str(table_file), "--port", em.path, "--no-ramp"]) == 1
        port = em.path
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2 and err[0].startswith("33 frames at 20.00 frames/s")
    assert err[1] == f"robonova send: error: {port} servo {servo} at t = {t:.3f} s: the line went down (the port " \
                     "closed, or the adapter was unplugged)"


def test_ctrl_c_stops_at_a_frame_boundary_and_exits_130(short_table, table_file, capsys):
    with BusEmulator(ids=IDS, real_timing=True, pulses=start_pulses(short_table)) as em:
        threading.Timer(0.4, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
        code = main(["send", str(table_file), "--port", em.path, "--no-ramp", "--release-on-exit"])
        frames = list(em.log)
        running = [s.running for s in em.servos.values()]
    assert code == 130
    assert "stopped by SIGINT at a frame boundary" in capsys.readouterr().err
    assert frames[-1][1][1] == 0xEF and not any(running)  # released on exit
    moves = [f for _, f in frames if f[1] <= P.MAX_ID]
    assert 18 < len(moves) < 18 + 10 * 20  # some frames, not all


def test_servos_scan_and_pose(capsys):
    with BusEmulator(ids=IDS) as em:
        assert main(["servos", "--port", em.path, "--ids", "0-20"]) == 0
        out = capsys.readouterr().out
        assert "18 servos answer" in out and "l_knee" in out
        assert main(["pose", "--port", em.path, "--set", "l_knee=1.2", "--set", "l_hip_pitch=-0.5"]) == 0
        knee = em.servos[CALIB["l_knee"].id]
        assert abs(knee.target - CALIB.to_pulses(["l_knee"], [1.2])[0]) == 0
        assert main(["pose", "--port", em.path, "--set", "l_knee=-1"]) == 2
        assert "outside its limits" in capsys.readouterr().err


def test_emulate_command_prints_its_path(capsys):
    assert main(["emulate", "--serve-for", "0.1"]) == 0
    assert capsys.readouterr().out.strip().startswith("/dev/pts/")


def test_send_port_errors_are_one_line(table_file, capsys):
    assert main(["send", str(table_file), "--port", "/dev/robonova-missing"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "/dev/robonova-missing: cannot open it: no such port" in err[1]


@pytest.fixture
def knee_port():
    """ROBONOVA_TEST_PORT (a real bus), or else an emulator with the left knee at 1620 µs."""
    if "ROBONOVA_TEST_PORT" in os.environ:
        yield os.environ["ROBONOVA_TEST_PORT"], None
        return
    with BusEmulator(ids=IDS, pulses={CALIB["l_knee"].id: 1620}) as em:
        yield em.path, 1620


def test_port_answers(knee_port):
    """The left knee's servo answers a position read within its range (exactly where the
    emulator holds it; anywhere in 550..2450 µs on a robot)."""
    port, expected = knee_port
    with ServoBus.open(port) as bus:
        pulse = bus.read_position(CALIB["l_knee"].id)
    assert 550 <= pulse <= 2450 and (expected is None or pulse == expected)
