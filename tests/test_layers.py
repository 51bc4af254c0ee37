"""The package's layering: every import statement (those inside functions included) goes down
the layers of docs/architecture.md, and no module imports itself back through another."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: source folder -> the module prefix it installs as (pyproject's package-dir)
SOURCES = {ROOT / "robonova": "robonova", ROOT / "planners": "robonova.planners", ROOT / "models": "robonova.models"}

#: the layers, lowest first: a module may import its own layer's and lower layers' modules
LAYERS = [
    ("base", ["robonova.errors", "robonova.optional", "robonova.joints", "robonova.files",
              "robonova.datafile",
              "robonova.interp", "robonova.parallel", "robonova.motion"]),
    ("robot", ["robonova.robot", "robonova.models"]),
    ("kinematics", ["robonova.kinematics"]),
    ("dynamics", ["robonova.dynamics"]),
    ("verdict", ["robonova.verdict"]),
    ("table", ["robonova.table"]),
    ("planners", ["robonova.planners"]),
    ("servo", ["robonova.servo"]),
    ("sim", ["robonova.sim"]),
    ("sweeps", ["robonova.sweeps"]),
    ("views", ["robonova.preview", "robonova.figures"]),
    ("tune", ["robonova.tune"]),
    ("cli", ["robonova.commands", "robonova.cli", "robonova.__main__"]),
    ("api", ["robonova"]),  # the package root: the public names, re-exported
]


def layer_of(module: str) -> int:
    best, found = -1, None
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, found = len(p), i
    if found is None:
        raise AssertionError(f"{module} is in no layer of tests/test_layers.py")
    return found


def modules() -> dict[str, Path]:
    out = {}
    for folder, prefix in SOURCES.items():
        for path in folder.rglob("*.py"):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out[".".join([prefix, *parts])] = path
    return out


MODULES = modules()


def _is_package(module: str) -> bool:
    return MODULES.get(module, Path()).name == "__init__.py"


def imports(module: str, path: Path) -> set[str]:
    """The robonova modules ``module`` imports, from every import statement in it except those
    under ``if TYPE_CHECKING:`` (never executed)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    package = module if _is_package(module) else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.split(".")[0] in ("robonova", "planners"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] not in ("robonova", "planners"):
                continue
            for a in node.names:  # `from x import submodule` imports the submodule
                sub = f"{target}.{a.name}"
                out.add(sub if sub in MODULES else target)
    return {m for m in out if m != module}


GRAPH = {m: imports(m, p) for m, p in MODULES.items()}


def test_every_module_is_in_a_layer():
    for m in MODULES:
        layer_of(m)


def test_no_import_of_the_generic_top_level_planners_package():
    bad = sorted(m for m, deps in GRAPH.items() for d in deps if d.split(".")[0] == "planners")
    assert not bad, f"modules importing `planners` instead of `robonova.planners`: {bad}"


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_go_down_the_layers(module):
    mine = layer_of(module)
    up = sorted(d for d in GRAPH[module] if d in MODULES and layer_of(d) > mine)
    assert not up, (f"{module} ({LAYERS[mine][0]}) imports {up} from a higher layer "
                    f"({', '.join(LAYERS[layer_of(d)][0] for d in up)})")


def test_no_import_cycle():
    # a package's __init__ importing its own submodules is not a cycle back into it
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for d in sorted(GRAPH.get(m, ())):
            if d not in MODULES:
                continue
            if state.get(d) == 1:
                cycle = stack[stack.index(d):] + [d]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if d not in state:
                visit(d)
        stack.pop()
        state[m] = 2

    for m in sorted(MODULES):
        if m not in state:
            visit(m)


def test_the_test_finds_imports():
    # the walk sees imports inside functions and resolves relative ones
    assert "robonova.planners.plan" in GRAPH["robonova.commands.plan"]
    assert "robonova.robot.robot_data" in GRAPH["robonova.servo.protocol"]
    assert layer_of("robonova.planners.optimize") > layer_of("robonova.table")


def _function_imports(path: Path):
    """The import statements inside functions of a module (not those of its top level)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, (ast.Import, ast.ImportFrom)):
                    yield node


def test_robonova_s_own_modules_are_imported_at_the_top():
    # the dependency graph is what each module's first lines say (docs/architecture.md, "Imports")
    inside = [f"{m}:{n.lineno}" for m, path in MODULES.items() for n in _function_imports(path)
              if isinstance(n, ast.ImportFrom) and (n.level or (n.module or "").split(".")[0] == "robonova")]
    assert not inside, f"imports of robonova's own modules inside functions: {inside}"


def test_heavy_dependencies_are_imported_through_robonova_optional_only():
    from robonova import optional

    def heavy(node) -> list[str]:
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
        return [n for n in names if n.split(".")[0] in optional.HEAVY]

    inside = [f"{m}:{n.lineno}" for m, path in MODULES.items() for n in _function_imports(path) if heavy(n)]
    assert not inside, f"heavy dependencies imported inside functions, not through robonova.optional.load: {inside}"


def test_optional_load_names_what_to_install():
    from robonova import optional
    from robonova.errors import MissingDependency

    assert optional.load("casadi").__name__ == "casadi"
    with pytest.raises(MissingDependency, match=r"^mujoco\.no_such_module is missing: pip install mujoco$"):
        optional.load("mujoco.no_such_module")
    with pytest.raises(ValueError, match="numpy is not one of robonova's lazily imported dependencies"):
        optional.load("numpy")
