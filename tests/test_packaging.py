"""A non-editable install works from any directory: the assets ship inside the package."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_non_editable_install_finds_its_assets_from_another_directory(tmp_path):
    target, elsewhere = tmp_path / "site", tmp_path / "elsewhere"
    elsewhere.mkdir()
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
         "--target", str(target), str(ROOT)],
        check=True, capture_output=True, cwd=elsewhere,
    )  # fmt: skip
    code = (
        "import teleop_core, teleop_core.assets as a\n"
        "from teleop_core.plant import Plant\n"
        "p = Plant()\n"
        "print(teleop_core.__file__)\n"
        "print(a.SCENE)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True, cwd=elsewhere,
        env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
    )  # fmt: skip
    module_file, scene = out.stdout.split()
    assert module_file.startswith(str(target))
    assert scene.startswith(str(target)) and Path(scene).is_file()
