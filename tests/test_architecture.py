"""The house's rules that a test can hold (``docs/architecture.md`` draws them):

* no import circle in ``src/tandem``, counting every import a module can make: at module
  level, inside functions (lazy imports), and ``importlib.import_module("tandem...")``
  strings; only imports under ``if TYPE_CHECKING:`` (never run) are left out;
* the layers import downwards only, in the order of :data:`LAYERS`;
* no module is much over 450 lines;
* one place dispatches on a scenario's engine: the registry of ``tandem.sim.engine``
  (an ``assert isinstance`` that narrows a type for the checker is no dispatch).
"""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "src"
PACKAGE = ROOT / "tandem"

LAYERS = (
    "floor",  # errors, _checks, _so3, _native, _data, _files, _resources, _mpl, _version
    "robots",
    "load",
    "control",
    "stability",
    "scenario",
    "present",
    "results",
    "sim",
    "runs",
    "sweep",
    "cli",
    "tandem",  # the facade, tandem/__init__.py
)
"""From the bottom up: each layer may import the layers before it, never those after."""

MAX_LINES = 460
"""About 450 lines: a module longer than this is more than one concept."""

EXTENSIONS = {"tandem._kernels"}
"""Compiled modules (C): leaves of the graph."""


@functools.cache
def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skipped: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skipped.update(id(sub) for sub in ast.walk(node))
    return skipped


def _target(name: str, modules: dict[str, Path]) -> str | None:
    """The module of src/tandem that importing ``name`` runs (None: outside tandem)."""
    if not name.startswith("tandem") or name in EXTENSIONS:
        return None
    while name and name not in modules:
        name = name.rpartition(".")[0]
    return name or None


def _imports(path: Path, modules: dict[str, Path]) -> set[str]:
    tree = ast.parse(path.read_text())
    skipped = _type_checking_nodes(tree)
    names: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            for alias in node.names:
                full = f"{node.module}.{alias.name}"
                names.add(full if full in modules or full in EXTENSIONS else node.module)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.Call):
            func = node.func
            called = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if called == "import_module" and node.args and isinstance(node.args[0], ast.Constant):
                names.add(str(node.args[0].value))
    return {t for name in names if (t := _target(name, modules)) is not None}


@functools.cache
def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(path, modules) - {name} for name, path in modules.items()}


def _layer(module: str) -> str:
    parts = module.split(".")
    if len(parts) == 1:
        return "tandem"
    return "floor" if parts[1].startswith("_") or parts[1] == "errors" else parts[1]


def test_the_walk_sees_lazy_imports_and_import_module_strings() -> None:
    source = (
        "from __future__ import annotations\n"
        "import importlib\n"
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n"
        "    from tandem.cli import app\n"
        "def f():\n"
        "    from tandem.sim.engine import build\n"
        "    return importlib.import_module('tandem.present.figures')\n"
    )
    path = Path(__file__).with_name("_architecture_probe.py")
    try:
        path.write_text(source)
        found = _imports(path, _modules())
    finally:
        path.unlink(missing_ok=True)
    assert found == {"tandem.sim.engine", "tandem.present.figures"}


def test_no_import_circle() -> None:
    graph = _graph()
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                circle = [*path[path.index(nxt) :], nxt]
                raise AssertionError("import circle: " + " -> ".join(circle))
            if nxt not in state:
                visit(nxt)
        path.pop()
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name)
    assert len(graph) > 80  # the walk saw the package


def test_layers_import_downwards_only() -> None:
    graph = _graph()
    assert {_layer(m) for m in graph} == set(LAYERS), "a package that LAYERS does not place"
    rank = {layer: k for k, layer in enumerate(LAYERS)}
    upward = sorted(
        f"{a} -> {b}"
        for a, targets in graph.items()
        for b in targets
        if rank[_layer(b)] > rank[_layer(a)]
    )
    assert not upward, "imports against the layer order:\n" + "\n".join(upward)


def test_the_map_draws_the_layers_in_this_order() -> None:
    page = (ROOT.parent / "docs" / "architecture.md").read_text()
    block = page.split("```")[1]
    drawn = [layer for layer in LAYERS if layer not in ("floor", "tandem")]
    positions = [block.find(f"{layer}/" if layer != "runs" else "runs.py") for layer in drawn]
    assert all(p >= 0 for p in positions), dict(zip(drawn, positions, strict=True))
    # the map is drawn from the top down: higher layers first
    assert positions == sorted(positions, reverse=True), dict(zip(drawn, positions, strict=True))


def test_no_module_is_much_over_450_lines() -> None:
    long = {
        str(path.relative_to(ROOT)): n
        for path in [*PACKAGE.rglob("*.py"), *PACKAGE.glob("*.c")]
        if (n := len(path.read_text().splitlines())) > MAX_LINES
    }
    assert not long, long


def test_only_the_registry_dispatches_on_the_engine() -> None:
    schemas = re.compile(r"isinstance\([^)]*\b(Scenario|TeamScenario|MujocoScenario)\b")
    dispatch = {
        str(path.relative_to(ROOT)): line.strip()
        for path in PACKAGE.rglob("*.py")
        for line in path.read_text().splitlines()
        if (schemas.search(line) and not line.strip().startswith("assert "))
        or re.search(r"\.engine\s*==", line)
    }
    assert not dispatch, dispatch
