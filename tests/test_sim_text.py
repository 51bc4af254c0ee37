"""`robonova simulate`'s words (issue 23, point 8): feet flat said against the criterion the
README states, the force clamp in words, and the robustness runs as a table of what was drawn
and what came of it (every run in full only in --json)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace as NS

import pytest

from robonova.cli import main
from robonova.commands.sim_text import flat_text, robust_table
from robonova.sim import Criteria

README = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def test_the_flat_criterion_shown_is_the_one_the_readme_states():
    mm = Criteria().flat_margin * 1000
    assert f"at least {mm:.0f} mm inside the touching" in " ".join(README.split())
    near = NS(support_margin=0.0004, support_margin_time=1.234, feet_flat=False)
    assert flat_text(near, Criteria().flat_margin) == (
        "no (closest 0.4 mm inside the touching soles' edge at t = 1.23 s; flat needs 2 mm)")
    ok = NS(support_margin=0.0096, support_margin_time=1.7, feet_flat=True)
    assert flat_text(ok, 0.002).startswith("yes (the CoP stayed at least 9.6 mm inside")
    out = NS(support_margin=-0.003, support_margin_time=0.5, feet_flat=False)
    assert "left the touching soles by 3.0 mm" in flat_text(out, 0.002)


def _run(i, walked, flat, friction):
    p = {"friction": friction, "torso_mass_scale": 1.0 + i / 100, "position_gain": 10.0 + i, "voltage": 6.0,
         "latency": i / 1000, "solref": [0.01, 1.0], "cone": "elliptic" if i % 2 else "pyramidal"}
    return NS(walked=walked, feet_flat=flat, fell=not walked, params=p)


def test_robust_table_splits_each_factor_at_its_median():
    # the runs on slippery floors fell: the friction row says so, the others do not
    runs = [_run(i, walked=i >= 2, flat=i >= 3, friction=0.5 + i / 10) for i in range(4)]
    lines = robust_table(NS(runs=runs + [None]))
    row = next(ln for ln in lines if ln.lstrip().startswith("floor friction"))
    assert row.split()[2:] == ["0.50", "to", "0.80", "0/2", "0/2", "2/2", "1/2"]
    assert lines[-1] == ("  outcomes: 2 walked (1 with feet flat), 2 did not (2 fell), 1 could not be computed; "
                         "every run in full: --json")
    assert any("pyramidal (2 runs)" in ln for ln in lines)


@pytest.fixture(scope="module")
def short_walk(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    assert main(["plan", "--steps", "0", "-o", str(d / "w.csv")]) == 0
    return d / "w.csv"


def test_simulate_prints_words_and_a_table_not_jargon(short_walk, capsys):
    capsys.readouterr()
    assert main(["simulate", str(short_walk), "--runs", "3", "--seed", "1"]) in (0, 1)
    out = capsys.readouterr().out
    for jargon in ("µ", "solref", "elli ", "pyra ", "imp ", "kp ", "force clamp"):
        assert jargon not in out, jargon
    assert re.search(r"^  feet flat +(yes|no) \(.*flat needs 2 mm\)$", out, re.M)
    assert "servos at full force" in out and "stall torque" in out
    assert "range drawn" in out and re.search(r"^  floor friction +\d\.\d\d to \d\.\d\d +\d/1 +\d/1 +\d/2 +\d/2$", out, re.M)
    assert len(out.splitlines()) < 30  # a table, not a line per run


def test_simulate_json_keeps_every_run(short_walk, capsys):
    capsys.readouterr()
    main(["simulate", str(short_walk), "--runs", "2", "--seed", "1", "--json"])
    doc = json.loads(capsys.readouterr().out)
    runs = doc["robustness"]["results"]
    assert len(runs) == 2 and all({"friction", "cone", "solref", "impratio"} <= set(r["params"]) for r in runs)
