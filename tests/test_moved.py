"""The modules that moved into the layers keep their old names for one release, with a
DeprecationWarning that names the new one (``teleop_core.moved``)."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import teleop_core
from teleop_core.loop.teleoperator import Teleoperator
from teleop_core.moved import MOVED


def test_an_old_module_name_is_the_moved_module_with_a_warning():
    sys.modules.pop("teleop_core.teleoperator", None)
    with pytest.warns(DeprecationWarning, match="moved to teleop_core.loop.teleoperator"):
        old = importlib.import_module("teleop_core.teleoperator")
    assert old.Teleoperator is Teleoperator  # one class: isinstance holds across the names
    assert old.__spec__.name == "teleop_core.loop.teleoperator"  # its own spec kept
    with pytest.warns(DeprecationWarning):
        from teleop_core.gains import Gains  # noqa: F401  (the pattern of the old README)


def test_every_old_name_finds_a_module_that_exists():
    for old, new in MOVED.items():
        assert importlib.util.find_spec(f"teleop_core.{new}") is not None, (old, new)


def test_the_public_names_stay_at_the_top():
    for name in ("Teleoperator", "Gains", "Wall", "Recording", "State", "Limits"):
        assert name in teleop_core.__all__ and hasattr(teleop_core, name)
    assert teleop_core.arms.available()[0] == "cesarm"


def test_python_m_with_an_old_name_runs_the_moved_command():
    out = subprocess.run(
        [sys.executable, "-m", "teleop_core.delay_study", "--help"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "delay" in out.stdout and "--delays" in out.stdout
    assert "moved to python -m teleop_core.studies.delay" in out.stderr  # said, not hidden
