"""The Control tab's Presets and Scene file folders: a preset applied from a fresh reset;
the session downloaded as a scene file, one loaded (all or nothing), and the instant
exported as a 3-D scene (``.glb``).

A mixin of ``TeleopApp``, as ``ControlPanel`` is (it uses the app's ``tele``,
``server``, ``tabs``, ``_home``, ``_script``, ``preset_note``, ``_loop_held``,
``_restart``, ``set_hand_target``, ``_sync_controls`` and its callbacks ``_input``,
``_notify`` and ``_refused``); ``ControlPanel`` builds the folders in their places.
"""

from __future__ import annotations

import json
import time

from viser._gui_handles import UploadedFile

from app import controls as c
from app.glb import instant_glb
from app.presets import PRESETS, preset
from teleop_core.errors import ConfigError
from teleop_core.record.scene_file import MAX_BYTES, apply_scene, parse_scene, scene_to_json


class SceneFiles:
    def _build_presets_folder(self, gui, act) -> None:
        with gui.add_folder("Presets"):
            self.preset = gui.add_dropdown("Preset", PRESETS, initial_value=PRESETS[0])
            self.preset.on_update(
                self._input(lambda v: setattr(self, "preset_name", c.choice(v, "preset", PRESETS)))
            )
            gui.add_button("Apply preset").on_click(
                act(lambda _: self._apply_preset(self.preset_name))
            )
            self.preset_note = gui.add_markdown("")

    def _build_scene_file_folder(self, gui, act) -> None:
        with gui.add_folder("Scene file"):
            gui.add_button("Download scene (JSON)").on_click(act(self._download_scene))
            gui.add_button("Export 3-D scene (.glb)").on_click(act(self._export_glb))
            self.upload = gui.add_upload_button("Load scene (JSON)", mime_type="application/json")
            self.upload.on_upload(act(self._load_scene_upload))

    def _apply_scene(self, scene) -> None:
        """``apply_scene``, all or nothing: if it fails part-way, the scene before is restored."""
        before = scene_to_json(self.tele)
        try:
            apply_scene(self.tele, scene)
        except Exception:
            if scene_to_json(self.tele) != before:
                apply_scene(self.tele, parse_scene(before, max_walls=self.tele.plant.max_walls))
            raise
        finally:
            self._sync_controls()

    def _apply_preset(self, name: str, event=None) -> None:
        p = preset(name, self._home.slave.tool_position, self.tele.defaults)
        scene = parse_scene(json.dumps(p.scene))
        home = self._home
        start_wxyz = home.hand_target_wxyz
        with self._loop_held(resume=True):
            self.tele.reset()
            self._apply_scene(scene)
            self._restart()
            self.set_hand_target(home.hand_target_position + p.target, start_wxyz)
        if p.sweep > 0:
            self._script = (
                time.perf_counter(),
                home.hand_target_position + p.target,
                start_wxyz,
                p.pitch,
                p.sweep,
            )
        self.preset_note.content = p.note

    def _download_scene(self, event) -> None:
        content = scene_to_json(self.tele).encode()
        target = event.client if event.client is not None else self.server
        target.send_file_download("teleop_scene.json", content, save_immediately=True)

    def _export_glb(self, event) -> None:
        """This instant as a glTF binary (``app.glb.instant_glb``), its arrows as the tab
        that asked draws them."""
        client = event.client
        view = self.tabs[client.client_id] if client is not None else None
        content = instant_glb(self.tele, view.drawn if view is not None else {})
        (client or self.server).send_file_download(
            "teleop_instant.glb", content, save_immediately=True
        )

    def _load_scene_upload(self, event) -> None:
        uploaded = event.target.value
        if not isinstance(uploaded, UploadedFile) or not isinstance(uploaded.content, bytes):
            raise ConfigError("the upload is not a file")
        self.load_scene_bytes(uploaded.content, event)

    def load_scene_bytes(self, content: bytes, event=None) -> bool:
        """Parse and apply a scene file; a bad one is refused with a message, changing nothing."""
        if len(content) > MAX_BYTES:
            self._notify(
                event, "Scene not loaded", f"file of {len(content)} bytes is over the limit"
            )
            return False
        try:
            scene = parse_scene(content, max_walls=self.tele.plant.max_walls)
            if scene.arms is not None and tuple(scene.arms) != self.tele.arms:
                self._load_with_arms(scene, content, event)  # switches, then loads
                return True
            with self._loop_held(resume=False):
                self._apply_scene(scene)
        except Exception as err:  # noqa: BLE001 - any failure leaves the scene as it was
            self._refused(event, "Scene not loaded", err)
            return False
        self._notify(event, "Scene loaded", f"{len(scene.walls or ())} walls", error=False)
        return True


__all__ = ["SceneFiles"]
