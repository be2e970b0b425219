"""The arm models: MJCF files of the Kraft-style master and the CESARm-style slave, and the scene.

Installed as the package ``teleop_core.assets``, and in a source checkout reached
under that name through the symlink ``teleop_core/assets -> ../assets``; ``path(name)``
finds a file in it wherever the package is.
"""

from __future__ import annotations

from pathlib import Path

DIR = Path(__file__).resolve().parent
SCENE = DIR / "scene.xml"


def path(name: str) -> Path:
    """Absolute path of an asset file, e.g. ``path("scene.xml")``."""
    p = DIR / name
    if not p.is_file():
        available = sorted(f.name for f in DIR.glob("*.xml"))
        raise FileNotFoundError(f"no asset {name!r}; available: {available}")
    return p
