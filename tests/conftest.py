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
