"""Registries: a kind of choice (an orientation error, a redundancy mode, a channel scheme,
a wall kind) declared once, by name.

Each entry is a name (what a user, a scene file, a recording or the CLI spells), a label
(what the UI shows), the code the compiled tick switches on (an integer in its parameter
array) and a one-line description. What reads a choice reads it here: the UI's
dropdowns, the scene file's and the CLI's checks, the studies' sweeps. A new choice is one
``register`` line beside its owner's others; its compiled code is its own module's.

    KINDS = Registry("wall kind")
    SOFT = KINDS.register("soft", "Soft", "a wall that gives")  # its code, 0
    KINDS.check("hard")  # ConfigError: wall kind must be one of ['soft'], got 'hard'
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

from teleop_core.errors import ConfigError

__all__ = ["Entry", "Registry"]


@dataclass(frozen=True)
class Entry:
    """One registered choice: its ``name``, its ``label``, its ``code`` (the integer the
    compiled tick reads) and a ``description``."""

    name: str
    label: str
    code: int
    description: str = ""


class Registry:
    """The choices of one kind, in the order registered; the first is the default unless
    ``default`` is given. ``names`` is a tuple of the names, as the old constants were."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, Entry] = {}
        self._default: str | None = None

    def register(
        self,
        name: str,
        label: str,
        description: str = "",
        *,
        code: int | None = None,
        default: bool = False,
    ) -> int:
        """Declare a choice; returns its code (``code``, or the next integer), for the
        compiled side's constant (``SOFT = KINDS.register("soft", ...)``)."""
        if name in self._entries:
            raise ConfigError(f"{self.kind} {name!r} is registered already")
        code = len(self._entries) if code is None else code
        if any(e.code == code for e in self._entries.values()):
            raise ConfigError(f"{self.kind} code {code} is taken")
        self._entries[name] = Entry(name, label, code, description)
        if default or self._default is None:
            self._default = name
        return code

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._entries)

    @property
    def default(self) -> str:
        assert self._default is not None, f"no {self.kind} registered"
        return self._default

    def labels(self) -> dict[str, str]:
        """``{name: label}``, in order: a dropdown's options."""
        return {e.name: e.label for e in self._entries.values()}

    def check(self, value: object, what: str | None = None) -> str:
        """``value`` if it is a registered name; else ``ConfigError`` naming the choices."""
        if not isinstance(value, str) or value not in self._entries:
            raise ConfigError(
                f"{what or self.kind} must be one of {list(self._entries)}, got {value!r}"
            )
        return value

    def code(self, name: str) -> int:
        """The compiled code of ``name`` (checked)."""
        return self._entries[self.check(name)].code

    def name(self, code: int) -> str:
        """The name whose code is ``code``."""
        for e in self._entries.values():
            if e.code == code:
                return e.name
        raise ConfigError(f"no {self.kind} has the code {code!r}")

    def entry(self, name: str) -> Entry:
        return self._entries[self.check(name)]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __getitem__(self, index: int) -> str:
        """The ``index``-th name, in the order registered (a registry reads as the tuple of
        its names: ``list(REG)``, ``REG[0]``, ``rng.choice(REG)``)."""
        return self.names[index]

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}: {', '.join(self._entries)})"
