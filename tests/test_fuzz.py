"""Property-based fuzzing of every command's file inputs and numeric flags (hypothesis).

In process, through ``robonova.cli.main(argv)``; the servers (``emulate``, a live ``preview``)
are left out, and the bus commands talk to ``loop://`` (no servo answers). Whatever the input,
the command returns 0, 1 or 2 (never a traceback: an exception other than those ``main``
turns into an exit status fails the test), exits 2 with one line on stderr that names the
culprit when the input is unusable, changes no file that was an input, and leaves no
temporary file behind. Examples are derandomized (the same every run) and bounded so that the
whole file takes well under a minute of CI time.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robonova import table as gait_table
from robonova.cli import main
from robonova.datafile import data_path
from robonova.figures import record as record_figure
from robonova.figures import sweep as sweep_figure
from robonova.planners import params, plan
from robonova.robot import URDF_PATH, calibration
from robonova.servo.record import write_record

FUZZ = settings(derandomize=True, deadline=None, database=None, print_blob=False,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                       HealthCheck.data_too_large])


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    """The valid files every mutation starts from: a short walk, its sidecar, a sweep's results
    and its sidecar, a send record, a gait config, a calibration, a mass table, robot data, the URDF."""
    d = tmp_path_factory.mktemp("originals")
    p = params.load_preset("default").replace(steps=0)
    gait_table.write(plan.plan(p), d / "walk.csv")
    with _quiet():
        assert main(["sweep", "--steps", "0", "--param", "step_length=0.01:0.02:2", "-o", str(d / "sweep.csv")]) == 0
    calib = calibration.load("default")
    rows = [(0.05 * k, calib["l_knee"].id, "l_knee", 1500 + k, 1500 + k if k % 2 else None) for k in range(6)]
    rows += [(0.05 * k, calib["r_knee"].id, "r_knee", 1400 - k, None) for k in range(6)]
    write_record(d / "record.csv", rows, calib)
    (d / "gait.toml").write_text("step_length = 0.02\nsteps = 0\nstep_time = 0.8\n", encoding="utf-8")
    shutil.copy(data_path("calibration", "default.toml"), d / "calib.toml")
    shutil.copy(data_path("masses.toml"), d / "masses.toml")
    shutil.copy(data_path("robot.toml"), d / "robot.toml")
    shutil.copy(URDF_PATH, d / "robot.urdf")
    return Files({f.name: f.read_bytes() for f in d.iterdir()})


class Files(dict):
    """{name: bytes}, shown short in hypothesis's reports."""

    def __repr__(self):
        return f"<{len(self)} original files>"


@pytest.fixture(autouse=True)
def no_rendering(monkeypatch):
    """The figures' data handling runs in full; only matplotlib's rasterising is skipped (seconds
    per figure), by saving a stub file where the figure would go."""
    def save(fig, path):
        from robonova.figures.base import check_output, pyplot

        pyplot().close(fig)
        Path(check_output(path)).write_bytes(b"figure")
        return path

    monkeypatch.setattr(record_figure, "save", save)
    monkeypatch.setattr(sweep_figure, "save", save)


@contextlib.contextmanager
def _quiet():
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        yield


def _snapshot(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in folder.iterdir() if p.is_file()}


def run(folder: Path, argv: list[str], outputs=()) -> tuple[int, str, str]:
    """``main(argv)`` in ``folder``'s terms: (exit status, stdout, stderr); asserts that no file
    but ``outputs`` was changed or created and that no temporary file is left."""
    before = _snapshot(folder)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    after = _snapshot(folder)
    changed = sorted(n for n in set(before) | set(after) if before.get(n) != after.get(n) and n not in outputs)
    assert not changed, f"{argv}: changed {changed}"
    assert not [n for n in after if n.endswith((".tmp", ".old"))], f"{argv}: left {sorted(after)}"
    assert code in (0, 1, 2), (argv, code, err.getvalue())
    if code == 2:
        lines = err.getvalue().strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("robonova"), (argv, err.getvalue())
    return code, out.getvalue(), err.getvalue()


def strict_json(text: str):
    def refuse(name):
        raise AssertionError(f"bare {name} in JSON output")

    return json.loads(text, parse_constant=refuse)


