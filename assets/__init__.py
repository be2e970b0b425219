"""The arm models: the library's tables and MJCF files, and the default pair's scene.

Installed as the package ``teleop_core.assets``, and in a source checkout reached
under that name through the symlink ``teleop_core/assets -> ../assets``; ``path(name)``
finds a file in it wherever the package is.
"""

from __future__ import annotations

from pathlib import Path

DIR = Path(__file__).resolve().parent
SCENE = DIR / "scene.xml"
DEFAULT_PAIR = ("kraft", "cesarm")  # the paper's master and slave: ``scene.xml``'s arms


def path(name: str) -> Path:
    """Absolute path of an asset file, e.g. ``path("scene.xml")``."""
    p = DIR / name
    if not p.is_file():
        available = sorted(f.name for f in DIR.glob("*.xml"))
        raise FileNotFoundError(f"no asset {name!r}; available: {available}")
    return p
