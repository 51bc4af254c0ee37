"""What the commands print is readable (issue 23, point 11): units and meanings, no raw floats
or dicts, no "-0.000", one URL, the emulator's activity, the compiler's expected duration."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
import time

import pytest

from robonova.cli import main

RAW_FLOAT = re.compile(r"\d\.\d{6,}")  # a float printed with its full repr (1.6099999999999997)


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_presets_print_units_and_what_unset_means(capsys):
    assert main(["presets"]) == 0
    out = capsys.readouterr().out
    assert "None" not in out and not RAW_FLOAT.search(out)
    assert re.search(r"^\s+weight_shift_time\s+unset: the thesis's cubic over t_p / 2$", out, re.M)
    assert re.search(r"^\s+body_height\s+0\.18 m$", out, re.M) and re.search(r"^\s+step_time\s+1 s$", out, re.M)
    assert re.search(r"^\s+steps\s+4$", out, re.M) and re.search(r"^\s+first_foot\s+left$", out, re.M)


def test_default_preset_says_the_torque_ratio_the_planner_finds(in_tmp, capsys):
    """The description's "needs 0.74 of its torque" is the default walk's own peak ratio, and
    the README says the same figure."""
    from pathlib import Path

    from robonova.planners import params

    assert main(["presets", "default"]) == 0
    capsys.readouterr()
    assert main(["plan", "-o", "d.csv"]) == 0
    ratio = json.loads((in_tmp / "d.json").read_text())["summary"]["peak_torque_ratio"]["value"]
    assert f"needs {ratio:.2f} of its torque" in params.preset_description("default")
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    assert f"needs {ratio:.2f} of the torque its servo has" in " ".join(readme.split())


def test_presets_write_a_gait_file_that_plans_the_preset(in_tmp, capsys):
    assert main(["presets", "thesis-2016", "-o", "my-gait.toml"]) == 0
    assert "wrote my-gait.toml" in capsys.readouterr().err
    assert main(["plan", "--config", "my-gait.toml", "-o", "a.csv"]) == 0
    assert main(["plan", "--preset", "thesis-2016", "-o", "b.csv"]) == 0
    a, b = (json.loads((in_tmp / f).read_text()) for f in ("a.json", "b.json"))
    assert a["parameters"] == b["parameters"] and a["csv_sha256"] == b["csv_sha256"]
    assert main(["presets", "-o", "x.toml"]) == 2  # which preset? one line, exit 2
    assert "name it" in capsys.readouterr().err and not (in_tmp / "x.toml").exists()


def test_params_text_gives_units_and_what_changed():
    from robonova.commands.plan import params_text
    from robonova.planners import params

    p = params.load_preset("default")
    text = params_text(p.replace(body_height=0.17912345, weight_shift_time=0.5), p)
    assert "body_height 0.1791 m (was 0.1800 m)" in text and "weight_shift_time 0.500 s (was unset" in text
    assert text.endswith("step_time 1.000 s") and "{" not in text and not RAW_FLOAT.search(text)


def test_optimize_prints_parameters_readably_and_what_zmp_margin_does(in_tmp, capsys):
    assert main(["plan", "--steps", "2", "--optimize", "--zmp-margin", "0.008", "-o", "o.csv"]) == 0
    err = capsys.readouterr().err
    assert "{'" not in err and not RAW_FLOAT.search(err)
    assert re.search(r"parameters: body_height 0\.\d{4} m", err)
    assert "--zmp-margin 8.0 mm is only the floor it had to reach (it reached" in err
    assert main(["plan", "--steps", "2", "--optimize", "-o", "p.csv"]) == 0  # not given: no note
    assert "floor" not in capsys.readouterr().err


def test_servos_never_print_minus_zero(capsys):
    from robonova.robot import calibration
    from robonova.servo.emulator import BusEmulator

    calib = calibration.load("default")
    with BusEmulator(ids=sorted(calib.ids.values())) as em:
        assert main(["servos", "--port", em.path, "--ids", "0-31"]) == 0
    out = capsys.readouterr().out
    assert "rad" in out and "-0.000" not in out and "+0.000 rad" in out  # the emulated servos rest at neutral


def test_emulate_activity_reports_at_most_once_a_second():
    from robonova.commands.emulate import Activity

    f = io.StringIO()
    a = Activity(f)
    a.update(0, 10.0)
    a.update(0, 20.0)  # idle: nothing to say
    a.update(30, 20.5)  # frames, but within the second
    assert f.getvalue() == ""
    a.update(60, 21.0)
    assert f.getvalue() == "robonova emulate: 60 frames received (60 frames/s)\n"
    a.update(61, 21.5)
    a.update(61, 22.0)  # the last frame is told, a second after the last report
    a.update(61, 30.0)  # idle again
    assert f.getvalue().splitlines()[1:] == ["robonova emulate: 61 frames received (1 frames/s)"]
    a.end()
    assert f.getvalue().count("\n") == 2  # a line per report already: nothing to close


def test_emulate_shows_activity_before_it_stops():
    from robonova.servo.bus import ServoBus

    proc = subprocess.Popen([sys.executable, "-m", "robonova", "emulate", "--serve-for", "4"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        path = proc.stdout.readline().strip()
        assert path.startswith("/dev/")
        with ServoBus.open(path) as bus:
            end = time.monotonic() + 2.0
            while time.monotonic() < end:
                bus.move(0, 1500)
        _, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    reports = [ln for ln in err.splitlines() if re.fullmatch(r"robonova emulate: \d+ frames received \(\d+ frames/s\)", ln)]
    assert reports and err.splitlines()[-1].endswith("frames received")  # live reports, then the total
    assert proc.returncode == 0


def test_live_preview_prints_its_url_once(capsys):
    assert main(["preview", "--pose", "l_knee=0.5", "--serve-for", "0"]) == 0
    out = capsys.readouterr().out
    assert len(re.findall(r"http://\S+", out)) == 1, out


def test_first_compile_says_how_long_it_takes(tmp_path, monkeypatch):
    import casadi as ca

    from robonova.planners import codegen

    monkeypatch.setenv(codegen.CACHE_ENV, str(tmp_path))
    monkeypatch.delenv(codegen.COMPILE_ENV, raising=False)
    x = ca.SX.sym("x", 2)
    said: list[str] = []
    codegen.compiled([ca.Function("readable_fn", [x], [x[0] * x[1]])], notify=said.append)
    assert said[0].startswith("compiling") and f"first use only, about {codegen.EXPECTED_COMPILE_S:.0f} s" in said[0]
