"""`robonova plan`, `presets`, `plot`: what a user types, and the refusals."""

import hashlib
import json

import pytest

from robonova import table as gait_table
from robonova.cli import main


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_plan_default_writes_table_and_metadata(in_tmp, capsys, robot):
    assert main(["plan"]) == 0
    meta = json.loads((in_tmp / "walk.json").read_text())
    assert meta["format"] == "robonova-gait-table" and meta["version"] == 4
    assert meta["urdf_sha256"] == robot.hash
    assert meta["sample_period"] == pytest.approx(0.05)
    assert meta["parameters"]["steps"] == 4 and meta["preset"] == "default"
    s = meta["summary"]
    for key in ("duration", "distance", "min_zmp_margin", "min_joint_limit_margin", "min_singular_margin",
                "peak_joint_speed", "peak_torque_ratio"):
        assert key in s
    assert 0 < s["peak_torque_ratio"]["value"] <= 0.8  # the default walk passes check's torque test
    assert meta["csv_sha256"] == hashlib.sha256((in_tmp / "walk.csv").read_bytes()).hexdigest()
    assert s["min_zmp_margin"]["value"] > 0
    tab = gait_table.read(in_tmp / "walk.csv", model_hash=robot.hash)
    assert list(gait_table.COLUMNS[:2]) == ["t", "phase"] and tab.joints.shape[1] == 18
    assert "min ZMP margin" in capsys.readouterr().out


def test_plan_preset_steps_and_config_overrides(in_tmp):
    cfg = in_tmp / "my-gait.toml"
    cfg.write_text("foot_height = 0.015\nsteps = 1\n")
    assert main(["plan", "--preset", "thesis-2016", "--steps", "4", "-o", "a.csv"]) == 0
    a = json.loads((in_tmp / "a.json").read_text())
    assert a["parameters"]["steps"] == 4 and a["parameters"]["double_support_time"] == 0.2
    assert a["summary"]["duration"] == pytest.approx(6.0)
    assert main(["plan", "--config", str(cfg), "--step-length", "0.025", "-o", "b.csv"]) == 0
    b = json.loads((in_tmp / "b.json").read_text())["parameters"]
    assert b["foot_height"] == 0.015 and b["steps"] == 1 and b["step_length"] == 0.025


@pytest.mark.parametrize("argv,needle", [
    (["--step-time", "0"], "step_time = 0.0 must be in [0.1, 10] s"),
    (["--step-time", "-1"], "step_time = -1.0 must be in [0.1, 10] s"),
    (["--double-support-time", "1.0"], "double_support_time = 1.0 must be < step_time = 1.0 s"),
    (["--body-height", "0.2"], "body_height = 0.2 must be < 0.1"),
    (["--step-length", "0.3"], "step_length = 0.3 must be in [-0.12, 0.12] m"),
    (["--step-length", "0.11"], "left leg out of reach at t = 0.650 s by 2.6 mm"),
    (["--preset", "nope"], "unknown preset 'nope'"),
    (["--sample-period", "0.03"], "sample_period = 0.03 must be a whole fraction of step_time"),
    (["--steps", "-1"], "steps = -1 must be in [0, 100]"),
    # each message names the parameter at fault (not another one a later check trips on)
    (["--body-overshoot", "-1"], "body_overshoot = -1.0 must be in"),
    (["--hip-half-width", "10"], "hip_half_width = 10.0 must be in"),
    (["--foot-height", "0.09"], "foot_height = 0.09 must be < 0.080"),
    (["--step-time", "1e308"], "step_time = 1e+308 must be in"),
    (["--sample-period", "1e-9"], "sample_period = 1e-09 must be in"),
    (["--step-time", "10", "--sample-period", "0.002", "--steps", "100"], "sample_period = 0.002 must be >= "),
    (["--body-height", "nan"], "body_height = nan must be a finite number"),
])
def test_bad_parameters_refused_one_line_exit_2(in_tmp, capsys, argv, needle):
    assert main(["plan", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (in_tmp / "walk.csv").exists()


def test_unknown_config_key_refused(in_tmp, capsys):
    (in_tmp / "g.toml").write_text("stepp_length = 0.02\n")
    assert main(["plan", "--config", "g.toml"]) == 2
    assert "unknown key 'stepp_length'" in capsys.readouterr().err


def test_presets_lists_parameters(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    assert "thesis-2016" in out and "default" in out and "body_overshoot" in out


@pytest.mark.parametrize("ext,magic", [(".png", b"\x89PNG"), (".svg", b"<?xml"), (".pdf", b"%PDF")])
def test_plot_formats(in_tmp, ext, magic):
    assert main(["plan", "--steps", "1"]) == 0
    assert main(["plot", "walk.csv", "-o", "walk" + ext]) == 0
    assert (in_tmp / ("walk" + ext)).read_bytes()[:len(magic)] == magic


def test_plot_refuses_unknown_format(in_tmp, capsys):
    assert main(["plan", "--steps", "1"]) == 0
    assert main(["plot", "walk.csv", "-o", "walk.bmp"]) == 2
    assert "extension" in capsys.readouterr().err


@pytest.mark.parametrize("argv,failing", [
    ([], set()),  # the default walk passes every check: no warning
    (["--preset", "thesis-2016"], {"zmp", "torque", "bus"}),
    (["--step-length", "0.07", "--body-height", "0.15"], {"speed", "joint_limit", "torque"}),
])
def test_plan_warns_once_per_check_that_check_fails(in_tmp, capsys, argv, failing):
    assert main(["plan", *argv, "-o", "w.csv"]) == 0  # written and exit 0 all the same
    out, err = capsys.readouterr()
    assert (in_tmp / "w.csv").exists() and "wrote w.csv" in out
    warned = [ln for ln in err.splitlines() if ln.startswith("warning: fails check ")]
    assert len(warned) == len(err.splitlines())  # nothing else on stderr
    checks = [ln.split()[3].rstrip(":") for ln in warned]
    assert len(checks) == len(set(checks))  # once per check
    assert main(["check", "w.csv", "--json"]) == (1 if failing else 0)
    report = json.loads(capsys.readouterr().out)["tables"][0]
    assert set(checks) == failing == {f["check"] for f in report["failures"]}  # exactly as check fails it
    for ln in warned:  # in check's words
        assert any(f["message"] in ln for f in report["failures"])


def test_plan_prints_the_peak_torque_ratio(in_tmp, capsys):
    assert main(["plan", "-o", "w.csv"]) == 0
    out = capsys.readouterr().out
    tq = json.loads((in_tmp / "w.json").read_text())["summary"]["peak_torque_ratio"]
    line = next(ln for ln in out.splitlines() if "peak torque ratio" in ln)
    assert f"{tq['value']:.2f} " in line and tq["joint"] in line and f"t = {tq['t']:.3f} s" in line
    assert f"{abs(tq['torque']):.3f} of {tq['available']:.3f} N·m" in line
    assert main(["plan", "--step-length", "0.07", "--body-height", "0.15", "-o", "f.csv"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "peak torque ratio" in ln)
    assert "needs 9.03 rad/s" in line and "no torque left" in line and "1000000000" not in line and "e+09" not in line


def test_plan_help_says_it_warns_and_exits_0(capsys):
    with pytest.raises(SystemExit):
        main(["plan", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "one warning line on stderr" in text and "exit status is 0" in text
