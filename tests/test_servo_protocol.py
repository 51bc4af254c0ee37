"""The HMI protocol: every command encoded and decoded; the checked example; calibration."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import robonova
from robonova.robot import calibration
from robonova.servo import protocol as P


def test_checked_example_frame():
    assert P.encode("move", 0, 1500) == bytes.fromhex("8000 05DC 9F 0000".replace(" ", ""))


@pytest.mark.parametrize("name,args,code,p1,p2", [
    ("move", (5, 2450), 0x05, 0x09, 0x92), ("read_eeprom", (0x29,), 0xE1, 0x29, 0),
    ("write_eeprom", (0x29, 7), 0xE2, 0x29, 7), ("read_ram", (3,), 0xE3, 3, 0),
    ("write_ram", (3, 9), 0xE4, 3, 9), ("read_position", (), 0xE5, 0, 0),
    ("move_all", (1500,), 0xE6, 0x05, 0xDC), ("read_id_version", (), 0xE7, 0, 0),
    ("read_pulse_voltage", (), 0xE8, 0, 0), ("speed_position", (9, 30), 0xE9, 9, 30),
    ("select_parameter", (2,), 0xEA, 0, 2), ("run", (True,), 0xEB, 0, 1), ("run", (False,), 0xEB, 0, 0),
    ("release", (), 0xEF, 0, 0),
])
def test_every_command_of_tables_3_5_and_3_6(name, args, code, p1, p2):
    f = P.encode(name, *args)
    assert f[:4] == bytes([0x80, code, p1, p2]) and f[5:] == b"\0\0"
    assert (sum(f[:5]) % 256) == 0  # header + command + params + checksum = 0 (mod 256)
    d = P.decode(f)
    assert d.command.name == name and (d.p1, d.p2) == (p1, p2)


@pytest.mark.parametrize("name,answer,value", [
    ("speed_position", (0x05, 0xDC), 1500), ("read_position", (0x09, 0x92), 2450),
    ("read_eeprom", (42, 0x03), 42), ("read_id_version", (0x10, 5), (0x10, 5)),
    ("read_pulse_voltage", (150, 66), (150, 66)), ("release", (0x03, 0x06), None),
    ("write_ram", (0x03, 0x03), None), ("move", (0, 0), None),
])
def test_answers_decoded_from_the_last_two_slots(name, answer, value):
    args = {"speed_position": (1, 0), "read_eeprom": (1,), "write_ram": (1, 2), "move": (1, 1500)}.get(name, ())
    f = P.encode(name, *args)
    assert P.decode(f[:5] + bytes(answer)).answer() == value


def test_fixed_answer_bytes_checked():
    f = P.encode("release")
    with pytest.raises(P.ProtocolError, match="answer byte 2 is 0x05, expected 0x06"):
        P.decode(f[:5] + bytes([0x03, 0x05])).answer()


@given(st.integers(0, 127), st.integers(550, 2450))
def test_move_round_trip(servo_id, pulse):
    d = P.decode(P.encode("move", servo_id, pulse))
    assert d.servo_id == servo_id and d.pulse_param == pulse


@given(st.sampled_from(sorted(P.BY_CODE)), st.integers(0, 255), st.integers(0, 255), st.integers(0, 255),
       st.integers(0, 255))
def test_frame_round_trip_and_corruption(code, p1, p2, a1, a2):
    f = P.frame(code, p1, p2)[:5] + bytes([a1, a2])
    d = P.decode(f)
    assert (d.command.code, d.p1, d.p2, d.a1, d.a2) == (code, p1, p2, a1, a2)
    for i in range(1, 5):  # any damaged byte of the checked part is caught
        bad = bytearray(f)
        bad[i] ^= 0x01
        with pytest.raises(P.ProtocolError):
            P.decode(bytes(bad))


@pytest.mark.parametrize("bad", [b"\x81\x00\x05\xdc\x9e\x00\x00", b"\x80\x00\x05", b"\x80\xf5\x00\x00\x8b\x00\x00"])
def test_invalid_frames(bad):
    with pytest.raises(P.ProtocolError):
        P.decode(bad)


@pytest.mark.parametrize("name,args", [("move", (128, 1500)), ("move", (0, 70000)), ("select_parameter", (4,)),
                                       ("nope", ()), ("read_ram", (300,))])
def test_invalid_commands(name, args):
    with pytest.raises(P.ProtocolError):
        P.encode(name, *args)


def test_bus_budget_numbers():
    assert P.COMMANDS_PER_S == pytest.approx(249.35, abs=0.01)
    assert P.COMMANDS_PER_S / 10 == pytest.approx(24.94, abs=0.01)  # docs/servo-protocol.md: 10 leg servos
    assert P.COMMANDS_PER_S / 18 == pytest.approx(13.85, abs=0.01)


@pytest.mark.parametrize("name", ["default", "thesis-2016"])
def test_calibration_both_ways(name, rng):
    """Inside what both the model's limits and the servos' pulse range allow (the thesis's
    offsets cover less than the model's limits), rad -> µs -> rad loses at most half a pulse;
    one pulse past either end of a servo's range is refused."""
    calib = calibration.load(name)
    joints = list(robonova.JOINT_NAMES)
    lim = robonova.load().limits()
    half_pulse = np.radians(0.05)  # 10 µs/°: half a µs is 0.05°
    ranges = [calib.servo_range(j) for j in joints]
    lo = np.array([max(lim[j][0], r[0] + half_pulse) for j, r in zip(joints, ranges)])
    hi = np.array([min(lim[j][1], r[1] - half_pulse) for j, r in zip(joints, ranges)])
    assert np.all(hi - lo > np.radians(20)), [j for j, a, b in zip(joints, lo, hi) if b - a <= np.radians(20)]
    q = lo + (hi - lo) * rng.uniform(0.0, 1.0, (200, 18))
    q = np.vstack([q, lo, hi])  # both ends of the representable range too
    pulses = calib.to_pulses(joints, q)
    assert pulses.dtype.kind == "i" and pulses.min() >= 550 and pulses.max() <= 2450
    back = calib.from_pulses(joints, pulses)
    assert np.abs(back - q).max() <= half_pulse + 1e-12
    # one pulse (0.1°) past either end of each servo's range is refused, naming the joint
    for j, (a, b) in zip(joints, ranges):
        for v in (a - np.radians(0.1), b + np.radians(0.1)):
            with pytest.raises(calibration.PulseRangeError, match=f"{j} .servo {calib[j].id}."):
                calib.to_pulses([j], [v])
    if name == "thesis-2016":  # why the model's whole range is not the test's: the offsets differ
        full = [lim[j] for j in joints]
        assert any(r[0] > f[0] + 1e-9 or r[1] < f[1] - 1e-9 for r, f in zip(ranges, full))


def test_calibration_eq_3_1_and_refusal():
    calib = calibration.load("default")
    m = calib["l_knee"]  # direction +1, zero -80°
    assert calib.to_pulses(["l_knee"], [np.radians(80)])[0] == 1500
    assert calib.to_pulses(["l_knee"], [np.radians(90)])[0] == 1600
    with pytest.raises(calibration.PulseRangeError) as e:
        calib.to_pulses(["l_knee"], [[np.radians(80)], [np.radians(176)]], times=[0.0, 0.5])
    assert "l_knee (servo 7)" in str(e.value) and "at t = 0.500 s" in str(e.value) and "2460 µs" in str(e.value)
    assert m.direction == 1


def test_calibration_file_errors(tmp_path):
    bad = tmp_path / "c.toml"
    bad.write_text('[joints]\nl_knee = { id = 7, direction = 2, zero_deg = 0 }\n')
    with pytest.raises(robonova.ConfigError, match="no servo for"):
        calibration.load(bad)
    text = open(calibration.CALIBRATION_DIR / "default.toml").read().replace("id = 1,", "id = 0,")
    bad.write_text(text)
    with pytest.raises(robonova.ConfigError, match="servo id 0 is used by more than one joint"):
        calibration.load(bad)
    with pytest.raises(robonova.ConfigError, match="unknown calibration"):
        calibration.load("mine")
