"""The Control tab's Presets and Scene file folders: a preset applied from a fresh reset;
the session downloaded as a scene file, one loaded (all or nothing), and the instant
exported as a 3-D scene (``.glb``).

``ControlPanel`` makes both in their places and gives them its ``loop_held`` (the loop
held while the simulation changes), ``restart`` (no sweep, the clutch off, the gizmo on
the target) and ``apply_scene`` (all or nothing, then every control shows what is in
force); the Scene file folder also gets the Arms folder's ``load_with_arms``, for a file
made for other arms.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import Any

import viser
from viser import UploadedFile

from app import controls as c
from app.callbacks import Callbacks
from app.glb import instant_glb
from app.hand import HandTarget
from app.presets import PRESETS, preset
from app.tab_view import TabViews
from teleop_core import State, Teleoperator
from teleop_core.errors import ConfigError
from teleop_core.record.scene_file import MAX_BYTES, parse_scene, scene_to_json

LoopHeld = Callable[[bool], AbstractContextManager[None]]  # loop_held(resume)


class PresetsPanel:
    """The Presets folder: the preset chosen, Apply preset, and the preset's note."""

    def __init__(
        self,
        gui: Any,
        tele: Teleoperator,
        hand: HandTarget,
        callbacks: Callbacks,
        home: State,
        loop_held: LoopHeld,
        restart: Callable[[], None],
        apply_scene: Callable[[Any], None],
    ):
        self._tele, self._hand, self._home = tele, hand, home
        self._loop_held, self._restart, self._apply_scene = loop_held, restart, apply_scene
        self.name = PRESETS[0]  # the preset chosen
        with gui.add_folder("Presets"):
            self.preset = gui.add_dropdown("Preset", PRESETS, initial_value=PRESETS[0])
            self.preset.on_update(callbacks.input(self._choose, self.show_in_force))
            gui.add_button("Apply preset").on_click(
                callbacks.action(lambda _: self.apply(self.name))
            )
            self.note = gui.add_markdown("")

    def _choose(self, value: Any) -> None:
        self.name = c.choice(value, "preset", PRESETS)

    def apply(self, name: str) -> None:
        """Preset ``name`` from a fresh reset (``app.presets``): its scene, its target, and
        its sweep if it has one; its note shown."""
        home = self._home
        p = preset(name, home.slave.tool_position, self._tele.defaults)
        scene = parse_scene(json.dumps(p.scene))
        start_wxyz = home.hand_target_wxyz
        with self._loop_held(True):
            self._tele.reset()
            self._apply_scene(scene)
            self._restart()
            self._hand.set(home.hand_target_position + p.target, start_wxyz)
        if p.sweep > 0:
            self._hand.sweep(home.hand_target_position + p.target, start_wxyz, p.pitch, p.sweep)
        self.note.content = p.note

    def in_force(self) -> list[tuple[Any, Any]]:
        """The dropdown with the preset chosen (``c.show_in_force``)."""
        return [(self.preset, self.name)]

    def show_in_force(self, only: Any = None) -> None:
        """Write the preset chosen into the dropdown."""
        c.show_in_force(self.in_force(), only)


class SceneFilePanel:
    """The Scene file folder: download, export as ``.glb``, load."""

    def __init__(
        self,
        server: viser.ViserServer,
        tele: Teleoperator,
        callbacks: Callbacks,
        tabs: TabViews,
        loop_held: LoopHeld,
        apply_scene: Callable[[Any], None],
        load_with_arms: Callable[[Any, bytes, Any], None],
    ):
        self._server, self._tele, self._callbacks, self._tabs = server, tele, callbacks, tabs
        self._loop_held, self._apply_scene = loop_held, apply_scene
        self._load_with_arms = load_with_arms
        gui, act = server.gui, callbacks.action
        with gui.add_folder("Scene file"):
            gui.add_button("Download scene (JSON)").on_click(act(self._download_scene))
            gui.add_button("Export 3-D scene (.glb)").on_click(act(self._export_glb))
            self.upload = gui.add_upload_button("Load scene (JSON)", mime_type="application/json")
            self.upload.on_upload(act(self._load_scene_upload))

    def _download_scene(self, event: Any) -> None:
        content = scene_to_json(self._tele).encode()
        target = event.client if event.client is not None else self._server
        target.send_file_download("teleop_scene.json", content, save_immediately=True)

    def _export_glb(self, event: Any) -> None:
        """This instant as a glTF binary (``app.glb.instant_glb``), its arrows as the tab
        that asked draws them."""
        client = event.client
        view = self._tabs[client.client_id] if client is not None else None
        content = instant_glb(self._tele, view.drawn if view is not None else {})
        (client or self._server).send_file_download(
            "teleop_instant.glb", content, save_immediately=True
        )

    def _load_scene_upload(self, event: Any) -> None:
        uploaded = event.target.value
        if not isinstance(uploaded, UploadedFile) or not isinstance(uploaded.content, bytes):
            raise ConfigError("the upload is not a file")
        self.load_bytes(uploaded.content, event)

    def load_bytes(self, content: bytes, event: Any = None) -> bool:
        """Parse and apply a scene file; a bad one is refused with a message, changing nothing."""
        notify = self._callbacks.notify
        if len(content) > MAX_BYTES:
            notify(event, "Scene not loaded", f"file of {len(content)} bytes is over the limit")
            return False
        try:
            scene = parse_scene(content, max_walls=self._tele.plant.max_walls)
            if scene.arms is not None and tuple(scene.arms) != self._tele.arms:
                self._load_with_arms(scene, content, event)  # switches, then loads
                return True
            with self._loop_held(False):
                self._apply_scene(scene)
        except Exception as err:  # noqa: BLE001 - any failure leaves the scene as it was
            self._callbacks.refused(event, "Scene not loaded", err)
            return False
        notify(event, "Scene loaded", f"{len(scene.walls or ())} walls", error=False)
        return True


__all__ = ["PresetsPanel", "SceneFilePanel"]
