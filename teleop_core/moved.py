"""The modules that moved when the package was put in layers (release 0.2), found by their
old names for one release, with a ``DeprecationWarning`` that gives the new one.

``import teleop_core.teleoperator`` and ``python -m teleop_core.bench`` keep working:
``install()`` (called by ``teleop_core/__init__.py``) puts a finder at the end of
``sys.meta_path`` that answers for the old names only, with the module under its new name
(the same module object, so classes and their ``isinstance`` stay one), or, for
``python -m``, that module's code run as ``__main__``. The next release drops this module.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from types import CodeType, ModuleType

__all__ = ["MOVED", "install"]

MOVED = {  # the old module (under teleop_core) -> the new one
    "compiled": "compiled",
    "checks": "checks",
    "euler_parameters": "math.euler_parameters",
    "euler_angles": "math.euler_angles",
    "dh": "math.dh",
    "jacobians": "math.jacobians",
    "mapping": "math.mapping",
    "gravity": "arms.gravity",
    "arm": "arms.arm",
    "arm_figures": "arms.figures",
    "plant": "arms.plant",
    "limits": "arms.limits",
    "controller": "law.controller",
    "composed": "law.composed",
    "reach": "law.reach",
    "fixtures": "law.fixtures",
    "walls": "law.walls",
    "contact": "law.contact",
    "lyapunov": "law.lyapunov",
    "gains": "law.gains",
    "tdpa": "channel.tdpa",
    "wave": "channel.wave",
    "layout": "kernel.layout",
    "tick": "kernel.tick",
    "run": "kernel.run",
    "mjc": "kernel.mjc",
    "sensing": "kernel.sensing",
    "parameters": "kernel.parameters",
    "evaluation": "kernel.evaluation",
    "world": "kernel.world",
    "safety": "kernel.safety",
    "recording": "record.recording",
    "scene_file": "record.scene_file",
    "replay": "record.replay",
    "export": "record.export",
    "teleoperator": "loop.teleoperator",
    "loop_arms": "loop.pair",
    "loop_commands": "loop.commands",
    "loop_recording": "loop.journal",
    "loop_snapshot": "loop.snapshot",
    "loop_stepping": "loop.stepping",
    "loop_walls": "loop.walls",
    "loop_workspace": "loop.workspace",
    "owner": "loop.owner",
    "state": "loop.state",
    "study": "studies.runner",
    "stability": "studies.stability",
    "stability_plot": "studies.stability_plot",
    "sampled_bound": "studies.sampled_bound",
    "zwidth": "studies.zwidth",
    "transparency": "studies.transparency",
    "delay_study": "studies.delay",
    "pair_study": "studies.pairs",
    "soak": "studies.soak",
    "bench": "studies.bench",
    "bench_checks": "studies.bench_checks",
    "compare": "studies.compare",
}
# Not here: ``teleop_core.arms`` and ``teleop_core.channel`` were modules and are now the
# packages of their layers; their public names (``arms.available()``, ``resolve``,
# ``pair``, ``scene``, ``reach_scale``, ``check_pair``; ``channel.Channel``,
# ``ChannelFigures``, ``SCHEMES``, ``transmit``, ``advance``, ``channel_settings``) are
# gathered in the packages' ``__init__``. ``arms.redundancy`` moved up a layer, to
# ``law.modes.redundancy``, and has no alias (CHANGELOG).


class _Moved(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``teleop_core.<old>`` as the module it moved to (the module docstring)."""

    def find_spec(
        self, fullname: str, path: object = None, target: object = None
    ) -> importlib.machinery.ModuleSpec | None:
        package, _, old = fullname.rpartition(".")
        if package != "teleop_core" or old not in MOVED or MOVED[old] == old:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        new = f"teleop_core.{MOVED[spec.name.rpartition('.')[2]]}"
        warnings.warn(
            f"{spec.name} moved to {new}; the old name goes in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        module = importlib.import_module(new)
        self._kept = module.__spec__  # importlib sets the alias's spec on it: put it back
        return module

    def exec_module(self, module: ModuleType) -> None:
        module.__spec__ = self._kept

    def get_code(self, fullname: str) -> CodeType | None:
        """The new module's code, for ``python -m teleop_core.<old>``."""
        new = f"teleop_core.{MOVED[fullname.rpartition('.')[2]]}"
        # (a DeprecationWarning raised here, inside runpy, would not be shown)
        print(
            f"note: python -m {fullname} moved to python -m {new} (the old name goes in "
            "the next release)",
            file=sys.stderr,
        )
        spec = importlib.util.find_spec(new)
        assert spec is not None and isinstance(spec.loader, importlib.abc.InspectLoader)
        return spec.loader.get_code(new)


_FINDER = _Moved()


def install() -> None:
    """Let the old module names be found (once; at the end of ``sys.meta_path``)."""
    if _FINDER not in sys.meta_path:
        sys.meta_path.append(_FINDER)
