"""Every flag of every command says what it is (and its default); the gait flags also their
unit, the thesis's symbol and the `default` preset's value, generated from the parameter
definitions (planners/params.py) and the preset file."""

import argparse

import pytest

from robonova.cli import COMMANDS, build_parser, main
from robonova.planners.params import DEFAULT_PRESET, INFO, NAMES, load_preset

#: a metavar that names a unit, and the words its help must use for it
UNIT_WORDS = {"M": (" m", "metre"), "S": (" s", "second"), "RAD": (" rad",), "DEG": ("°",)}


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _arguments(p: argparse.ArgumentParser):
    return [a for a in p._actions if not isinstance(a, (argparse._HelpAction, argparse._VersionAction))]


def _flat(text: str) -> str:
    return " ".join(text.split())


def test_every_command_is_registered():
    assert list(_commands()) == list(COMMANDS)


@pytest.mark.parametrize("command", COMMANDS)
def test_every_flag_has_help_naming_its_default_and_unit(command):
    p = _commands()[command]
    for a in _arguments(p):  # `presets` has none
        name = "/".join(a.option_strings) or a.dest
        assert isinstance(a.help, str) and a.help.strip() and a.help != argparse.SUPPRESS, f"{command} {name}: no help"
        if not a.option_strings or a.dest in NAMES:
            continue  # positionals; the gait flags are judged below
        if a.default not in (None, False, [], "") and not isinstance(a.default, bool):
            assert "default" in a.help.lower(), f"{command} {name}: default {a.default!r} not in its help"
        if isinstance(a.default, float) and a.metavar in UNIT_WORDS:
            assert any(w in a.help for w in UNIT_WORDS[a.metavar]), f"{command} {name}: no unit in {a.help!r}"


def _expected_default(name: str, value) -> str:
    unit = INFO[name].unit
    if value is None:
        return "t_p / 2"  # weight_shift_time unset: the thesis's eq. 4.24
    if isinstance(value, str):
        return value
    return f"{value:g} {unit}" if unit in ("m", "s") else f"{value:g}"


@pytest.mark.parametrize("command", [c for c in COMMANDS if any(a.dest == "step_length" for a in _arguments(_commands()[c]))])
def test_gait_flags_name_meaning_symbol_unit_and_the_default_preset(command):
    defaults = load_preset(DEFAULT_PRESET).as_dict()
    by_dest = {a.dest: a for a in _arguments(_commands()[command])}
    assert set(NAMES) <= set(by_dest)
    for name in NAMES:
        a, info = by_dest[name], INFO[name]
        assert a.option_strings == ["--" + name.replace("_", "-")]
        h = a.help
        assert info.meaning in h, name
        assert f"Default preset: {_expected_default(name, defaults[name])}" in h, (name, h)
        if info.symbol:
            assert f"[{info.symbol}" in h, name
        if info.unit in ("m", "s"):
            assert a.metavar == info.unit.upper() and f"{info.unit}]" in h, (name, h)  # "[L_p, m]", "[s]"
        if name == "turn":  # the one flag in degrees
            assert a.metavar == "DEG" and "in degrees" in h and "range -20 to 20" in h, h
        elif info.lo is not None:
            assert f"range {info.lo:g} to {info.hi:g}" in h, name


def test_plan_help_shows_them(capsys):
    with pytest.raises(SystemExit) as e:
        main(["plan", "--help"])
    assert e.value.code == 0
    out = _flat(capsys.readouterr().out)
    defaults = load_preset(DEFAULT_PRESET)
    assert f"--step-length M the swing foot travels from L_p behind to L_p ahead of the support foot " \
           f"(negative: backward) [L_p, m]. " \
           f"Default preset: {defaults.step_length:g} m; range -0.12 to 0.12 m" in out
    assert f"--body-height M the torso origin's lowest height above the support sole [h, m]. Default preset: " \
           f"{defaults.body_height:g} m" in out
    assert "effort: the least torque effort, the mean squared torque ratio" in out
