"""The package's layers, read from its source with ``ast``: imports run one way only.

The order, bottom to top (docs/architecture.md says what each layer owns and why the
order is this one):

    base      teleop_core/*.py: compiled (numba), errors, checks, version
    math      teleop_core/math/      numpy only
    arms      teleop_core/arms/, teleop_core/assets (the models)
    law       teleop_core/law/
    channel   teleop_core/channel/
    kernel    teleop_core/kernel/
    record    teleop_core/record/
    loop      teleop_core/loop/
    studies   teleop_core/studies/
    package   teleop_core/__init__.py (the public API)
    app       app/

A module may import its own layer's modules and any layer under it, never one above; no
two modules import each other, directly or round a ring; no project module is imported
inside a function (the imports a module needs are at its top, where a reader sees them);
and no module has a module-level ``__getattr__``. An optional extra (ray, pyarrow,
matplotlib, playwright) may still be imported where it is used.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = (
    "base",
    "math",
    "arms",
    "law",
    "channel",
    "kernel",
    "record",
    "loop",
    "studies",
    "package",
    "app",
)
PROJECT = ("teleop_core", "app")


def _modules() -> dict[str, Path]:
    found = {}
    for top in PROJECT:
        for path in sorted((ROOT / top).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            if parts[:2] == ("teleop_core", "assets"):
                continue  # the symlink to assets/, below
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join(parts)] = path
    for path in sorted((ROOT / "assets").glob("*.py")):  # installed as teleop_core.assets
        name = "teleop_core.assets" + ("" if path.stem == "__init__" else f".{path.stem}")
        found[name] = path
    return found


MODULES = _modules()


def layer(module: str) -> str:
    parts = module.split(".")
    if parts[0] == "app":
        return "app"
    if len(parts) == 1:
        return "package"
    if parts[1] == "assets":
        return "arms"
    if parts[1] in LAYERS:
        return parts[1]
    return "base"  # a top-level module of teleop_core


def _targets(node: ast.Import | ast.ImportFrom, module: str, is_package: bool) -> list[str]:
    """The project modules an import statement loads (a ``from`` import of a module's
    name counts as that module; of a package's other names, as the package)."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        base = node.module or ""
        if node.level:
            here = module.split(".") if is_package else module.split(".")[:-1]
            here = here[: len(here) - node.level + 1]
            base = ".".join(here + ([node.module] if node.module else []))
        names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
    return [n for n in names if n in MODULES]


def _imports() -> tuple[dict[str, set[str]], list[str], list[str]]:
    edges: dict[str, set[str]] = {}
    inside, getattrs = [], []
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(), str(path))
        is_package = path.name == "__init__.py"
        edges[module] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                edges[module].update(t for t in _targets(node, module, is_package) if t != module)
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for sub in ast.walk(node):
                    if isinstance(sub, (ast.Import, ast.ImportFrom)) and _targets(
                        sub, module, is_package
                    ):
                        inside.append(f"{module}:{sub.lineno}: {ast.unparse(sub)}")
        for node in tree.body:
            if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
                getattrs.append(module)
    return edges, inside, getattrs


EDGES, INSIDE, GETATTRS = _imports()


def test_every_module_has_a_layer_and_the_layers_are_the_folders():
    assert len(MODULES) > 60
    folders = {p.name for p in (ROOT / "teleop_core").iterdir() if (p / "__init__.py").is_file()}
    assert folders - {"assets"} <= set(LAYERS), folders
    for module in MODULES:
        assert layer(module) in LAYERS


def test_no_import_runs_up_a_layer():
    up = [
        f"{m} ({layer(m)}) imports {t} ({layer(t)})"
        for m, targets in EDGES.items()
        for t in sorted(targets)
        if LAYERS.index(layer(t)) > LAYERS.index(layer(m))
    ]
    assert not up, "\n".join(up)


def test_the_import_graph_has_no_cycle():
    # A package's __init__ that gathers its modules' names is not a cycle with them: a
    # module's import of its own package's __init__ is left out (Python runs a parent's
    # __init__ first anyway).
    graph = {m: {t for t in ts if not m.startswith(t + ".")} for m, ts in EDGES.items()}
    cycles, state = [], dict.fromkeys(graph, 0)  # 0 new, 1 on the path, 2 done

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for t in sorted(graph[m]):
            if state[t] == 1:
                cycles.append(" -> ".join(path[path.index(t) :] + [t]))
            elif state[t] == 0:
                visit(t, path + [t])
        state[m] = 2

    for m in sorted(graph):
        if state[m] == 0:
            visit(m, [m])
    assert not cycles, "\n".join(cycles)


def test_no_project_module_is_imported_inside_a_function():
    assert not INSIDE, "\n".join(INSIDE)


def test_no_module_level_getattr():
    assert not GETATTRS, GETATTRS


def test_math_imports_numpy_only():
    """The math layer's only library is numpy (and the base's numba helpers): no MuJoCo."""
    for module, path in MODULES.items():
        if layer(module) != "math":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                tops = {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level:
                tops = {(node.module or "").split(".")[0]}
            else:
                continue
            other = tops - set(sys.stdlib_module_names) - {"numpy", "teleop_core"}
            assert not other, (module, other)
