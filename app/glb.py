"""This instant of a session as a glTF binary (the Scene file folder's export): the arms,
the furniture, the walls and the force arrows, as the app draws them."""

from __future__ import annotations

import numpy as np

from app.meshes import scene_glb
from app.tab_view import COLORS as ARROW_COLORS
from app.walls_panel import COLORS as WALL_COLORS
from app.walls_panel import drawn_box
from teleop_core import Teleoperator

__all__ = ["instant_glb"]


def instant_glb(tele: Teleoperator, drawn: dict[str, np.ndarray]) -> bytes:
    """``tele``'s latest instant as a glTF binary (``scene_glb``): both arms in their pose,
    the furniture, the walls as the app draws them, and the force arrows ``drawn``
    (kind -> (N, 2, 3) start and end points, as a tab draws them)."""
    _, poses = tele.latest()
    walls = []
    for wall_id, wall in tele.walls.items():
        center, dimensions = drawn_box(wall)
        alpha = 150 if wall.kind == "environment" else 90
        walls.append(
            (
                f"wall {wall_id} ({wall.kind})",
                center,
                wall.wxyz,
                dimensions,
                (*WALL_COLORS[wall.kind], alpha),
            )
        )
    arrows = [
        (f"{kind} {i}", a[0], a[1], ARROW_COLORS[kind])
        for kind, points in drawn.items()
        for i, a in enumerate(points)
    ]
    return scene_glb(tele.plant.model, poses, walls, arrows)
