"""The registries (``teleop_core.registry``): each kind of choice declared once.

A choice's name is what users, scene files, recordings and the CLI spell; the code is what
the compiled tick reads. Every reader takes the names from the registry, so a name is
spelled in few files: this counts them.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from teleop_core.channel.schemes import SCHEMES
from teleop_core.errors import ConfigError
from teleop_core.law.modes import ORIENTATIONS, REDUNDANCIES
from teleop_core.law.walls import KINDS
from teleop_core.registry import Registry

ROOT = Path(__file__).resolve().parents[1]
REGISTRIES = {"orientation": ORIENTATIONS, "redundancy": REDUNDANCIES, "scheme": SCHEMES}
MOST_FILES = 4  # issue 32: a mode's name string appears in at most 4 non-test files


def _sources() -> list[Path]:
    return sorted(
        p
        for folder in ("teleop_core", "app")
        for p in (ROOT / folder).rglob("*.py")
        if "assets" not in p.parts and p.name != "moved.py"  # (old module names: ``tdpa``, ...)
    )


def test_a_registry_checks_names_and_keeps_codes():
    r = Registry("colour")
    red = r.register("red", "Red", code=3)
    blue = r.register("blue", "Blue")
    assert (red, blue) == (3, 1) and r.names == ("red", "blue") and r.default == "red"
    assert r.code("blue") == 1 and r.name(3) == "red" and list(r) == ["red", "blue"]
    assert r.labels() == {"red": "Red", "blue": "Blue"} and r[1] == "blue"
    with pytest.raises(ConfigError, match=r"colour must be one of \['red', 'blue'\], got 'green'"):
        r.check("green")
    with pytest.raises(ValueError):  # a ConfigError is a ValueError
        r.check(["red"])
    with pytest.raises(ConfigError, match="registered already"):
        r.register("red", "Red again")
    with pytest.raises(ConfigError, match="code 3 is taken"):
        r.register("green", "Green", code=3)


def test_the_compiled_codes_are_the_ones_the_tick_has_always_read():
    # recordings and the golden runs hold names; the tick holds these numbers
    assert [REDUNDANCIES.code(n) for n in ("elbow", "null_space", "off", "elbow_in_reach")] == [
        0,
        1,
        2,
        3,
    ]
    assert [ORIENTATIONS.code(n) for n in ORIENTATIONS] == [0, 1]
    assert [SCHEMES.code(n) for n in ("none", "tdpa", "wave")] == [0, 1, 2]
    assert list(KINDS) == ["environment", "artificial"]


def test_a_registry_reads_as_the_tuple_of_its_names():
    # what the old constants were: argparse's choices, a dropdown's options, rng.choice
    assert tuple(REDUNDANCIES) == ("elbow", "elbow_in_reach", "null_space", "off")
    assert str(np.random.default_rng(1).choice(SCHEMES)) in SCHEMES.names


@pytest.mark.parametrize("kind", sorted(REGISTRIES))
def test_a_name_is_spelled_in_few_files(kind):
    registry = REGISTRIES[kind]
    sources = {p: p.read_text() for p in _sources()}
    for name in registry:
        # plain words, also a site's (elbow), a gain's and a wall's field (damping) name
        if name in ("none", "off", "elbow", "damping"):
            continue
        spelled = re.compile(rf"""["']{re.escape(name)}["']""")
        files = [str(p.relative_to(ROOT)) for p, text in sources.items() if spelled.search(text)]
        assert len(files) <= MOST_FILES, f"{kind} {name!r} is spelled in {files}"