# --- file mutations ---------------------------------------------------------------------------

TOKENS = ["nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e309", "", " ", "x", "0", "-1", "1e-320", "true",
          "[]", "{}", '"', "'", ",", "\n", "\x00", "\xff", "é", "99999999999999999999", "0x10", "1e", "=", "[", "#"]


@st.composite
def mutated(draw, data: bytes) -> bytes:
    """``data`` damaged one of many ways: truncated, bytes replaced, inserted or deleted, a line
    dropped or doubled, a field swapped for a hostile token, or the whole file replaced."""
    kind = draw(st.sampled_from(["truncate", "replace", "insert", "drop_line", "double_line", "token", "whole"]))
    n = len(data)
    if kind == "whole":
        return draw(st.sampled_from([b"", b"\xff\xfe\x00\x01", b"\x00" * 64, "é".encode("latin-1") * 10,
                                     b"a" * 200_000, b"[1, 2]", b"{}", b"\n\n\n"]))
    if kind == "truncate":
        return data[:draw(st.integers(0, n))]
    if kind in ("replace", "insert"):
        i = draw(st.integers(0, n))
        blob = draw(st.binary(min_size=1, max_size=8))
        return data[:i] + blob + data[i + (len(blob) if kind == "replace" else 0):]
    lines = data.split(b"\n")
    k = draw(st.integers(0, len(lines) - 1))
    if kind == "drop_line":
        return b"\n".join(lines[:k] + lines[k + 1:])
    if kind == "double_line":
        return b"\n".join(lines[:k + 1] + lines[k:])
    # token: one field of line k (a CSV cell, a TOML value, a JSON value, an XML attribute)
    line = lines[k].decode("utf-8", "replace")
    seps = [i for i, c in enumerate(line) if c in ',="']
    tok = draw(st.sampled_from(TOKENS))
    if not seps:
        lines[k] = tok.encode("utf-8", "surrogatepass")
    else:
        i = draw(st.sampled_from(seps))
        j = next((s for s in seps if s > i), len(line))
        lines[k] = (line[:i + 1] + tok + line[j:]).encode("utf-8")
    return b"\n".join(lines)


def setup(originals, names, damaged: dict[str, bytes], rehash: bool = False) -> Path:
    """A fresh folder with the original files ``names``, those of ``damaged`` replaced; with
    ``rehash``, a damaged walk.csv's sidecar records its new hash (so the read goes deeper)."""
    d = Path(tempfile.mkdtemp(prefix="robonova-fuzz-"))
    for name in names:
        (d / name).write_bytes(damaged.get(name, originals[name]))
    if rehash and "walk.csv" in damaged and "walk.json" not in damaged:
        meta = json.loads(originals["walk.json"])
        meta["csv_sha256"] = hashlib.sha256(damaged["walk.csv"]).hexdigest()
        (d / "walk.json").write_text(json.dumps(meta), encoding="utf-8")
    return d


def _done(d: Path) -> None:
    shutil.rmtree(d, ignore_errors=True)


# --- the gait table and its sidecar -------------------------------------------------------------

@st.composite
def damaged_walk(draw, originals):
    which = draw(st.sampled_from(["walk.csv", "walk.csv", "walk.json"]))
    return which, draw(mutated(originals[which])), draw(st.booleans())


@settings(FUZZ, max_examples=70)
@given(data=st.data())
def test_check_and_send_read_any_damaged_table(originals, data):
    which, blob, rehash = data.draw(damaged_walk(originals))
    d = setup(originals, ["walk.csv", "walk.json"], {which: blob}, rehash)
    try:
        for argv in (["check", str(d / "walk.csv"), "--json"], ["send", str(d / "walk.csv"), "--dry-run"]):
            code, out, err = run(d, argv)
            if argv[0] == "check":
                report = strict_json(out)
                assert (code == 2) == any("error" in r for r in report["tables"]), err
            if code == 2:
                assert d.name in err or "walk" in err, err  # names the file at fault
    finally:
        _done(d)


