"""No bad input that crashes, loses data or passes silently: the pair write, temporary files,
sweeps that stream and resume, size bounds, non-finite numbers, and messages that name the
parameter or the file actually at fault."""

import csv
import io
import json
import os

import numpy as np
import pytest

from robonova import files
from robonova import table as gait_table
from robonova.cli import main
from robonova.errors import InvalidInput, ParameterError, TableError
from robonova.planners import params, plan
from robonova.sweeps import sweep as sw
from robonova.sweeps.results import ResultsFile
from robonova.verdict.check import Thresholds


@pytest.fixture(scope="module")
def walk():
    return plan.plan(params.load_preset("default").replace(steps=0))


def cli(capsys, argv):
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.name.endswith((".tmp", ".old")))


# --- the pair write ------------------------------------------------------------------------

class Boom(RuntimeError):
    pass


def fail_between(monkeypatch):
    def hook():
        raise Boom("between the two renames")

    monkeypatch.setattr(files, "_fail_between_hook", hook)


def test_a_failure_between_the_two_files_keeps_the_old_pair(tmp_path, monkeypatch, walk):
    path = tmp_path / "walk.csv"
    gait_table.write(walk, path)
    old = path.read_bytes(), gait_table.sidecar(path).read_bytes()
    fail_between(monkeypatch)
    other = walk.with_meta(preset="other")
    other = other.__class__(**{**other.__dict__, "joints": other.joints + 1e-3, "targets": None})
    with pytest.raises(Boom):
        gait_table.write(other, path)
    assert (path.read_bytes(), gait_table.sidecar(path).read_bytes()) == old  # the old pair, whole
    assert leftovers(tmp_path) == []
    t = gait_table.read(path)  # and it still reads as a matching pair
    np.testing.assert_array_equal(t.joints, gait_table.read(path).joints)


def test_a_failure_between_the_two_files_of_a_new_pair_leaves_nothing(tmp_path, monkeypatch, walk):
    fail_between(monkeypatch)
    with pytest.raises(Boom):
        gait_table.write(walk, tmp_path / "walk.csv")
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_kill_between_the_two_files_is_caught_by_the_hash(tmp_path, walk):
    # what a SIGKILL between the renames leaves: the new CSV beside the old sidecar
    path = tmp_path / "walk.csv"
    gait_table.write(walk, path)
    other = walk.__class__(**{**walk.__dict__, "joints": walk.joints + 1e-3, "targets": None})
    files.write_text(path, other.to_csv())
    with pytest.raises(TableError, match="does not match its sidecar walk.json"):
        gait_table.read(path)


def test_plan_failing_after_its_checks_writes_nothing(tmp_path, capsys, monkeypatch):
    from robonova.planners import plan as planner

    def broken(*a, **k):
        raise ParameterError("step_length", 1.0, "smaller")

    monkeypatch.setattr(planner, "plan", broken)
    code, _, err = cli(capsys, ["plan", "-o", tmp_path / "w.csv"])
    assert code == 2 and "step_length" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("exc", [RuntimeError("disk"), KeyboardInterrupt()])
