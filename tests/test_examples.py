"""The scripts of examples/ run as a user runs them (a fresh interpreter, in an empty directory
outside the repository) and write what they say, readable by robonova itself."""

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from robonova import table as gait_table
from robonova.servo.record import COLUMNS as RECORD_COLUMNS

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run_example(name: str, cwd: Path, *args: str) -> str:
    # interpreted: the optimiser's C build (about 2 minutes when ~/.cache/robonova is cold) is
    # tests/test_codegen.py's business; MPLBACKEND: no display
    env = {**os.environ, "ROBONOVA_COMPILE": "0", "MPLBACKEND": "Agg"}
    done = subprocess.run([sys.executable, str(EXAMPLES / name), *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    return done.stdout


def assert_png(path: Path, min_side: int = 200) -> None:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
    img = matplotlib.image.imread(path)
    assert min(img.shape[:2]) >= min_side and np.ptp(img[..., :3]) > 0.5, path  # a figure, not a blank


def assert_table(path: Path, robot):
    table = gait_table.read(path, model_hash=robot.hash)  # CSV, its sidecar, their hashes, the model
    meta = json.loads(path.with_suffix(".json").read_text())
    assert len(table) > 10 and meta["format"] == "robonova-gait-table"
    return table, meta


def test_every_example_is_tested_and_in_the_readme():
    tested = set(re.findall(r'run_example\("([a-z_]+\.py)"', Path(__file__).read_text()))
    assert {p.name for p in EXAMPLES.glob("*.py")} == tested
    readme = (EXAMPLES.parent / "README.md").read_text(encoding="utf-8")
    assert all(f"python examples/{name}" in readme for name in tested)


def test_plan_and_optimize(tmp_path, robot_ff):
    out = run_example("plan_and_optimize.py", tmp_path)
    planned, _ = assert_table(tmp_path / "planned.csv", robot_ff)
    optimized, meta = assert_table(tmp_path / "optimized.csv", robot_ff)
    assert meta["planner"] == "optimized" and meta["optimizer"]["objective"] == "margin"
    # the margin objective did its job, verified on the written table
    assert optimized.summary.min_zmp_margin.value > planned.summary.min_zmp_margin.value
    assert_png(tmp_path / "optimized.png")
    rows = {line.split()[0]: line for line in out.splitlines() if line.startswith(("planned ", "optimized "))}
    assert set(rows) == {"planned", "optimized"}
    assert f"{optimized.summary.min_zmp_margin.value * 1000:.1f} mm" in rows["optimized"]


def test_sweep_and_plot(tmp_path, robot_ff):
    out = run_example("sweep_and_plot.py", tmp_path)
    with open(tmp_path / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 9 and sorted(int(r["point"]) for r in rows) == list(range(9))
    assert {r["status"] for r in rows} <= {"pass", "fail", "error"} and all(r["zmp_margin"] for r in rows)
    assert sorted({float(r["step_length"]) for r in rows}) == pytest.approx([0.02, 0.03, 0.04])
    assert_png(tmp_path / "sweep.png")
    best, _ = assert_table(tmp_path / "best.csv", robot_ff)
    assert best.summary.min_zmp_margin.value == pytest.approx(max(float(r["zmp_margin"]) for r in rows), abs=1e-6)
    assert_png(tmp_path / "best.png")
    assert "9 points:" in out


def test_preview_and_emulate(tmp_path, robot_ff):
    out = run_example("preview_and_emulate.py", tmp_path)
    table, _ = assert_table(tmp_path / "walk.csv", robot_ff)
    page = (tmp_path / "walk.html").read_text()
    assert "new MeshCat.Viewer" in page and '<option value="follow" title' in page and "<script src" not in page
    with open(tmp_path / "record.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == RECORD_COLUMNS
    read = [r for r in rows if r["measured_pulse_us"]]
    assert read and max(float(r["t"]) for r in rows) == pytest.approx(table.t[-1], abs=1e-3)
    # the emulated servos follow the walk: measured within a few degrees of desired
    err = [abs(int(r["measured_pulse_us"]) - int(r["desired_pulse_us"])) for r in read]
    assert np.median(err) < 30  # µs: 3°
    assert_png(tmp_path / "record.png")
    planned, sent = re.search(r"sending (\d+) frames", out), re.search(r"sent (\d+) frames", out)
    assert planned and sent and planned.group(1) == sent.group(1)  # every frame
    times = sorted({float(r["t"]) for r in rows})  # a record row per frame that read a servo back
    assert len(times) >= int(sent.group(1)) // 2 and times[0] == 0.0
