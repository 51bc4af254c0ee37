"""The URDF is generated from the K-K table, and the committed copies are up to date."""

from pathlib import Path

import numpy as np
import pytest

import robonova
from robonova.cli import main
from robonova.model import urdf_writer

ROOT = Path(__file__).resolve().parents[1]


def test_committed_urdf_is_up_to_date():
    fresh = urdf_writer.urdf_string()
    committed = ROOT / "models" / "robonova.urdf"
    assert committed.read_text() == fresh, "models/robonova.urdf is stale: run `robonova urdf -o models/robonova.urdf`"
    assert Path(robonova.URDF_PATH).read_text() == fresh, "robonova/data/robonova.urdf is stale"


def test_urdf_is_deterministic():
    assert urdf_writer.urdf_string() == urdf_writer.urdf_string()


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