@settings(FUZZ, max_examples=20)
@given(data=st.data())
def test_plot_preview_and_simulate_refuse_a_damaged_table(originals, data):
    # the CSV damaged, its sidecar not rehashed: the pair no longer matches, or the file no
    # longer parses (the deeper paths of these slower commands are check's reader, fuzzed above)
    blob = data.draw(mutated(originals["walk.csv"]))
    d = setup(originals, ["walk.csv", "walk.json"], {"walk.csv": blob})
    try:
        if originals["walk.csv"] == blob:
            return
        for argv, outs in ((["plot", str(d / "walk.csv"), "-o", str(d / "walk.png")], ("walk.png",)),
                           (["preview", str(d / "walk.csv"), "--html", str(d / "walk.html")], ("walk.html",)),
                           (["simulate", str(d / "walk.csv")], ())):
            code, _, err = run(d, argv, outs)
            assert code == 2, (argv, err)
    finally:
        _done(d)


# --- sweep results, send records --------------------------------------------------------------

@settings(FUZZ, max_examples=50)
@given(data=st.data())
def test_plot_reads_any_damaged_sweep_or_record(originals, data):
    which = data.draw(st.sampled_from(["sweep.csv", "record.csv"]))
    blob = data.draw(mutated(originals[which]))
    d = setup(originals, [which], {which: blob})
    try:
        code, _, err = run(d, ["plot", str(d / which), "-o", str(d / "out.png")], ("out.png",))
        assert code in (0, 2), err
        if code == 2:
            assert which in err, err
    finally:
        _done(d)


@settings(FUZZ, max_examples=15)
@given(data=st.data())
def test_a_sweep_resumes_from_any_damaged_results_file(originals, data):
    which = data.draw(st.sampled_from(["sweep.csv", "sweep.json"]))
    blob = data.draw(mutated(originals[which]))
    d = setup(originals, ["sweep.csv", "sweep.json"], {which: blob})
    try:
        before = (d / "sweep.csv").read_bytes()
        code, _, err = run(d, ["sweep", "--steps", "0", "--param", "step_length=0.01:0.02:2", "-o", str(d / "sweep.csv")],
                           ("sweep.csv", "sweep.json"))
        if code == 2:  # finished rows beside a damaged sidecar: refused, the rows kept
            assert which == "sweep.json" and "finished row" in err, err
            assert (d / "sweep.csv").read_bytes() == before and (d / "sweep.json").read_bytes() == blob
            return
        assert code == 0, err
        rows = (d / "sweep.csv").read_text(encoding="utf-8").splitlines()
        assert len(rows) == 3 and rows[1].startswith("0,") and rows[2].startswith("1,"), rows
        assert json.loads((d / "sweep.json").read_text(encoding="utf-8"))["complete"] is True
    finally:
        _done(d)


# --- TOML and URDF inputs ----------------------------------------------------------------------

@settings(FUZZ, max_examples=50)
@given(data=st.data())
def test_data_files_of_any_shape(originals, data):
    which = data.draw(st.sampled_from(["gait.toml", "calib.toml", "masses.toml", "robot.toml", "robot.urdf"]))
    blob = data.draw(mutated(originals[which]))
    d = setup(originals, ["walk.csv", "walk.json", which], {which: blob})
    f = str(d / which)
    argvs = {
        "gait.toml": [(["plan", "--config", f, "-o", str(d / "new.csv")], ("new.csv", "new.json"))],
        "calib.toml": [(["send", str(d / "walk.csv"), "--dry-run", "--calibration", f], ()),
                       (["urdf", "--calibration", f, "-o", str(d / "new.urdf")], ("new.urdf",)),
                       (["pose", "--port", "loop://", "--timeout", "0.01", "--calibration", f, "--set", "l_knee=0.5"], ())],
        "masses.toml": [(["urdf", "--masses", f, "-o", str(d / "new.urdf")], ("new.urdf",))],
        "robot.toml": [(["urdf", "--robot-data", f, "-o", str(d / "new.urdf")], ("new.urdf",))],
        "robot.urdf": [(["info", "--urdf", f], ()), (["check", str(d / "walk.csv"), "--urdf", f], ())],
    }[which]
    try:
        for argv, outs in argvs:
            code, _, err = run(d, argv, outs)
            if code == 2:
                assert any(n in err for n in (which, "walk.json", "parameter", "--")), err
    finally:
        _done(d)


