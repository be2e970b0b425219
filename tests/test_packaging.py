"""The models are ``teleop_core.assets`` however the code is reached: a built wheel, an
install of it from any directory, and a plain checkout (the source tree first on the
path, as ``python -m pytest`` or ``python -m app`` in a clone put it).

The models live once, in the top-level ``assets/`` folder: ``pyproject.toml`` installs
it as the package ``teleop_core.assets`` and, in the checkout, the committed symlink
``teleop_core/assets -> ../assets`` gives it the same name.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODELS = sorted(
    [
        p.name
        for p in (ROOT / "assets").iterdir()
        if p.suffix in (".py", ".xml", ".json") or p.name == "README.md"
    ]
    + [f"meshes/{p.name}" for p in (ROOT / "assets" / "meshes").glob("*.stl")]
)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(out), str(ROOT)],
        check=True,
        capture_output=True,
        cwd=out,
    )
    (built,) = out.glob("*.whl")
    return built


@pytest.fixture(scope="module")
def site(wheel, tmp_path_factory) -> Path:
    """The wheel installed (no dependencies) into a directory of its own."""
    target = tmp_path_factory.mktemp("site")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--target",
            str(target),
            str(wheel),
        ],
        check=True,
        capture_output=True,
        cwd=target,
    )
    return target


def checkout_env(*first: Path) -> dict[str, str]:
    """The environment of a plain checkout: run with ``python -S`` (no site, so no .pth
    files and no editable install's finder), the path is the current directory, then
    ``first``, then the dependencies."""
    deps = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
    return {"PYTHONPATH": os.pathsep.join([*map(str, first), *deps]), "PATH": "/usr/bin:/bin"}


def test_the_wheel_holds_each_model_once_inside_the_package(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert len(names) == len(set(names))
    assert sorted(n for n in names if n.startswith("teleop_core/assets/")) == [
        f"teleop_core/assets/{m}" for m in MODELS
    ]
    assert not [n for n in names if n.startswith("assets/")]


def test_non_editable_install_finds_its_assets_from_another_directory(site, tmp_path):
    code = (
        "import teleop_core, teleop_core.assets as a\n"
        "from teleop_core.arms.plant import Plant\n"
        "p = Plant()\n"
        "print(teleop_core.__file__)\n"
        "print(a.SCENE)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        check=True,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"},
    )
    module_file, scene = out.stdout.split()
    assert module_file.startswith(str(site))
    assert scene.startswith(str(site)) and Path(scene).is_file()


def test_the_checkout_shadows_an_install_and_still_has_its_models(site):
    # What `python -m pytest` in a clone does: the clone first, the install behind it.
    code = (
        "import sys\n"
        "sys.path.insert(0, 'tests')\n"
        "import conftest\n"  # its imports are the first thing a test run needs
        "import teleop_core\n"
        "from teleop_core import assets\n"
        "print(teleop_core.__file__)\n"
        "print(assets.path('kraft.json').resolve())\n"
    )
    out = subprocess.run(
        [sys.executable, "-S", "-c", code],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=checkout_env(site),
    )
    assert out.returncode == 0, out.stderr
    module_file, spec = out.stdout.split()
    assert Path(module_file) == ROOT / "teleop_core" / "__init__.py"
    assert Path(spec) == ROOT / "assets" / "kraft.json"


def test_python_m_app_serves_from_a_plain_checkout():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-S", "-m", "app", "--port", str(port)],
        cwd=ROOT,
        env=checkout_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        for _ in range(50):  # viser prints a banner before the demo's URL
            line = proc.stdout.readline()
            if "Teleoperation demo at" in line or not line:
                break
        if f"http://127.0.0.1:{port}" not in line:
            proc.kill()
            pytest.fail(f"python -m app did not start:\n{proc.communicate()[1]}")
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=10) == 0
    finally:
        proc.kill()
