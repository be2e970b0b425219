"""The app's shape, read from its classes and, with ``ast``, from its source.

``TeleopApp`` is a facade over the parts it makes and owns (``app.viewer``), not a stack of
mixins; each part has its own state and a small public interface, and no module of
``app`` reads a private name (``x._name``) of any object but its own ``self``: not
another part's, not the Teleoperator's, not viser's. What the app needs of viser's
private API is in ``app.viser_private`` alone (checked in ``tests/test_viser_private.py``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from app.callbacks import Callbacks
from app.viewer import TeleopApp

ROOT = Path(__file__).resolve().parents[1]
PROJECT = ("app", "teleop_core")
PRIVATE_TO_VISER = "viser_private.py"  # the one module that may use viser's private names


def project_classes(cls: type) -> list[type]:
    return [k for k in cls.__mro__ if k.__module__.split(".")[0] in PROJECT]


def test_the_app_is_a_facade_over_its_parts_not_a_stack_of_mixins():
    found = project_classes(TeleopApp)
    assert len(found) <= 2, f"TeleopApp's MRO holds {len(found)} project classes: {found}"
    assert project_classes(Callbacks) == [Callbacks]


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _offences(path: Path, root: Path = ROOT) -> list[str]:
    """Each ``x._name`` whose ``x`` is not ``self``, each ``getattr``-style call with a private
    name, and (outside ``viser_private``) each import of a private viser module."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = []
    for node in ast.walk(tree):
        where = f"{path.relative_to(root)}:{getattr(node, 'lineno', 0)}"
        if isinstance(node, ast.Attribute) and _private(node.attr):
            if not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
                found.append(f"{where}: {ast.unparse(node)}")
        elif (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in ("getattr", "setattr", "hasattr", "delattr")
            and len(node.args) > 1
            and isinstance(node.args[1], ast.Constant)
            and isinstance(node.args[1].value, str)
            and _private(node.args[1].value)
        ):
            found.append(f"{where}: {ast.unparse(node)}")
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "viser":
            names = [(node.module or "").split(".")[1:], [a.name for a in node.names]]
            if any(_private(n) for part in names for n in part):
                found.append(f"{where}: {ast.unparse(node)}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                if parts[0] == "viser" and any(_private(p) for p in parts[1:]):
                    found.append(f"{where}: {ast.unparse(node)}")
    return found


MODULES = sorted((ROOT / "app").glob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.name)
def test_no_module_reads_a_private_name_but_its_own(path):
    offences = _offences(path)
    if path.name == PRIVATE_TO_VISER:
        return  # viser's private names live here (tests/test_viser_private.py checks them)
    assert not offences, "private names read from outside their object:\n" + "\n".join(offences)


def test_the_check_finds_what_it_is_for(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text(
        "from viser import _messages\n"
        "import viser._gui_handles\n"
        "x = app._walls\n"
        "y = getattr(handle, '_impl')\n"
        "z = self._ok, self.__class__, tick.__file__\n"
    )
    offences = _offences(sample, tmp_path)
    assert len(offences) == 4, offences