def test_no_temporary_file_survives_a_failed_write(tmp_path, exc):
    target = tmp_path / "out.txt"
    target.write_text("old", encoding="utf-8")
    with pytest.raises(type(exc)):
        with files.atomic_open(target) as f:
            f.write("half of the new")
            raise exc
    assert target.read_text(encoding="utf-8") == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_output_paths_are_checked_first_and_named_as_given(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = cli(capsys, ["plan", "-o", "nodir/w.csv"])
    assert code == 2 and err.strip() == "robonova plan: error: -o nodir/w.csv: no folder nodir"
    code, _, err = cli(capsys, ["plan", "-o", "w.csv"])
    assert code == 0
    for argv, needle in ((["send", "w.csv", "--dry-run", "--record", "w.csv"], "--record w.csv is an input"),
                         (["preview", "w.csv", "--html", "w.json"], "--html w.json is an input"),
                         (["plot", "w.csv", "-o", "w.csv"], "figure format comes from the extension")):
        code, out, err = cli(capsys, argv)
        assert code == 2 and needle in err and out == "", err
    assert leftovers(tmp_path) == []


# --- messages that name the parameter at fault -----------------------------------------------

@pytest.mark.parametrize("flag,value,needle", [
    ("--body-overshoot", "-1", "parameter body_overshoot = -1.0 must be in [-0.05, 0.05] m"),
    ("--hip-half-width", "10", "parameter hip_half_width = 10.0"),
    ("--hip-half-width", "0.1", "lower hip_half_width or body_overshoot"),
    ("--foot-height", "0.2", "parameter foot_height = 0.2 must be in [0, 0.1] m"),
    ("--foot-height", "0.1", "parameter foot_height = 0.1 must be < 0.0803 m"),
    ("--step-time", "1e308", "parameter step_time = 1e+308"),
    ("--sample-period", "1e-9", "parameter sample_period = 1e-09"),
    ("--steps", "100000000000000000000", "parameter steps = 100000000000000000000"),
])
def test_plan_blames_the_parameter_at_fault(tmp_path, capsys, flag, value, needle):
    code, _, err = cli(capsys, ["plan", flag, value, "-o", tmp_path / "w.csv"])
    assert code == 2 and needle in err and err.count("\n") == 1, err
    assert "ground force" not in err
    assert list(tmp_path.iterdir()) == []


# --- non-finite numbers and sizes ------------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["check", "{w}", "--min-zmp-margin", "nan"], ["check", "{w}", "--min-limit-margin", "inf"],
    ["check", "{w}", "--min-singular=-inf"], ["check", "{w}", "--max-torque-ratio", "nan"],
    ["plan", "--optimize", "--zmp-margin", "nan"], ["plan", "--optimize", "--limit-margin", "inf"],
    ["send", "{w}", "--dry-run", "--rate", "inf"], ["send", "{w}", "--dry-run", "--max-late", "nan"],
    ["send", "{w}", "--dry-run", "--timeout", "nan"], ["send", "{w}", "--dry-run", "--resample-tolerance", "nan"],
    ["simulate", "{w}", "--runs", "inf"], ["simulate", "{w}", "--min-walked", "nan"],
    ["sweep", "--param", "step_length=0.01:nan:2"], ["sweep", "--param", "step_length=0.01:0.02:inf"],
    ["pose", "--port", "loop://", "--set", "l_knee=nan"], ["preview", "--pose", "l_knee=inf", "--html", "x.html"],
])
def test_non_finite_numbers_are_refused(tmp_path, capsys, walk, argv):
    gait_table.write(walk, tmp_path / "w.csv")
    code, out, err = cli(capsys, [a.format(w=tmp_path / "w.csv") for a in argv])
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert any(n in err for n in ("finite", "not a number", "not a whole number", "count a whole number")), err


def test_json_output_has_no_bare_nan():
    text = files.to_json({"a": float("nan"), "b": [float("inf"), np.float64(-np.inf), np.float64(1.5)],
                          "c": np.array([1.0, np.nan]), "d": np.int64(3), "e": np.bool_(True)})
    assert json.loads(text) == {"a": None, "b": [None, None, 1.5], "c": [1.0, None], "d": 3, "e": True}
    assert "NaN" not in text and "Infinity" not in text


def test_check_json_is_strict_json(tmp_path, capsys, walk):
    gait_table.write(walk, tmp_path / "w.csv")
    code, out, _ = cli(capsys, ["check", tmp_path / "w.csv", "--json"])
    assert code == 0

    def refuse(name):
        raise AssertionError(name)

    assert json.loads(out, parse_constant=refuse)["ok"] is True


def test_samples_per_table_are_bounded_before_planning():
    p = params.load_preset("default").replace(steps=100, step_time=10.0, double_support_time=5.0)
    with pytest.raises(ParameterError, match="sample_period .* more than a table holds"):
        p.replace(sample_period=0.001)


def test_a_table_of_too_many_samples_is_refused_while_reading(tmp_path, monkeypatch, walk):
    gait_table.write(walk, tmp_path / "w.csv")
    monkeypatch.setattr(gait_table, "MAX_SAMPLES", 10)
    with pytest.raises(TableError, match="more than 10 samples"):
        gait_table.read(tmp_path / "w.csv")


def test_grid_points_are_bounded_with_an_estimate_and_a_flag(tmp_path, capsys):
    big = ["sweep", "--steps", "0", "--param", "step_length=0.01:0.03:200", "--param", "body_height=0.15:0.18:100"]
    code, out, err = cli(capsys, big)
    assert code == 2 and out == ""
    assert "the grid has 20000 points (more than --max-points 10000): about 17 min on 1 process" in err
    small = ["sweep", "--steps", "0", "--param", "step_length=0.01:0.03:3"]
    code, _, err = cli(capsys, small + ["--max-points", "2", "--optimize"])  # refused before any solve
    assert code == 2 and "3 points (more than --max-points 2): about 15 s on 1 process" in err
    code, out, err = cli(capsys, small + ["--max-points", "3"])  # the flag raises the bound
    assert code == 0 and "sweep: 3 points; about" in err and len(out.splitlines()) == 4
    code, _, err = cli(capsys, ["sweep", "--steps", "0", "--param", "step_length=0.01:0.03:1000000"])
    assert code == 2 and "count must be 1..100000" in err


