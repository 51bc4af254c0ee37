"""The wheel holds every package of the source tree (the package list in pyproject.toml is explicit,
because ``planners/`` and ``models/`` install under ``robonova``)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent


def _source_packages() -> set[str]:
    found = set()
    for top, name in (("robonova", "robonova"), ("planners", "robonova.planners"), ("models", "robonova.models")):
        for init in (ROOT / top).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / top)
            found.add(".".join((name, *rel.parts)) if rel.parts else name)
    return found


def test_every_source_package_is_installed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    assert _source_packages() - listed == set(), "add these to [tool.setuptools] packages"
    def directory(package: str) -> Path:
        parts = package.split(".")
        if parts[:2] == ["robonova", "planners"]:
            return ROOT.joinpath("planners", *parts[2:])
        if parts[:2] == ["robonova", "models"]:
            return ROOT.joinpath("models", *parts[2:])
        return ROOT.joinpath(*parts)

    assert [p for p in listed if not directory(p).is_dir()] == [], "listed packages with no folder"


def test_every_data_file_is_installed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    for data in (ROOT / "robonova").rglob("*.toml"):
        package = ".".join(("robonova", *data.parent.relative_to(ROOT / "robonova").parts))
        assert any(Path(data.name).match(pattern) for pattern in config.get(package, [])), data


def test_the_checkout_root_imports_the_whole_package():
    # `python -m robonova` from a clone's root finds robonova/ there first: with the editable
    # install the README's quick start makes, robonova.planners and robonova.models (beside it in
    # the checkout) still import, those two only (not the checkout's tests/, bench/ or robonova/
    # again); docs/architecture.md, "Imports"
    out = subprocess.run([sys.executable, "-c", "import importlib.util, robonova.planners, robonova.models, robonova; "
                          "assert not any(importlib.util.find_spec(f'robonova.{n}') for n in "
                          "('tests', 'bench', 'robonova', 'examples')); print(robonova.URDF_PATH)"],
                         cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()).read_bytes() == (ROOT / "models" / "robonova.urdf").read_bytes()
