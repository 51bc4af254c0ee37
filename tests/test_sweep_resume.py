"""A sweep's rows as typed results, and a resume that never discards finished rows
(docs/schemas.md, "Sweeps")."""

from __future__ import annotations

import json

import pytest

from robonova.cli import main
from robonova.planners import params
from robonova.sweeps import sweep as sw
from robonova.sweeps.results import ResultsFile
from robonova.sweeps.row import Status, SweepResult
from robonova.verdict.check import Thresholds

ARGV = ["sweep", "--steps", "0", "--param", "body_height=0.17:0.197:3"]  # point 0 fails, 1 passes, 2 is invalid


def cli(capsys, argv):
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def spec(n=3, **kw):
    base = params.load_preset("default").replace(steps=0).as_dict()
    return sw.SweepSpec(base, (sw.parse_axis(f"step_length=0.01:0.03:{n}"),), Thresholds(), **kw)


@pytest.fixture
def finished(tmp_path, capsys):
    """A finished sweep's CSV and sidecar, and the CSV's text."""
    out = tmp_path / "sweep.csv"
    assert cli(capsys, [*ARGV, "-o", out])[0] == 0
    return out, out.read_text(encoding="utf-8")


# --- typed rows ---------------------------------------------------------------------------------

def test_rows_carry_their_status_and_read_back_as_the_same_result(finished):
    out, text = finished
    s = sw.SweepSpec(params.load_preset("default").replace(steps=0).as_dict(), (sw.parse_axis("body_height=0.17:0.197:3"),))
    lines = text.splitlines()
    assert [line.split(",")[2] for line in lines[1:]] == ["fail", "pass", "invalid"]
    assert lines[3].endswith(',"parameter body_height = 0.197 must be < 0.1963 m: with hip_rise 0.0000 m the torso would '
                             'rise to 0.1970 m, above the 0.1963 m the straight support leg reaches"')
    computed = sorted(sw.run(s), key=lambda r: r.point)
    for r, line in zip(computed, lines[1:]):
        row = next(iter(__import__("csv").reader([line])))
        back = SweepResult.from_csv(row, ["body_height"], s.point(r.point))
        assert back.csv_row(["body_height"]) == row == sw.csv_row(s, r)
        assert back.status is r.status and back.reason == r.reason
    assert computed[2].as_dict() == {"point": 2, "params": {"body_height": 0.197}, "status": "invalid",
                                     "reason": computed[2].reason}
    assert set(computed[0].as_dict()) == {"point", "params", "status", "reason", "margins", "bus_fits", "failures"}


def test_status_says_what_a_resume_keeps():
    assert [s.value for s in Status] == ["pass", "fail", "invalid", "unreachable", "not optimised", "not planned", "failed"]
    assert [s for s in Status if not s.final] == [Status.FAILED]
    assert [s for s in Status if s.planned] == [Status.PASS, Status.FAIL]


def test_a_reason_is_written_on_one_line(tmp_path):
    s = spec()
    f = ResultsFile(tmp_path / "sweep.csv", s).open()
    f.add(sw.error_row(s, 0, "ValueError: two\nlines"))
    f.close()
    lines = (tmp_path / "sweep.csv").read_text(encoding="utf-8").splitlines()
    assert len(lines) == 2 and lines[1].endswith(",failed,,,,,,,,,,,ValueError: two lines")


def test_rows_of_a_version_2_file_are_resumed_with_their_status(tmp_path, capsys):
    # version 2 wrote status "error" and the status as a prefix of reason; the columns, hence the
    # fingerprint, are unchanged: a sweep interrupted before the upgrade resumes, keeping its rows
    out = tmp_path / "sweep.csv"
    assert cli(capsys, [*ARGV, "-o", out])[0] == 0
    whole = out.read_text(encoding="utf-8")
    lines = whole.splitlines(keepends=True)
    v2 = lines[0] + lines[1] + lines[3].replace(',invalid,', ',error,').replace(',"parameter', ',"invalid: parameter')
    out.write_text(v2, encoding="utf-8")
    side = tmp_path / "sweep.json"
    side.write_text(json.dumps({**json.loads(side.read_text()), "version": 2, "complete": False}), encoding="utf-8")
    code, _, err = cli(capsys, [*ARGV, "-o", out])
    assert code == 0 and "3 points, 2 already in" in err
    assert out.read_text(encoding="utf-8") == whole


# --- a resume never discards finished rows ---------------------------------------------------------

def test_a_last_row_cut_inside_its_quoted_reason_is_computed_again(finished, capsys):
    out, whole = finished
    cut = whole[:whole.index("must be <")]  # inside the quoted reason of point 2, the last row
    assert cut.count('"') % 2 == 1
    out.write_text(cut, encoding="utf-8")
    side = out.with_suffix(".json")
    side.write_text(json.dumps({**json.loads(side.read_text()), "complete": False}), encoding="utf-8")
    code, _, err = cli(capsys, [*ARGV, "-o", out])
    assert code == 0 and "3 points, 2 already in" in err  # point 2 is not finished: computed again
    assert out.read_text(encoding="utf-8") == whole