def test_jobs_are_at_most_the_cpu_count_unless_asked(capsys):
    from robonova.commands.args import cpu_count

    n = cpu_count() + 1
    code, _, err = cli(capsys, ["sweep", "--steps", "0", "--param", "steps=0:0:1", "--jobs", n])
    assert code == 2 and f"--jobs {n}: this machine has {cpu_count()} CPUs" in err and "--jobs-above-cpus" in err
    code, _, err = cli(capsys, ["sweep", "--steps", "0", "--param", "steps=0:0:1", "--jobs", 5000])
    assert code == 2 and "must be <= 4096" in err


# --- sweeps stream, resume, and survive a failing point ------------------------------------------

def spec(n=3):
    base = params.load_preset("default").replace(steps=0).as_dict()
    return sw.SweepSpec(base, (sw.parse_axis(f"step_length=0.01:0.03:{n}"),), Thresholds())


def test_a_sweep_streams_its_rows_and_ends_in_grid_order(tmp_path):
    s = spec()
    f = ResultsFile(tmp_path / "sweep.csv", s).open()
    seen = []

    def on_result(r):
        f.add(r)
        rows = list(csv.reader(io.StringIO((tmp_path / "sweep.csv").read_text(encoding="utf-8"))))
        seen.append([row[0] for row in rows[1:]])  # on disk as each point finishes

    sw.run(s, None, (), on_result)
    f.close()
    assert seen == [["0"], ["0", "1"], ["0", "1", "2"]]
    meta = json.loads((tmp_path / "sweep.json").read_text(encoding="utf-8"))
    assert meta["complete"] is True and meta["written"] == 3
    rows = list(csv.reader(io.StringIO((tmp_path / "sweep.csv").read_text(encoding="utf-8"))))
    assert [r[0] for r in rows[1:]] == ["0", "1", "2"] and rows[0] == sw.header(s)


