"""The README's promises: its Python example runs, its quick start is two commands, and every
name the public API lists exists."""

from __future__ import annotations

import re
from pathlib import Path

import robonova

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, re.M | re.S)


def test_readme_python_examples_run(tmp_path, monkeypatch, capsys):
    blocks = python_blocks(README)
    assert blocks, "README.md has no ```python example"
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})
    assert capsys.readouterr().out.strip(), "the README's example prints what it promises"


def test_quick_start_is_two_commands():
    m = re.search(r"^## Quick start\s*$.*?^```[a-z]*\n(.*?)^```", README, re.M | re.S)
    assert m, "README.md has no fenced block under '## Quick start'"
    lines = [ln for ln in m.group(1).splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    assert len(lines) == 2 and "robonova plan" in lines[0] and "pytest" in lines[1]


def test_public_names_exist():
    for name in robonova.__all__:
        assert hasattr(robonova, name), name
    # the names the README's example and prose use
    for name in ("load", "ik", "JOINT_NAMES", "URDF_PATH", "Unreachable", "RobonovaError"):
        assert name in robonova.__all__
    assert robonova.ik.LEG_JOINTS == robonova.joints.LEG


def test_every_command_is_in_the_readme():
    from robonova.cli import COMMANDS

    missing = [c for c in COMMANDS if not re.search(rf"robonova {c}\b", README)]
    assert not missing, f"commands the README never shows: {missing}"
