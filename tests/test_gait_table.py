"""The gait table reader: every problem named by file, line and column; atomic writes."""

import numpy as np
import pytest

import robonova
from robonova import table as gait_table
from robonova.planners import params, plan


@pytest.fixture(scope="module")
def table():
    return plan.plan(params.load_preset("thesis-2016").replace(steps=0))


@pytest.fixture
def written(tmp_path, table):
    path = tmp_path / "walk.csv"
    gait_table.write(table, path)
    return path


def test_round_trip(written, table, robot):
    back = gait_table.read(written, model_hash=robot.hash)
    np.testing.assert_allclose(back.joints, table.joints, atol=1e-11)
    np.testing.assert_allclose(back.zmp, table.zmp, atol=1e-9)
    assert list(back.phase) == list(table.phase)
    assert back.summary == table.summary  # the typed summary survives its JSON form exactly


def _edit(path, line, col, value):
    lines = path.read_text().splitlines()
    cells = lines[line - 1].split(",")
    cells[col] = value
    lines[line - 1] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")


@pytest.mark.parametrize("line,col,value,needle", [
    (5, 3, "abc", "line 5, column 'base_y': 'abc' is not a number"),
    (7, 23, "nan", "line 7, column 'l_elbow': 'nan' is not a finite number"),
    (4, 1, "flying", "line 4, column 'phase': phase 'flying'"),
    (6, 0, "0.2", "line 7, column 't': time does not increase (0.2 then 0.125)"),
    (9, 0, "0.1999", "line 9, column 't': time step"),
])
def test_reader_names_file_line_column(written, line, col, value, needle):
    _edit(written, line, col, value)
    with pytest.raises(robonova.TableError) as e:
        gait_table.read(written)
    assert str(written) in str(e.value) and needle in str(e.value)


def test_missing_joint_column(written):
    text = written.read_text().replace(",r_ankle_roll,", ",r_ankle_rol,", 1)  # the joint, not its target
    written.write_text(text)
    with pytest.raises(robonova.TableError, match="missing joint r_ankle_roll"):
        gait_table.read(written)


def test_model_hash_mismatch(written):
    with pytest.raises(robonova.TableError, match="planned for another model"):
        gait_table.read(written, model_hash="0" * 64)


def test_atomic_write_leaves_no_partial_file(tmp_path, table, monkeypatch):
    path = tmp_path / "walk.csv"
    gait_table.write(table, path)
    before = path.read_text()

    def boom(self):
        raise RuntimeError("crash mid-write")

    monkeypatch.setattr(gait_table.GaitTable, "to_csv", boom)
    with pytest.raises(RuntimeError):
        gait_table.write(table, path)
    assert path.read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walk.csv", "walk.json"]
