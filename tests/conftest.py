import numpy as np
import pytest

import robonova


@pytest.fixture(scope="session")
def robot():
    return robonova.load()


@pytest.fixture(scope="session")
def robot_ff():
    return robonova.load(free_flyer=True)


@pytest.fixture(scope="session")
def gate_walk():
    """A short walk (one start and one stop, 2 cm) balanced enough for send's gate: its ZMP
    5.9 mm inside the support polygon, check's margin 5 mm. Planned once for every test of the
    sender, the gate and the record that streams a walk."""
    from robonova.planners import params, plan

    p = params.load_preset("default").replace(steps=0, step_time=0.8, double_support_time=0.48, step_length=0.02)
    return plan.plan(p)


@pytest.fixture
def rng():
    return np.random.default_rng(20161)


def as_old_version(path, version: int) -> None:
    """Rewrite the gait-table pair at ``path`` as a table of format ``version`` (2 or 3) wrote:
    the CSV without the yaw columns, its sidecar's version, columns and sha256 to match."""
    import json

    from robonova import table as gait_table

    rows = path.read_text().splitlines()
    keep = [i for i, c in enumerate(rows[0].split(",")) if c not in gait_table.YAW_COLUMNS]
    text = "\n".join(",".join(r.split(",")[i] for i in keep) for r in rows) + "\n"
    path.write_text(text)
    side = gait_table.sidecar(path)
    meta = json.loads(side.read_text())
    meta.update(version=version, csv_sha256=gait_table._sha256(text), columns=list(gait_table.COLUMNS_V3))
    side.write_text(json.dumps(meta))