# --- numeric flags -----------------------------------------------------------------------------

#: never a usable number: non-finite, absurd, or not a number at all
HOSTILE = st.sampled_from(["nan", "NaN", "-nan", "inf", "-inf", "+Infinity", "1e309", "-1e309", "1e308", "-1e308",
                           "99999999999999999999999", "-99999999999999999999", "abc", "", " ", "1e", "0x10", "--1",
                           "½", "None"])
NUMBERS = st.one_of(HOSTILE, st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.integers(-10**6, 10**6).map(str), st.floats(-2.0, 2.0).map(lambda v: f"{v:.4g}"))

#: (command's argv before the flag, the flag, outputs, values drawn); the slow commands only
#: get hostile values (a usable one would run them in full)
FLAGS = [(["check", "{walk}", "--json"], f, (), NUMBERS)
         for f in ("--min-limit-margin", "--min-singular", "--min-zmp-margin", "--max-torque-ratio")]
FLAGS += [(["send", "{walk}", "--dry-run"], f, (), NUMBERS)
          for f in ("--rate", "--resample-tolerance", "--max-late", "--timeout", "--speed-byte")]
FLAGS += [(["send", "{walk}", "--dry-run", "--record", "{dir}/rec.csv"], "--read-per-frame", (), NUMBERS)]
FLAGS += [(["plan", "--steps", "0", "-o", "{dir}/new.csv"], f, ("new.csv", "new.json"), NUMBERS)
          for f in ("--step-length", "--step-time", "--double-support-time", "--body-height", "--hip-rise",
                    "--foot-height", "--foot-separation", "--body-overshoot", "--hip-half-width", "--sample-period",
                    "--weight-shift-time")]
FLAGS += [(["plan", "-o", "{dir}/new.csv"], "--steps", ("new.csv", "new.json"), HOSTILE)]
FLAGS += [(["plan", "--optimize", "-o", "{dir}/new.csv"], f, ("new.csv", "new.json"), HOSTILE)
          for f in ("--zmp-margin", "--limit-margin", "--torque-ratio")]
FLAGS += [(["sweep", "--steps", "0", "--param", "step_length=0.01:0.02:2"], f, (), HOSTILE)
          for f in ("--jobs", "--max-points", "--seed", "--simulate-runs", "--min-zmp-margin")]
FLAGS += [(["simulate", "{walk}"], f, (), HOSTILE) for f in ("--runs", "--seed", "--min-walked", "--timestep")]
FLAGS += [(["preview", "{walk}", "--html", "{dir}/w.html"], "--speed", ("w.html",), HOSTILE)]
FLAGS += [(["servos", "--port", "loop://"], "--timeout", (), HOSTILE)]
FLAGS += [(["pose", "--port", "loop://", "--timeout", "0.01"], "--set", (), HOSTILE.map(lambda v: f"l_knee={v}"))]
FLAGS += [(["sweep", "--steps", "0"], "--param", (), HOSTILE.map(lambda v: f"step_length=0.01:0.02:{v}"))]
FLAGS += [(["servos", "--port", "loop://"], "--ids", (), HOSTILE.map(lambda v: f"0-{v}"))]


@settings(FUZZ, max_examples=100)
@given(data=st.data())
def test_numeric_flags(originals, data):
    base, flag, outs, values = data.draw(st.sampled_from(FLAGS))
    value = data.draw(values)
    d = setup(originals, ["walk.csv", "walk.json"], {})
    try:
        argv = [a.format(walk=d / "walk.csv", dir=d) for a in base] + [f"{flag}={value}"]
        code, out, err = run(d, argv, (*outs, "rec.csv"))
        text = value.partition("=")[2] if flag == "--set" else value
        try:
            finite = math.isfinite(float(text.rpartition(":")[2] if flag == "--param" else text))
        except ValueError:
            finite = False
        if not finite or values is HOSTILE or flag in ("--set", "--param", "--ids"):
            assert code == 2, (argv, code, err)
            named = (flag, flag.lstrip("-").replace("-", "_"), "parameter", "l_knee" if flag == "--set" else flag)
            assert any(n in err for n in named) and len(err) < 400, err
        if "--json" in argv and code != 2:
            strict_json(out)
    finally:
        _done(d)
