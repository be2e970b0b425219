"""``Teleoperator`` is a facade over the parts it makes and owns (``teleop_core.loop``).

Its class holds no mixins: its method resolution order has at most two project classes
(itself, and at most one base). Each part reads only its own private names: across the
loop's modules a private attribute is read off ``self`` alone, or off the plant and
MuJoCo's objects (a layer under the loop), never off another part. And every command a
recording journals is still a method of the facade, under the name a replay calls.
"""

from __future__ import annotations

import ast
from pathlib import Path

from teleop_core.loop.teleoperator import Teleoperator
from teleop_core.record.format import COMMANDS

LOOP = Path(__file__).resolve().parents[1] / "teleop_core" / "loop"
# the private names the loop reads off the plant and MuJoCo's model and data (``arms``)
BELOW = {"_address", "_qpos_before", "_clock"}


def test_the_facade_has_at_most_two_project_classes():
    project = [c for c in Teleoperator.__mro__ if c.__module__.startswith("teleop_core")]
    assert len(project) <= 2, project


def test_no_part_reads_another_parts_private_names():
    found = []
    for path in sorted(LOOP.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Attribute):
                continue
            name = node.attr
            if not name.startswith("_") or name.startswith("__"):
                continue
            if isinstance(node.value, ast.Name) and node.value.id == "self":
                continue  # its own
            if name in BELOW:
                continue
            found.append(f"{path.name}:{node.lineno}: {ast.unparse(node)}")
    assert not found, found


def test_every_journaled_command_is_a_method_of_the_facade():
    for name in COMMANDS:
        assert callable(getattr(Teleoperator, name, None)), name
