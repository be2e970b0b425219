"""The README's headless example runs and says what it claims."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"


def test_headless_example_runs_and_reflects_the_contact_force():
    text = README.read_text()
    code = re.search(r"## Headless: script an experiment\n\n```python\n(.*?)```", text, re.S).group(
        1
    )
    namespace: dict = {}
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - our own docs
    s, tele = namespace["s"], namespace["tele"]
    contact, reflected = np.linalg.norm(s.contact_force), np.linalg.norm(s.reflected_wrench[:3])
    assert contact > 1.0
    assert abs(reflected / (tele.force_ratio * contact) - 1.0) < 0.05
    assert s.lyapunov <= s.energy_in


def test_any_pair_example_runs_and_lists_the_library():
    text = README.read_text()
    code = re.search(r"## Any pair of arms\n.*?```python\n(.*?)```", text, re.S).group(1)
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), namespace)  # noqa: S102 - our own docs
    from teleop_core import arms

    listed = re.search(r"print\(arms.available\(\)\)\s+# (\(.*?\))", code).group(1)
    assert listed == str(arms.available())
    assert namespace["tele"].arms == ("puma560", "panda")


def test_record_example_replays_exactly_and_exports(tmp_path, monkeypatch):
    text = README.read_text()
    code = re.search(r"## Record, replay and export\n.*?```python\n(.*?)```", text, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})  # noqa: S102 - our own docs
    assert out.getvalue().strip() == "0.0"
    assert (tmp_path / "press.recording.json").stat().st_size < 200_000
    assert (tmp_path / "press.parquet").exists()
