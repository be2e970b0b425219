"""The README's and the docs' examples run and say what they claim; their commands,
links and pictures are the ones the repository has."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"


def example(path: Path, heading: str) -> str:
    """The first Python block under ``heading`` in ``path``."""
    text = path.read_text()
    found = re.search(rf"^{re.escape(heading)}\n.*?```python\n(.*?)```", text, re.S | re.M)
    assert found, f"{path.name} has no Python example under {heading!r}"
    return found.group(1)


def run(code: str, name: str) -> tuple[dict, str]:
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, name, "exec"), namespace)  # noqa: S102 - our own docs
    return namespace, out.getvalue()


@pytest.mark.parametrize("page", [README, DOCS / "quickstart.md"], ids=lambda p: p.name)
def test_headless_example_runs_and_reflects_the_contact_force(page):
    namespace, _ = run(example(page, "## Headless: script an experiment"), page.name)
    s, tele = namespace["s"], namespace["tele"]
    contact, reflected = np.linalg.norm(s.contact_force), np.linalg.norm(s.reflected_wrench[:3])
    assert contact > 1.0
    assert abs(reflected / (tele.force_ratio * contact) - 1.0) < 0.05
    assert s.lyapunov <= s.energy_in


def test_the_headless_examples_are_one():
    heading = "## Headless: script an experiment"
    assert example(README, heading) == example(DOCS / "quickstart.md", heading)


@pytest.mark.parametrize("page", [README, DOCS / "arms.md"], ids=lambda p: p.name)
def test_any_pair_example_runs_and_lists_the_library(page):
    code = example(page, "## Any pair of arms")
    namespace, _ = run(code, page.name)
    from teleop_core import arms

    listed = re.search(r"print\(arms.available\(\)\)\s+# (\(.*?\))", code).group(1)
    assert listed == str(arms.available())
    assert namespace["tele"].arms == ("puma560", "panda")


@pytest.mark.parametrize("page", [README, DOCS / "arms.md"], ids=lambda p: p.name)
def test_the_library_tables_name_every_arm_once(page):
    from teleop_core import arms

    table = page.read_text().split("## Any pair of arms", 1)[1]
    names = re.findall(r"^\| `([a-z0-9]+)` \|", table, re.M)
    assert sorted(names) == sorted(arms.available())


def test_record_example_replays_exactly_and_exports(tmp_path, monkeypatch):
    code = example(DOCS / "recording.md", "## A press, recorded and replayed")
    monkeypatch.chdir(tmp_path)
    _, out = run(code, "recording.md")
    assert out.strip() == "0.0"
    assert (tmp_path / "press.recording.json").stat().st_size < 200_000
    assert (tmp_path / "press.parquet").exists()


def quick_start(path: Path) -> list[str]:
    """The commands of the page's first shell block (its quick start), without comments."""
    block = re.search(r"```bash\n(.*?)```", path.read_text(), re.S).group(1)
    return [line.split("#")[0].strip() for line in block.strip().splitlines()]


def test_the_quick_start_commands_are_the_two_and_ci_runs_the_test_one():
    commands = quick_start(README)
    assert commands == [
        "pip install -e . && teleop-demo",
        'pip install -e ".[test,cluster]" && pytest',
    ]
    assert quick_start(DOCS / "quickstart.md") == quick_start(DOCS / "index.md") == commands
    assert commands[1] in (ROOT / ".ci" / "run").read_text().splitlines()


def test_the_readme_is_short():
    assert len(README.read_text().splitlines()) <= 250


@pytest.mark.parametrize("page", [README, *sorted(DOCS.glob("*.md"))], ids=lambda p: p.name)
def test_every_relative_link_and_picture_exists(page):
    text = re.sub(r"```.*?```", "", page.read_text(), flags=re.S)
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        path = (page.parent / target.split("#")[0]).resolve()
        assert path.exists(), f"{page.name} links to {target}, which does not exist"
        assert ROOT in path.parents, f"{page.name} links outside the repository: {target}"
