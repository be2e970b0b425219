"""What each browser tab draws its own way: its camera, the force arrows, their length,
the outline.

A visitor who lengthens the arrows or shows the master's workspace does so for their
own tab only. Each connection gets a ``TabView``: its own ``ViewState``, its own View
controls (``client.gui``, inside the shared View folder) and its own scene nodes for
the arrows and the outline (``client.scene``: viser draws them for that tab only). The
forces come from one snapshot per frame, the same for every tab; only their drawing
differs. Each tab's Camera buttons frame, for that tab's own window (``Scene.view``),
the operator's site, the remote site or both, or go back to the start view.
"""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
from numpy.typing import ArrayLike

from app import controls as c
from app.callbacks import WriteBack
from app.controls import ViewState
from teleop_core import State

# ``Callbacks.input``: a control's callback from ``apply(value)`` and its write-back
OnInput = Callable[[Callable[[Any], Any], WriteBack], Callable[[Any], None]]
Frame = Callable[[viser.ClientHandle, str], None]  # frame(client, view): ``Scene.view``

MIN_ARROW = 0.005  # m: arrows shorter than this on screen are hidden
LINEAR_UP_TO = 5.0  # N: an arrow's length grows as the force up to this, then as its log
LABELLED = 4  # arrows of each kind with their value written beside them
ENDING_AT = ("contact",)  # arrows drawn to their point, not from it
CAMERA = {
    "Operator's site": "operator",
    "Remote site": "remote",
    "Both": "both",
    "Start view": "start",
}  # the View buttons: Scene.view's views
# no gizmo axis's red, green or blue: what the operator feels (at the handle), the hand's
# pull on it, the walls' push on the slave, an artificial wall's on the command
COLORS = {
    "reflected": (245, 130, 20),
    "hand": (0, 150, 150),
    "contact": (190, 160, 0),
    "artificial": (150, 60, 220),
}
MEANING = {
    "reflected": "felt by the operator (reflected)",
    "hand": "the hand's pull on the master",
    "contact": "a wall's push on the slave",
    "artificial": "an artificial wall's push on the command",
}
LEGEND = (
    "<div style='font-size: 0.85em; line-height: 1.5em'>"
    + "<br>".join(
        f"<span style='color: rgb{COLORS[k]}'>&#9632;</span> {MEANING[k]}" for k in COLORS
    )
    + f"<br>Arrows grow as the force up to {LINEAR_UP_TO:g} N, then as its logarithm.</div>"
)