def test_an_interrupted_sweep_resumes_to_the_same_file(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    argv = ["sweep", "--steps", "0", "--param", "step_length=0.01:0.03:3", "-o", out]
    assert cli(capsys, argv)[0] == 0
    whole = out.read_text(encoding="utf-8")
    lines = whole.splitlines(keepends=True)
    out.write_text(lines[0] + lines[2] + lines[3][:10], encoding="utf-8")  # point 0 lost, point 2 cut short
    side = json.loads((tmp_path / "sweep.json").read_text(encoding="utf-8"))
    (tmp_path / "sweep.json").write_text(json.dumps({**side, "complete": False}), encoding="utf-8")
    code, _, err = cli(capsys, argv)
    assert code == 0 and "3 points, 1 already in" in err and "(and 1 resumed from" in err
    assert out.read_text(encoding="utf-8") == whole
    assert leftovers(tmp_path) == []


def test_a_point_that_raises_becomes_an_error_row(monkeypatch):
    s = spec()
    real = sw.evaluate_point

    def flaky(spec_, i):
        if i == 1:
            raise ZeroDivisionError("a bug in one point")
        return real(spec_, i)

    monkeypatch.setattr(sw, "evaluate_point", flaky)
    rows = sorted(sw.run(s), key=lambda r: r.point)
    assert [r.status.value for r in rows] == ["pass", "failed", "pass"]
    assert rows[1].reason == "ZeroDivisionError: a bug in one point"
    assert sw.csv_row(s, rows[1])[-1] == "ZeroDivisionError: a bug in one point"


def test_an_invalid_point_is_a_row_not_a_crash(capsys):
    code, out, err = cli(capsys, ["sweep", "--steps", "0", "--param", "hip_half_width=0.028:0.5:2"])
    rows = list(csv.reader(io.StringIO(out)))
    assert code == 0 and [r[2] for r in rows[1:]] == ["pass", "invalid"]
    assert "hip_half_width" in rows[2][-1]


def test_check_writable_names_the_path_given():
    with pytest.raises(InvalidInput, match=r"^-o nodir/x.csv: no folder nodir$"):
        files.check_writable("nodir/x.csv", "-o")
    assert os.path.basename(str(files.check_writable("x.csv"))) == "x.csv"


@pytest.mark.parametrize("argv,victim", [
    (["plan", "--config", "{d}/g.csv", "-o", "{d}/g.csv"], "g.csv"),
    (["plan", "--urdf", "{d}/r.json", "-o", "{d}/r.csv"], "r.json"),  # the sidecar of -o is the URDF
    (["sweep", "--param", "steps=0:0:1", "--config", "{d}/s.json", "-o", "{d}/s.csv"], "s.json"),
    (["urdf", "--masses", "{d}/m.toml", "-o", "{d}/m.toml"], "m.toml"),
    (["urdf", "--robot-data", "{d}/m.toml", "-o", "{d}/m.toml"], "m.toml"),
    (["urdf", "--calibration", "{d}/m.toml", "-o", "{d}/m.toml"], "m.toml"),
    (["send", "{d}/w.csv", "--dry-run", "--record", "{d}/w.json"], "w.json"),
    (["send", "{d}/w.csv", "--dry-run", "--calibration", "{d}/m.toml", "--record", "{d}/m.toml"], "m.toml"),
    (["simulate", "{d}/w.csv", "--calibration", "{d}/m.toml", "--html", "{d}/m.toml"], "m.toml"),
    (["simulate", "{d}/w.csv", "--html", "{d}/w.csv"], "w.csv"),
    (["preview", "{d}/w.csv", "--html", "{d}/w.json"], "w.json"),
    (["plot", "{d}/w.csv", "--urdf", "{d}/w.png", "-o", "{d}/w.png"], "w.png"),
])
def test_no_command_overwrites_its_input(tmp_path, capsys, walk, argv, victim):
    gait_table.write(walk, tmp_path / "w.csv")
    for name in ("m.toml", "g.csv", "r.json", "s.json", "w.png", "gait.toml"):
        (tmp_path / name).write_text("step_length = 0.02\n", encoding="utf-8")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    code, _, err = cli(capsys, [a.format(d=tmp_path) for a in argv])
    assert code == 2 and "is an input of this command" in err and victim in err, err
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_a_table_lasting_more_than_an_hour_is_refused_before_send_or_simulate(tmp_path, capsys, walk, monkeypatch):
    # uniform, finite and a matching pair, but 41 samples 100 s apart: hours of frames or of simulation
    slow = walk.__class__(**{**walk.__dict__, "t": walk.t * 2000.0})
    with pytest.raises(InvalidInput, match="table.t lasts 4000 s, more than a table holds"):
        gait_table.write(slow, tmp_path / "slow.csv")  # write writes only tables read reads
    monkeypatch.setattr(gait_table, "_check_table", lambda table: None)  # past that check, for the readers
    gait_table.write(slow, tmp_path / "slow.csv")
    monkeypatch.undo()
    for argv in (["send", "{p}", "--dry-run", "--unbalanced-ok"], ["simulate", "{p}"], ["check", "{p}"]):
        code, out, err = cli(capsys, [a.format(p=tmp_path / "slow.csv") for a in argv])
        assert code == 2 and "the walk lasts 4000 s, more than 3600 s" in err, err


KILLED_WRITE = """
import os, signal, sys
import numpy as np
from robonova import files, table
from robonova.planners import params, plan

path = sys.argv[1]
walk = plan.plan(params.load_preset("default").replace(steps=0))
table.write(walk, path)
files._fail_between_hook = lambda: os.kill(os.getpid(), signal.SIGKILL)
table.write(walk.__class__(**{**walk.__dict__, "joints": walk.joints + 1e-3, "targets": None}), path)
"""


def test_a_run_killed_between_the_two_files_leaves_no_temporary_file_and_a_refused_pair(tmp_path):
    import signal
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-c", KILLED_WRITE, str(tmp_path / "walk.csv")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == -signal.SIGKILL, run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.csv", "walk.json"]
    with pytest.raises(TableError, match="does not match its sidecar walk.json"):
        gait_table.read(tmp_path / "walk.csv")


def test_a_resumed_sweep_computes_its_failed_points_again(tmp_path, capsys, monkeypatch):
    # a point whose computation failed (a worker died, a bug) is not a result: resumed, it runs again
    out = tmp_path / "sweep.csv"
    argv = ["sweep", "--steps", "0", "--param", "step_length=0.01:0.03:3", "-o", out]
    assert cli(capsys, argv)[0] == 0
    whole = out.read_text(encoding="utf-8")
    real = sw.evaluate_point

    def flaky(spec_, i):
        if i == 1:
            raise ZeroDivisionError("a bug in one point")
        return real(spec_, i)

    out.unlink()
    monkeypatch.setattr(sw, "evaluate_point", flaky)
    assert cli(capsys, argv)[0] == 0
    assert ",failed,,,,,,,,,,,ZeroDivisionError: a bug in one point" in out.read_text(encoding="utf-8")
    monkeypatch.setattr(sw, "evaluate_point", real)
    code, _, err = cli(capsys, argv)
    assert code == 0 and "3 points, 2 already in" in err
    assert out.read_text(encoding="utf-8") == whole