def test_a_last_row_without_its_newline_is_not_finished(finished, capsys):
    out, whole = finished
    out.write_text(whole[:-1], encoding="utf-8")  # every cell there, the row's end not
    code, _, err = cli(capsys, [*ARGV, "-o", out])
    assert code == 0 and "3 points, 2 already in" in err
    assert out.read_text(encoding="utf-8") == whole


@pytest.mark.parametrize("damage", ["missing", "cut in half", "a JSON list", "nested 100 000 deep", "another schema"])
def test_a_damaged_sidecar_is_refused_and_the_rows_kept(finished, capsys, damage):
    out, whole = finished
    side = out.with_suffix(".json")
    good = side.read_text(encoding="utf-8")
    bad = {"missing": None, "cut in half": good[:len(good) // 2], "a JSON list": json.dumps([json.loads(good)]),
           "nested 100 000 deep": "[" * 100_000 + "]" * 100_000,
           "another schema": json.dumps({**json.loads(good), "schema": "robonova-gait"})}[damage]
    if bad is None:
        side.unlink()
    else:
        side.write_text(bad, encoding="utf-8")
    code, _, err = cli(capsys, [*ARGV, "-o", out])
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert f"holds 3 finished rows but its sidecar {side}" in err and "move sweep.csv away" in err
    assert out.read_text(encoding="utf-8") == whole  # untouched
    assert (not side.exists()) if bad is None else side.read_text(encoding="utf-8") == bad


def test_a_missing_sidecar_beside_a_csv_without_rows_starts_over(tmp_path, capsys):
    out = tmp_path / "sweep.csv"
    out.write_text(",".join(sw.header(spec())) + "\n", encoding="utf-8")  # another sweep's header: no rows of ours
    code, _, err = cli(capsys, [*ARGV, "-o", out])
    assert code == 0 and "already in" not in err
    assert len(out.read_text(encoding="utf-8").splitlines()) == 4


def test_the_resume_fingerprint_includes_the_seed(tmp_path):
    # a resume with another --seed would reuse rows whose robustness runs were drawn with the old one
    assert spec(seed=1).fingerprint() != spec(seed=0).fingerprint()
    f = ResultsFile(tmp_path / "sweep.csv", spec(seed=0)).open()
    f.add(sw.evaluate_point(spec(seed=0), 0))
    f.close()  # 1 of 3 points: incomplete
    again = ResultsFile(tmp_path / "sweep.csv", spec(seed=0)).open()
    again.close()
    assert again.resumed == 1
    other = ResultsFile(tmp_path / "sweep.csv", spec(seed=7)).open()
    other.close()
    assert other.resumed == 0 and other.done() == set()


# --- refused before computing -------------------------------------------------------------------

def test_a_grid_of_only_invalid_points_is_refused_before_computing(tmp_path, capsys, monkeypatch):
    def never(*a):
        raise AssertionError("a point was computed")

    monkeypatch.setattr(sw, "evaluate_point", never)
    out = tmp_path / "sweep.csv"
    code, _, err = cli(capsys, ["sweep", "--param", "step_time=1e308:1e308:1", "-o", out])
    assert code == 2 and err.strip() == ("robonova sweep: error: no point of the grid has valid parameters (1 point); "
                                         "point 0: parameter step_time = 1e+308 must be in [0.1, 10] s")
    assert not out.exists()


def test_a_missing_sidecar_beside_another_sweeps_rows_is_refused_too(tmp_path, capsys):
    # other axes, hence another header: still rows someone computed, not ours to discard
    out = tmp_path / "sweep.csv"
    assert cli(capsys, ["sweep", "--steps", "0", "--param", "step_length=0.01:0.02:2", "-o", out])[0] == 0
    whole = out.read_text(encoding="utf-8")
    out.with_suffix(".json").unlink()
    code, _, err = cli(capsys, [*ARGV, "-o", out])
    assert code == 2 and "holds 2 finished rows but its sidecar" in err
    assert out.read_text(encoding="utf-8") == whole


@pytest.mark.parametrize("damage", ["zeros after a power loss", "a bad byte in a row"])
def test_a_damaged_csv_beside_its_sidecar_keeps_its_whole_rows(finished, capsys, damage):
    # the sidecar says which sweep made the rows: a CSV with NUL bytes where its last appended
    # block should be (a power cut before the rows reached the disk) or one byte that is not UTF-8
    # keeps every whole row, and only the damaged one is computed again (it was rewritten with only
    # its header: every finished row discarded)
    out, whole = finished
    lines = whole.encode("utf-8").splitlines(keepends=True)
    side = out.with_suffix(".json")
    side.write_text(json.dumps({**json.loads(side.read_text()), "complete": False}), encoding="utf-8")
    if damage == "zeros after a power loss":
        out.write_bytes(b"".join(lines[:3]) + b"\0" * 4096)
    else:
        out.write_bytes(b"".join(lines[:2]) + lines[2].replace(b"pass", b"p\xffss") + lines[3])
    code, _, err = cli(capsys, [*ARGV, "-o", out])
    assert code == 0 and "3 points, 2 already in" in err  # point 2, or 1, computed again
    assert out.read_text(encoding="utf-8") == whole


@pytest.mark.parametrize("damage", ["another header", "no header"])
def test_a_csv_beside_its_sidecar_with_a_damaged_header_keeps_its_rows(finished, capsys, damage):
    # the sidecar is this sweep's and each row is its point's: the rows are kept, the header
    # written again (the CSV was rewritten with only its header)
    out, whole = finished
    head, rest = whole.split("\n", 1)
    out.write_text((head.replace("body_height", "foot_height") + "\n" if damage == "another header" else "") + rest,
                   encoding="utf-8")
    code, _, err = cli(capsys, [*ARGV, "-o", out])
    assert code == 0 and "3 points, 3 already in" in err
    assert out.read_text(encoding="utf-8") == whole


def test_a_csv_beside_its_sidecar_that_cannot_be_read_is_refused(finished, capsys, monkeypatch):
    from robonova import files

    out, whole = finished
    monkeypatch.setattr(files, "MAX_READ", 100)  # the CSV over read_bytes' bound
    monkeypatch.setattr(files.read_bytes, "__defaults__", (100, None))
    code, _, err = cli(capsys, [*ARGV, "-o", out])
    assert code == 2 and len(err.strip().splitlines()) == 1 and "it cannot be read (" in err
    assert "larger than" in err and out.read_text(encoding="utf-8") == whole


def test_the_sidecar_of_a_long_sweep_is_read_back(tmp_path):
    # one axis of 60 000 values (--max-points raised): its sidecar lists them, 1.5 MB; the resume
    # read it under a 1 MiB bound and refused the sweep's own rows as beside a "damaged" sidecar
    s = spec(60_000)
    f = ResultsFile(tmp_path / "sweep.csv", s).open()
    f.add(sw.error_row(s, 7, "not computed"))
    f.add(SweepResult(8, s.point(8), Status.INVALID, "out of range"))
    f.close()
    assert (tmp_path / "sweep.json").stat().st_size > 2**20
    again = ResultsFile(tmp_path / "sweep.csv", s).open()
    again.close()
    assert again.resumed == 2 and again.done() == {8}


def test_a_recomputed_failed_point_is_one_row_of_an_interrupted_resume(tmp_path):
    # the resume rewrote its failed row, then appended the recomputed one: a sweep interrupted
    # after that (Ctrl-C, a kill) left two rows of one point, "failed" and its result
    s = spec()
    f = ResultsFile(tmp_path / "sweep.csv", s).open()
    f.add(sw.error_row(s, 0, "KilledWorker"))
    for i in (1, 2):
        f.add(SweepResult(i, s.point(i), Status.INVALID, "out of range"))
    f.close()
    again = ResultsFile(tmp_path / "sweep.csv", s).open()
    assert again.done() == {1, 2}
    again.add(SweepResult(0, s.point(0), Status.INVALID, "computed again"))
    again._f.close()  # killed here: close() never runs
    lines = (tmp_path / "sweep.csv").read_text(encoding="utf-8").splitlines()
    assert [line.split(",")[0] for line in lines[1:]] == ["1", "2", "0"] and lines[-1].endswith(",computed again")
    last = ResultsFile(tmp_path / "sweep.csv", s).open()
    last.close()
    assert last.done() == {0, 1, 2} and last.rows[0].reason == "computed again"


def test_a_row_with_an_index_of_thousands_of_digits_is_computed_again(tmp_path, capsys):
    # int() of 4300 digits or more is a ValueError: it was a traceback of the resume
    out = tmp_path / "sweep.csv"
    ResultsFile(out, spec(2)).open().close()
    out.write_text(out.read_text(encoding="utf-8") + "9" * 5000 + ",0.01,invalid,,,,,,,,,,x\n", encoding="utf-8")
    code, _, err = cli(capsys, ["sweep", "--steps", "0", "--param", "step_length=0.01:0.03:2", "-o", out])
    assert code == 0 and "Traceback" not in err and "already in" not in err
    assert "9" * 100 not in out.read_text(encoding="utf-8")


def test_a_planned_row_without_a_torque_ratio_reads_back_as_finished():
    # past the speed where a servo has no torque left there is no ratio: its cell is empty, and
    # a resume must still read the row as a finished `fail`, not compute it again
    r = SweepResult(3, {"step_length": 0.07}, "fail", margins={"zmp": 0.004, "joint_limit": 0.2, "singular": 0.02,
                                                               "peak_joint_speed": 9.03, "peak_torque_ratio": None},
                    bus_fits=True, failures=({"check": "torque"},))
    row = r.csv_row(["step_length"])
    assert row[2 + 5] == ""  # the peak_torque_ratio cell
    back = SweepResult.from_csv(row, ["step_length"], {"step_length": 0.07})
    assert back.status is r.status and back.margins == r.margins
    # a planned row missing another margin is not one a sweep wrote
    with pytest.raises(ValueError, match="without its margins"):
        SweepResult.from_csv([*row[:3], "", *row[4:]], ["step_length"], {"step_length": 0.07})
