"""The hand's target: the gizmo a visitor drags, kept inside the master's reach, and a
preset's sweep of it (the target turned about y over some seconds, a step each frame).

The gizmo is the scene's (``Scene.gizmo``); its callback is here. A drag is checked
(``app.controls``), clamped to the master's reach (``Scene.clamp_target``) and commanded
(``Teleoperator.set_hand_target``); the gizmo is put back where the target is when the
drag was clamped, normalised or refused. Any drag, reset or resume ends a sweep.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from app import controls as c
from app.callbacks import Callbacks
from app.scene import Scene
from teleop_core import Teleoperator
from teleop_core.math import euler_parameters as ep


def quat_y(degrees: float) -> np.ndarray:
    """Unit Euler parameters (wxyz) of a turn of ``degrees`` about y."""
    half = np.radians(degrees) / 2
    return np.array([np.cos(half), 0.0, np.sin(half), 0.0])


class HandTarget:
    """The gizmo's callback, the target's moves and a preset's sweep.

    ``home`` is the Teleoperator's state at the start (``Teleoperator.state``): where
    ``home()`` puts the target back."""

    def __init__(self, tele: Teleoperator, scene: Scene, home: Any, callbacks: Callbacks):
        self._tele, self._scene, self._home, self._callbacks = tele, scene, home, callbacks
        self._sweep: tuple[float, np.ndarray, np.ndarray, float, float] | None = None
        self.gizmo = scene.gizmo
        self.gizmo.on_update(self._on_gizmo)

    def _on_gizmo(self, event: Any) -> None:
        self._sweep = None
        target = event.target
        try:
            p = self._scene.clamp_target(c.numbers(tuple(target.position), "position", 3))
            q = c.unit_wxyz(target.wxyz)
            self._tele.set_hand_target(p, q)
        except Exception as err:  # noqa: BLE001
            self._callbacks.refused(event, "Not applied", err)
            self.show()
            return
        if not (np.allclose(p, target.position) and np.allclose(q, target.wxyz)):
            self.gizmo.position, self.gizmo.wxyz = p, q  # clamped or normalised: show it

    def show(self) -> None:
        """Put the gizmo where the hand's target is (unless it is there already)."""
        s = self._tele.state
        p, q = s.hand_target_position, s.hand_target_wxyz
        g_p, g_q = np.asarray(self.gizmo.position), np.asarray(self.gizmo.wxyz)
        if not (np.allclose(g_p, p) and (np.allclose(g_q, q) or np.allclose(g_q, -q))):
            self.gizmo.position, self.gizmo.wxyz = p, q

    def set(self, position: Any, wxyz: Any) -> None:
        """Move the target (clamped to the master's reach) and the gizmo together."""
        self._tele.set_hand_target(self._scene.clamp_target(position), wxyz)
        self.show()

    def home(self) -> None:
        """The target back where it started; no sweep."""
        self._sweep = None
        self.set(self._home.hand_target_position, self._home.hand_target_wxyz)

    def sweep(self, position: np.ndarray, wxyz: np.ndarray, pitch: float, seconds: float) -> None:
        """From now, turn the target at ``position`` from ``wxyz`` by ``pitch`` degrees about
        y in ``seconds`` s (``step`` moves it each frame)."""
        self._sweep = (time.perf_counter(), position, wxyz, pitch, seconds)

    def stop(self) -> None:
        """End a sweep where it is."""
        self._sweep = None

    def step(self) -> None:
        """A sweep's move for this instant (a frame's): nothing if none runs."""
        if self._sweep is None:
            return
        start, position, wxyz, pitch, seconds = self._sweep
        fraction = min(1.0, (time.perf_counter() - start) / seconds)
        self._tele.set_hand_target(position, ep.multiply(quat_y(pitch * fraction), wxyz))
        if fraction >= 1.0:
            self._sweep = None


__all__ = ["HandTarget", "quat_y"]
