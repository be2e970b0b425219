"""The plant's geoms as trimesh meshes, for what viser's primitives and mjviser do not make:
the command's ghost (the slave's tool, faint) and the 3-D scene a researcher exports
(``scene_glb``: the instant's arms, furniture, walls and force arrows, as a glTF binary
for a paper or a slide).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import cast, overload

import mujoco
import numpy as np
import trimesh
from numpy.typing import ArrayLike

from teleop_core.math.euler_parameters import to_matrix

VISUAL = (0, 2)  # the geom groups drawn: the furniture and the arms (3: collision shapes)
ARROW_RADIUS = (0.006, 0.016, 0.035)  # m: shaft radius, head radius, head length (the app's)


@overload
def pose(position: ArrayLike, wxyz: ArrayLike) -> np.ndarray: ...
@overload
def pose(position: ArrayLike, *, matrix: ArrayLike) -> np.ndarray: ...
def pose(
    position: ArrayLike, wxyz: ArrayLike | None = None, matrix: ArrayLike | None = None
) -> np.ndarray:
    """A 4 x 4 transform from a position and Euler parameters (or a rotation matrix)."""
    T = np.eye(4)
    # (``wxyz`` is given when ``matrix`` is not: the overloads)
    rotation = to_matrix(cast("ArrayLike", wxyz)) if matrix is None else np.reshape(matrix, (3, 3))
    T[:3, :3] = rotation
    T[:3, 3] = position
    return T


def geom_mesh(model: mujoco.MjModel, g: int) -> trimesh.Trimesh | None:
    """Geom ``g`` in its own frame (a mesh, sphere, capsule, cylinder or box; None for
    another kind), coloured as the model colours it."""
    kinds, size = mujoco.mjtGeom, model.geom_size[g]
    kind = model.geom_type[g]
    if kind == kinds.mjGEOM_MESH:
        k = model.geom_dataid[g]
        v, f = model.mesh_vertadr[k], model.mesh_faceadr[k]
        mesh = trimesh.Trimesh(
            model.mesh_vert[v : v + model.mesh_vertnum[k]],
            model.mesh_face[f : f + model.mesh_facenum[k]],
            process=False,
        )
    elif kind == kinds.mjGEOM_SPHERE:
        mesh = trimesh.creation.icosphere(subdivisions=2, radius=size[0])
    elif kind == kinds.mjGEOM_CAPSULE:
        mesh = trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[24, 12])
    elif kind == kinds.mjGEOM_CYLINDER:
        mesh = trimesh.creation.cylinder(radius=size[0], height=2 * size[1], sections=32)
    elif kind == kinds.mjGEOM_BOX:
        mesh = trimesh.creation.box(extents=2 * size)
    else:
        return None
    visual = cast(trimesh.visual.ColorVisuals, mesh.visual)  # (a new mesh's: colours)
    visual.vertex_colors = np.round(255 * model.geom_rgba[g]).astype(np.uint8)  # (not
    # face colours: trimesh turns those into vertex colours with SciPy, which is not needed)
    return mesh


def body_mesh(model: mujoco.MjModel, body: int, frame: np.ndarray | None = None) -> trimesh.Trimesh:
    """The drawn geoms of ``body`` as one mesh, in the body's frame, or in ``frame`` (a 4 x 4
    transform from it to the body's)."""
    parts = []
    for g in range(model.ngeom):
        mesh = geom_mesh(model, g) if model.geom_bodyid[g] == body else None
        if mesh is not None and model.geom_group[g] in VISUAL:
            to = pose(model.geom_pos[g], model.geom_quat[g])
            mesh.apply_transform(to if frame is None else frame @ to)
            parts.append(mesh)
    return cast(trimesh.Trimesh, trimesh.util.concatenate(parts))  # (a list of meshes: one)


def arrow_mesh(start: ArrayLike, end: ArrayLike, color: Sequence[int]) -> trimesh.Trimesh | None:
    """An arrow from ``start`` to ``end`` (m, world): a shaft and a cone, as the app draws."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    length = float(np.linalg.norm(end - start))
    if length < 1e-6:
        return None
    shaft_r, head_r, head_l = ARROW_RADIUS
    head_l = min(head_l, 0.5 * length)
    shaft = trimesh.creation.cylinder(radius=shaft_r, height=length - head_l, sections=16)
    shaft.apply_translation([0.0, 0.0, 0.5 * (length - head_l)])
    head = trimesh.creation.cone(radius=head_r, height=head_l, sections=16)
    head.apply_translation([0.0, 0.0, length - head_l])
    arrow = cast(trimesh.Trimesh, trimesh.util.concatenate([shaft, head]))  # (two meshes: one)
    arrow.apply_transform(trimesh.geometry.align_vectors([0, 0, 1], (end - start) / length))
    arrow.apply_translation(start)
    cast(trimesh.visual.ColorVisuals, arrow.visual).vertex_colors = (*color, 255)
    return arrow


def scene_glb(
    model: mujoco.MjModel,
    poses: Sequence[np.ndarray],
    walls: Iterable[tuple[str, ArrayLike, ArrayLike, ArrayLike, Sequence[int]]] = (),
    arrows: Iterable[tuple[str, ArrayLike, ArrayLike, Sequence[int]]] = (),
) -> bytes:
    """One instant as a glTF binary: every drawn geom in the bodies' ``poses``
    (``Teleoperator.latest()``'s positions and rotation matrices), each wall a box
    ``(name, centre, wxyz, dimensions, rgba)`` and each force an arrow ``(name, start,
    end, rgb)`` (world, m). A node per body, wall and arrow, named."""
    xpos, xmat = poses[0], np.reshape(poses[1], (-1, 3, 3))
    scene = trimesh.Scene()
    for b in range(model.nbody):
        if not any(
            model.geom_bodyid[g] == b
            and model.geom_group[g] in VISUAL
            and geom_mesh(model, g) is not None
            for g in range(model.ngeom)
        ):
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
        scene.add_geometry(
            body_mesh(model, b),
            geom_name="furniture" if b == 0 else name,
            transform=pose(xpos[b], matrix=xmat[b]),
        )
    for name, center, wxyz, dimensions, rgba in walls:
        box = trimesh.creation.box(extents=dimensions)
        box.visual.vertex_colors = rgba
        scene.add_geometry(box, geom_name=name, transform=pose(center, wxyz))
    for name, start, end, rgb in arrows:
        arrow = arrow_mesh(start, end, rgb)
        if arrow is not None:
            scene.add_geometry(arrow, geom_name=name)
    return scene.export(file_type="glb")


__all__ = ["arrow_mesh", "body_mesh", "geom_mesh", "pose", "scene_glb"]