def forces(s: State, clearance: dict) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The snapshot's forces to draw: name -> (where each arrow starts, or for a contact
    ends (N, 3), forces (N, 3) in N). No arrow is drawn inside what it acts on: the
    handle's start ``clearance["handle"]`` m from its point along the force; a wall's
    push on the slave ends at the slave's surface, coming out of the wall
    (``ENDING_AT``)."""

    def pairs(
        points: ArrayLike, values: ArrayLike, away: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        points, values = np.reshape(points, (-1, 3)), np.reshape(values, (-1, 3))
        return points + away * _unit(values), values

    handle, art = s.master.tool_position, s.artificial_contacts
    return {
        "reflected": pairs(handle, s.reflected_wrench[:3], clearance["handle"]),
        "hand": pairs(handle, s.hand_wrench[:3], clearance["handle"]),
        "contact": pairs([p.point for p in s.contacts], [p.force for p in s.contacts]),
        "artificial": pairs([p.point for p in art], [p.force for p in art]),
    }


def _unit(values: np.ndarray) -> np.ndarray:
    size = np.linalg.norm(values, axis=1, keepdims=True)
    return np.divide(values, size, out=np.zeros_like(values), where=size > 0)


def arrow_lengths(size: np.ndarray, mm_per_N: float) -> np.ndarray:
    """m: ``mm_per_N`` per newton up to ``LINEAR_UP_TO``, then growing with the logarithm
    of the force (the same slope there): 5 N 50 mm, 9 N 79 mm, 180 N 229 mm at 10 mm/N."""
    k, f0 = mm_per_N * 1e-3, LINEAR_UP_TO
    return np.where(size <= f0, k * size, k * f0 * (1.0 + np.log(np.maximum(size, f0) / f0)))


def arrows(
    points: np.ndarray, values: np.ndarray, mm_per_N: float, ending: bool = False
) -> np.ndarray:
    """Arrows (N, 2, 3) along each force (``arrow_lengths``), from each point, or ``ending``
    at it; short ones dropped."""
    length = arrow_lengths(np.linalg.norm(values, axis=1), mm_per_N)
    keep = length >= MIN_ARROW
    along = length[keep, None] * _unit(values[keep])
    start = points[keep] - along if ending else points[keep]
    return np.stack([start, start + along], axis=1)


class TabView:
    """One connection's view settings, its View controls and its arrow and outline nodes."""

    def __init__(
        self,
        client: viser.ClientHandle,
        folder: viser.GuiFolderHandle,
        outline: np.ndarray,
        on_input: OnInput,
        frame: Frame | None = None,
    ) -> None:
        self.client = client
        self.state = ViewState()
        self.counts: dict[str, int] = {}
        self._arrows: dict[str, viser.ArrowsHandle] = {}
        self._labels: dict[str, list] = {}  # each kind's value labels, and their texts
        self.drawn: dict[str, np.ndarray] = {}  # each kind's arrows (N, 2, 3) as last drawn
        self._lock = threading.Lock()  # the render thread and this tab's callbacks
        gui = client.gui
        with folder:
            self.camera = gui.add_button_group("Camera", tuple(CAMERA))
            self.arrow_scale = gui.add_slider(
                "Arrow length (mm per N)",
                *c.RANGES["arrow_mm_per_N"],
                1.0,
                self.state.arrow_mm_per_N,
            )
            self.show_outline = gui.add_checkbox(
                "Show the master's workspace at the slave", self.state.show_outline
            )
            self.legend = gui.add_html(LEGEND)
        self.arrow_scale.on_update(on_input(self.set_arrow_scale, self.show_in_force))
        self.show_outline.on_update(on_input(self.set_outline, self.show_in_force))
        self.outline = client.scene.add_line_segments(
            "/workspace", outline, (120, 120, 140), thickness=0.003, visible=False
        )
        for name in COLORS:
            self._set_arrows(name, np.zeros((0, 2, 3)))
            self._labels[name] = [
                [
                    client.scene.add_label(
                        f"/force_values/{name}/{i}", "", visible=False, anchor="bottom-left"
                    ),
                    "",
                ]
                for i in range(LABELLED)
            ]
        if frame is not None:  # frame(client, view): Scene.view
            self.camera.on_click(lambda event: frame(client, CAMERA[event.target.value]))

    def set_arrow_scale(self, value: Any) -> None:
        self.state.arrow_mm_per_N = c.number(value, "arrow_mm_per_N")

    def set_outline(self, value: Any) -> None:
        self.state.show_outline = c.flag(value, "show the workspace")
        self.outline.visible = self.state.show_outline

    def show_in_force(self, only: Any = None) -> None:
        """Write this tab's settings into its controls, or ``only`` that one."""
        c.show_in_force(
            [
                (self.arrow_scale, float(self.state.arrow_mm_per_N)),
                (self.show_outline, bool(self.state.show_outline)),
            ],
            only,
        )

    def draw(self, frame_forces: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
        """Move this tab's arrows to ``forces(snapshot)`` at its own length."""
        mm_per_N = self.state.arrow_mm_per_N
        with self._lock:
            for name, (origins, values) in frame_forces.items():
                drawn = arrows(origins, values, mm_per_N, ending=name in ENDING_AT)
                self.drawn[name] = drawn
                self._set_arrows(name, drawn)
                self._set_labels(name, drawn, values)

    def _set_labels(self, name: str, drawn: np.ndarray, values: np.ndarray) -> None:
        """Each drawn arrow's force in newtons beside its tail (the first ``LABELLED``)."""
        sizes = np.linalg.norm(values, axis=1)
        sizes = sizes[arrow_lengths(sizes, self.state.arrow_mm_per_N) >= MIN_ARROW]
        for i, entry in enumerate(self._labels[name]):
            label, text = entry
            if i >= len(drawn):
                if label.visible:
                    label.visible = False
                continue
            shown = f"{sizes[i]:.1f} N"
            if shown != text:
                label.text, entry[1] = shown, shown
            label.position = drawn[i, 0]
            if not label.visible:
                label.visible = True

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
            f"/forces/{name}",
            shown.astype(np.float32),
            COLORS[name],
            shaft_radius=0.006,
            head_radius=0.016,
            head_length=0.035,
            visible=bool(n),
        )
        self.counts[name] = n


class TabViews:
    """The ``TabView`` of every connected tab, made on connect and dropped on disconnect."""

    def __init__(
        self,
        server: viser.ViserServer,
        folder: viser.GuiFolderHandle,
        outline: Callable[[], np.ndarray],
        on_input: OnInput,
        frame: Frame | None = None,
        clearance: dict | None = None,
    ) -> None:
        self._server, self._folder, self._outline, self._on_input = (
            server,
            folder,
            outline,
            on_input,
        )
        self._frame = frame
        self._clearance = clearance or {"handle": 0.0}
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

    def draw(self, s: State) -> None:
        """Every tab's arrows for snapshot ``s``. One tab's failure does not keep the others
        from being drawn; the first is raised once all are done."""
        frame_forces, failed = forces(s, self._clearance), None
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


__all__ = [
    "CAMERA",
    "COLORS",
    "LEGEND",
    "MIN_ARROW",
    "TabView",
    "TabViews",
    "arrow_lengths",
    "arrows",
    "forces",
]
