"""The heavy optional dependencies, imported where they are first needed, in one place.

robonova imports its own modules at the top of each module. The few packages that cost a
noticeable part of a second to import, or that only some commands need (the optimiser's
CasADi, the simulator's MuJoCo, the preview's meshcat, the tuner's tornado, the servo line's
pyserial, a cluster's Dask), are imported through ``load`` when a function first needs them,
so ``robonova --help`` and a plan do not pay for them. A missing one is a ``MissingDependency``
naming what to install. docs/architecture.md, "Imports".
"""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import MissingDependency

#: the packages imported lazily (their top-level name) and what installs each
HEAVY = {
    "casadi": "casadi",
    "pinocchio": "pin",
    "mujoco": "mujoco",
    "meshcat": "meshcat",
    "umsgpack": "meshcat",
    "tornado": "tornado",
    "serial": "pyserial",
    "dask": "robonova[dask]",
    "distributed": "robonova[dask]",
    "matplotlib": "matplotlib",
}


def load(name: str) -> ModuleType:
    """The module ``name`` (a heavy dependency of ``HEAVY`` or one of its submodules)."""
    root = name.partition(".")[0]
    if root not in HEAVY:
        raise ValueError(f"{name} is not one of robonova's lazily imported dependencies ({', '.join(HEAVY)})")
    try:
        return importlib.import_module(name)
    except ImportError as e:
        raise MissingDependency(name, HEAVY[root]) from e
