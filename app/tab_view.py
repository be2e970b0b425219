"""What each browser tab draws its own way: its camera, the force arrows, their length,
the outline.

A visitor who lengthens the arrows or shows the master's workspace does so for their
own tab only. Each connection gets a ``TabView``: its own ``ViewState``, its own View
controls (``client.gui``, inside the shared View folder) and its own scene nodes for
the arrows and the outline (``client.scene``: viser draws them for that tab only). The
forces come from one snapshot per frame, the same for every tab; only their drawing
differs. Each tab's camera starts framed for its own window (``Scene.view``), and its
View buttons frame the operator's site, the remote site or both, or go back to the start.
"""

from __future__ import annotations

import contextlib
import threading

import numpy as np
import viser

from app import controls as c
from app.controls import ViewState

MIN_ARROW = 0.005  # m: arrows shorter than this on screen are hidden
CAMERA = {"Operator's site": "operator", "Remote site": "remote", "Both": "both",
          "Start view": "start"}  # the View buttons: Scene.view's views  # fmt: skip
COLORS = {
    "reflected": (220, 40, 40),
    "hand": (40, 110, 230),
    "contact": (240, 150, 20),
    "artificial": (150, 60, 220),
}


def forces(s) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The snapshot's forces to draw: name -> (points of application (N, 3), forces (N, 3) in N)."""

    def pairs(points, values) -> tuple[np.ndarray, np.ndarray]:
        return np.reshape(points, (-1, 3)), np.reshape(values, (-1, 3))

    handle = s.master.tool_position
    art = s.artificial_contacts
    return {
        "reflected": pairs(handle, s.reflected_wrench[:3]),
        "hand": pairs(handle, s.hand_wrench[:3]),
        "contact": pairs([p.point for p in s.contacts], [p.force for p in s.contacts]),
        "artificial": pairs([p.point for p in art], [p.force for p in art]),
    }


def arrows(origins: np.ndarray, values: np.ndarray, mm_per_N: float) -> np.ndarray:
    """Arrows (N, 2, 3) from each origin along its force at ``mm_per_N``; short ones dropped."""
    ends = values * (mm_per_N * 1e-3)
    keep = np.linalg.norm(ends, axis=1) >= MIN_ARROW
    return np.stack([origins[keep], origins[keep] + ends[keep]], axis=1)


class TabView:
    """One connection's view settings, its View controls and its arrow and outline nodes."""

    def __init__(self, client: viser.ClientHandle, folder, outline: np.ndarray, on_input,
                 frame=None):  # fmt: skip
        self.client = client
        self.state = ViewState()
        self.counts: dict[str, int] = {}
        self._arrows: dict[str, viser.ArrowsHandle] = {}
        self._lock = threading.Lock()  # the render thread and this tab's callbacks
        gui = client.gui
        with folder:
            self.camera = gui.add_button_group("Camera", tuple(CAMERA))
            self.arrow_scale = gui.add_slider("Arrow length (mm per N)", *c.RANGES["arrow_mm_per_N"],
                                              1.0, self.state.arrow_mm_per_N)  # fmt: skip
            self.show_outline = gui.add_checkbox("Show the master's workspace at the slave",
                                                 self.state.show_outline)  # fmt: skip
        self.arrow_scale.on_update(on_input(self.set_arrow_scale, self.show_in_force))
        self.show_outline.on_update(on_input(self.set_outline, self.show_in_force))
        self.outline = client.scene.add_line_segments(
            "/workspace", outline, (120, 120, 140), thickness=0.003, visible=False
        )
        for name in COLORS:
            self._set_arrows(name, np.zeros((0, 2, 3)))
        if frame is not None:  # frame(client, view): Scene.view
            self.camera.on_click(lambda event: frame(client, CAMERA[event.target.value]))

    def set_arrow_scale(self, value) -> None:
        self.state.arrow_mm_per_N = c.number(value, "arrow_mm_per_N")

    def set_outline(self, value) -> None:
        self.state.show_outline = c.flag(value, "show the workspace")
        self.outline.visible = self.state.show_outline

    def show_in_force(self, only=None) -> None:
        """Write this tab's settings into its controls, or ``only`` that one."""
        c.show_in_force([(self.arrow_scale, float(self.state.arrow_mm_per_N)),
                         (self.show_outline, bool(self.state.show_outline))], only)  # fmt: skip

    def draw(self, frame_forces: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
        """Move this tab's arrows to ``forces(snapshot)`` at its own length."""
        mm_per_N = self.state.arrow_mm_per_N
        with self._lock:
            for name, (origins, values) in frame_forces.items():
                self._set_arrows(name, arrows(origins, values, mm_per_N))

    def _set_arrows(self, name: str, points: np.ndarray) -> None:
        """Show arrows (N, 2, 3); a new node only when N changes."""
        n = len(points)
        handle = self._arrows.get(name)
        if handle is not None and self.counts.get(name) == n:
            if n:
                handle.points = points.astype(np.float32)
            return
        if handle is not None:
            handle.remove()
        shown = points if n else np.zeros((1, 2, 3)) + [[[0, 0, 0], [0, 0, 1e-6]]]
        self._arrows[name] = self.client.scene.add_arrows(
            f"/forces/{name}", shown.astype(np.float32), COLORS[name], shaft_radius=0.006,
            head_radius=0.016, head_length=0.035, visible=bool(n),
        )  # fmt: skip
        self.counts[name] = n


class TabViews:
    """The ``TabView`` of every connected tab, made on connect and dropped on disconnect."""

    def __init__(self, server: viser.ViserServer, folder, outline, on_input, frame=None):
        self._server, self._folder, self._outline, self._on_input = server, folder, outline, on_input
        self._frame = frame
        self._views: dict[int, TabView] = {}
        self._lock = threading.Lock()
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    def _connect(self, client: viser.ClientHandle) -> None:
        view = TabView(client, self._folder, self._outline(), self._on_input, self._frame)
        with self._lock:
            self._views[client.client_id] = view

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            self._views.pop(client.client_id, None)

    def __getitem__(self, client_id: int) -> TabView:
        with self._lock:
            return self._views[client_id]

    def all(self) -> list[TabView]:
        with self._lock:
            return list(self._views.values())

    def draw(self, s) -> None:
        """Every tab's arrows for snapshot ``s``. One tab's failure does not keep the others
        from being drawn; the first is raised once all are done."""
        frame_forces, failed = forces(s), None
        for view in self.all():
            try:
                view.draw(frame_forces)
            except Exception as err:  # noqa: BLE001 - raised below, after the other tabs
                failed = failed or err
        if failed is not None:
            raise failed

    def move_outline(self) -> None:
        """The outline has moved (a new position scale): move it in every tab."""
        points = self._outline()
        for view in self.all():
            with contextlib.suppress(Exception):
                view.outline.points = points


__all__ = ["CAMERA", "COLORS", "MIN_ARROW", "TabView", "TabViews", "arrows", "forces"]
