"""The URDF is generated from the K-K table, and the committed copies are up to date."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import robonova
from robonova.cli import main
from robonova.robot import urdf_writer

ROOT = Path(__file__).resolve().parents[1]


REGENERATE = "regenerate it: `robonova urdf -o models/robonova.urdf` (from the repository's top level)"


def test_committed_urdf_is_up_to_date():
    fresh = urdf_writer.urdf_string()
    committed = ROOT / "models" / "robonova.urdf"
    assert committed.read_bytes() == fresh.encode(), f"models/robonova.urdf is stale: {REGENERATE}"


def test_the_package_reads_the_one_committed_urdf():
    assert Path(robonova.URDF_PATH).read_bytes() == (ROOT / "models" / "robonova.urdf").read_bytes()
    assert not list((ROOT / "robonova").rglob("*.urdf")), "a second URDF inside robonova/"


def test_urdf_is_deterministic_across_processes(tmp_path):
    # a fresh interpreter (no cached inputs, another hash seed) writes the committed bytes
    out = subprocess.run([sys.executable, "-m", "robonova", "urdf"], capture_output=True, check=True,
                         env={**os.environ, "PYTHONHASHSEED": "12345"}, cwd=tmp_path)
    assert out.stdout == (ROOT / "models" / "robonova.urdf").read_bytes(), f"stale or not deterministic: {REGENERATE}"


def test_rpy_round_trip(rng):
    from scipy.spatial.transform import Rotation
    for R in list(Rotation.random(50, random_state=3).as_matrix()) + [
            np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0.0]]), np.array([[0, 0, -1], [0, 1, 0], [1, 0, 0.0]])]:
        r, p, y = urdf_writer.matrix_to_rpy(R)
        back = Rotation.from_euler("ZYX", [y, p, r]).as_matrix()
        np.testing.assert_allclose(back, R, atol=1e-12)


def test_urdf_command_with_user_masses(tmp_path, capsys):
    mine = tmp_path / "mine.toml"
    mine.write_text('[torso]\nmass = 0.7\ncom = [0, 0, 0.03]\nbox = [0.05, 0.1, 0.08]\nsource = "scale"\n')
    out = tmp_path / "my.urdf"
    assert main(["urdf", "--masses", str(mine), "-o", str(out)]) == 0
    r = robonova.load(out)
    assert r.mass == pytest.approx(1.61 - 0.565 + 0.7)
    assert r.hash != robonova.load().hash


def test_urdf_command_refuses_bad_masses(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('[tors]\nmass = 1\n')
    assert main(["urdf", "--masses", str(bad), "-o", str(tmp_path / "x.urdf")]) == 2
    err = capsys.readouterr().err
    assert "unknown key 'tors'" in err and "Traceback" not in err
    assert not (tmp_path / "x.urdf").exists()
