"""A source checkout: ``robonova/`` there is beside ``planners/`` and ``models/``, which the
installed package holds inside it (``robonova.planners``, ``robonova.models``; pyproject.toml's
``package-dir``). Run from the checkout's root (its directory first on ``sys.path``: ``python -m
robonova`` there), Python finds that ``robonova/``; this finder, last on ``sys.meta_path``, lends
it those two packages and nothing else. Installed, nothing lies beside the package and it does
nothing."""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = {"robonova.planners": ROOT / "planners", "robonova.models": ROOT / "models"}


class CheckoutFinder(importlib.abc.MetaPathFinder):
    """``robonova.planners`` and ``robonova.models`` from beside ``robonova/``, when nothing
    before it on ``sys.meta_path`` found them (an installed or editable package does)."""

    def find_spec(self, name, path=None, target=None):
        folder = PACKAGES.get(name)
        if folder is None:
            return None
        return importlib.util.spec_from_file_location(name, folder / "__init__.py",
                                                      submodule_search_locations=[str(folder)])


if (all((d / "__init__.py").is_file() for d in PACKAGES.values())
        and not any(isinstance(f, CheckoutFinder) for f in sys.meta_path)):
    sys.meta_path.append(CheckoutFinder())
