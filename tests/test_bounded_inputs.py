"""Every file robonova parses is bounded: JSON depth and number sizes, TOML integers of
thousands of digits, each one line naming the file (issue 20)."""

from __future__ import annotations

import shutil

import pytest

from robonova import files
from robonova import table as gait_table
from robonova.cli import main
from robonova.datafile import data_path
from robonova.errors import ConfigError, InvalidInput, TableError
from robonova.planners import params, plan
from robonova.robot import calibration, masses, robot_data

DEEP = "[" * 100_000 + "]" * 100_000


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    d = tmp_path_factory.mktemp("walk")
    gait_table.write(plan.plan(params.load_preset("default").replace(steps=0)), d / "walk.csv")
    return d / "walk.csv"


# --- JSON -------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, reason", [
    (DEEP, "nested more than 64 deep"),
    ("[" * 65 + "]" * 65, "nested more than 64 deep"),
    ('{"a": ' + "9" * 41 + "}", "a number of 41 characters (999999999999…)"),
    ('{"a": 1e999}', "1e999 is not a finite number"),
    ('{"a": NaN}', "NaN is not a number"),
    ('{"a": [1, 2', "not valid JSON (Expecting ',' delimiter: line 1 column 12 (char 11))"),
])
def test_json_is_bounded(text, reason):
    with pytest.raises(InvalidInput) as e:
        files.loads_json(text, "x.json")
    assert str(e.value) == f"x.json: {reason}" and e.value.reason == reason


def test_json_within_the_bounds_reads():
    # 64 deep and 40 characters are in; brackets inside strings do not count
    nested: list = []
    for _ in range(63):
        nested = [nested]
    assert files.loads_json("[" * 64 + "]" * 64) == nested
    assert files.loads_json('{"a": "' + "[" * 1000 + '", "b": ' + "9" * 40 + "}") == {"a": "[" * 1000, "b": int("9" * 40)}


@pytest.mark.parametrize("command", [["check"], ["send", "--dry-run"], ["simulate"]])
def test_a_sidecar_nested_100000_deep_is_one_line(walk, tmp_path, capsys, command):
    d = tmp_path / "w"
    d.mkdir()
    shutil.copy(walk, d / "walk.csv")
    (d / "walk.json").write_text(DEEP, encoding="utf-8")
    assert main([command[0], str(d / "walk.csv"), *command[1:]]) == 2
    err = capsys.readouterr().err.strip()
    assert err.splitlines() == [f"robonova {command[0]}: error: {d / 'walk.json'}: nested more than 64 deep"]


def test_the_table_reader_refuses_a_deep_sidecar(walk, tmp_path):
    shutil.copy(walk, tmp_path / "walk.csv")
    (tmp_path / "walk.json").write_text('{"format": ' + "[" * 70 + "]" * 70 + "}", encoding="utf-8")
    with pytest.raises(TableError, match="walk.json: nested more than 64 deep"):
        gait_table.read(tmp_path / "walk.csv")


# --- TOML -------------------------------------------------------------------------------------

@pytest.mark.parametrize("digits", [5000, 1000, 18])
def test_a_gait_config_with_a_huge_integer_is_one_line(tmp_path, capsys, digits):
    cfg = tmp_path / "gait.toml"
    cfg.write_text(f"step_length = {'9' * digits}\n", encoding="utf-8")
    assert main(["plan", "--config", str(cfg), "-o", str(tmp_path / "w.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    if digits < 19:  # within a float's reach: GaitParams's own range check
        assert err == "robonova plan: error: parameter step_length = 999999999999999999 must be in [-0.12, 0.12] m"
        return
    assert err.startswith(f"robonova plan: error: {cfg}: ")
    if digits == 5000:
        assert "4300 digits" in err and "5000 digits" in err
    else:
        assert err.endswith("step_length is an integer of 1000 digits: not a number robonova reads")


@pytest.mark.parametrize("loader, name", [(calibration.load, "calibration/default.toml"), (masses.load, "masses.toml"),
                                          (robot_data.load, "robot.toml")])
@pytest.mark.parametrize("digits", [5000, 400])
def test_data_files_with_a_huge_integer_are_a_config_error(tmp_path, loader, name, digits):
    src = data_path(*name.split("/"))
    path = tmp_path / src.name
    path.write_text(src.read_text(encoding="utf-8") + f"\nhuge = {'7' * digits}\n", encoding="utf-8")
    with pytest.raises(ConfigError) as e:
        loader(path)
    assert str(e.value).startswith(f"{path}: ") and "\n" not in str(e.value)
    assert ("4300 digits" in str(e.value)) if digits == 5000 else ("huge is an integer of 400 digits" in str(e.value))


def test_gait_params_refuse_an_integer_too_large_for_a_float():
    from robonova.errors import ParameterError

    with pytest.raises(ParameterError, match="^parameter step_length = 1000.* must be a finite number"):
        params.load_preset("default").replace(step_length=10**400)


def test_json_scan_of_an_unclosed_string_of_escaped_quotes_ends():
    # '"\"\"\"…' (a hostile tuner body, a damaged sidecar) made the depth scan rescan from every
    # quote: quadratic, hours for the tuner's 1 MB body. The alarm is a hang guard (about 0.5 s
    # here; the quadratic scan took a minute at 64 KB), not a speed figure.
    import signal

    def hung(*_):
        raise AssertionError("loads_json's depth scan did not end within 60 s")

    old = signal.signal(signal.SIGALRM, hung)
    signal.alarm(60)
    try:
        for text in ('"' + '\\"' * 500_000, '"' + '\\"' * 500_000 + "\\"):
            with pytest.raises(InvalidInput, match="Unterminated string"):
                files.loads_json(text, "x.json")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    # the brackets after an unclosed quote are inside it for the parser too: never counted
    with pytest.raises(InvalidInput, match="Unterminated string"):
        files.loads_json('["' + "[" * 100_000, "x.json")


def test_every_float_our_writers_produce_reads_back():
    # json.dumps writes a float's shortest repr: at most 24 characters ("-2.2250738585072014e-308"),
    # well inside the 40-character bound; a seed is at most 19 digits (--seed < 2**63)
    import json

    for v in (-2.2250738585072014e-308, -1.2345678901234567e-05, 1.2345678901234567e-05, -1.7976931348623157e308,
              5e-324, 0.1 + 0.2, 2**63 - 1, -(2**63)):
        text = json.dumps({"v": v})
        assert files.loads_json(text) == {"v": v}, text
