"""The errors that ``teleop_core`` raises on purpose, under one base a script can catch.

    TeleopError                  anything this package refuses or cannot do
    ├── ConfigError (ValueError) refused input: a gain, a pose, a setting, a file's field
    │   └── ModelError           a refused arm file (a table or an MJCF) or pair of arms
    └── ...

``ConfigError`` is a ``ValueError`` too, so code written against the earlier releases
(``except ValueError``) keeps working. Every message names the input it refuses and,
where there are a few, the valid choices.
"""

from __future__ import annotations

__all__ = ["ConfigError", "ModelError", "TeleopError"]


class TeleopError(Exception):
    """The base of every error this package raises on purpose."""


class ConfigError(TeleopError, ValueError):
    """Refused input: a command's argument, a setting, a field of a file. Nothing changed."""


class ModelError(ConfigError):
    """A refused arm: its table or MJCF file, or a pair the loop cannot run."""
