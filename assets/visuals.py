"""The arms' and the furniture's visual meshes, made with trimesh from the JSON tables.

``python -m teleop_core.assets.build`` writes them (``mesh_files``) into ``assets/meshes/``
as binary STL (its ``--check`` compares them: ``same_stl``), and the MJCF draws each as a
visual geom (group 2). They are for drawing only: the
collision capsules the walls are checked against, and the mass properties, stay the
JSON's.

Every part is a solid of revolution (``revolve``) or a box, so each mesh is closed by
construction. In link ``j``'s body frame (joint ``j`` turns about its z axis through
its origin; ``segments`` gives the DH lengths ``d`` along z, then ``a`` along x):

- ``motor{j}``: the joint's housing, a chamfered drum about z with a hub at each end,
  sized by ``model.housing[j]`` (radius, half length, in link radii);
- ``link{j}``: a tube around each DH segment, rounded at its ends and tapered from the
  link radius to ``model.taper`` of it;
- ``tool``: the last link as a slim tube whose rounded end is the tool point;
- ``grip``: the Kraft's handle, a ridged grip around the last segment (``model.grip``);
- ``base``: a flanged foot under joint 1;
- ``desk`` or ``pedestal`` (``model.furniture``): the operator's desk, a top on four
  legs, and the slave's pedestal, a column between two plates.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import cast

import numpy as np
import trimesh
from numpy.typing import ArrayLike

from teleop_core.math.dh import DHTable

SECTIONS = 32  # facets around each solid of revolution
CAP_STEPS = 6  # facets along each rounded end


def revolve(profile: ArrayLike, sections: int = SECTIONS) -> trimesh.Trimesh:
    """The closed solid swept by ``profile`` ((k, 2): radius, height, m) about z. The
    first and last points lie on the axis (radius 0), the others off it."""
    profile = np.asarray(profile, dtype=float)
    rings = profile[1:-1]
    angle = 2 * np.pi * np.arange(sections) / sections
    ring_vertices = np.stack(
        (
            np.outer(rings[:, 0], np.cos(angle)),
            np.outer(rings[:, 0], np.sin(angle)),
            np.repeat(rings[:, 1:], sections, axis=1),
        ),
        axis=-1,
    ).reshape(-1, 3)
    vertices = np.vstack(([0.0, 0.0, profile[0, 1]], ring_vertices, [0.0, 0.0, profile[-1, 1]]))
    k, j = len(rings), np.arange(sections)
    nxt = (j + 1) % sections
    top = 1 + k * sections
    faces = [np.stack((np.zeros_like(j), 1 + nxt, 1 + j), axis=1)]  # the bottom's fan
    for i in range(k - 1):
        a, b = 1 + i * sections + j, 1 + i * sections + nxt
        faces += [
            np.stack((a, b, b + sections), axis=1),
            np.stack((a, b + sections, a + sections), axis=1),
        ]
    faces.append(
        np.stack(
            (np.full_like(j, top), 1 + (k - 1) * sections + j, 1 + (k - 1) * sections + nxt), axis=1
        )
    )
    mesh = trimesh.Trimesh(vertices, np.vstack(faces), process=False)
    if mesh.volume < 0:  # the profile ran the other way round: turn the faces outward
        mesh.invert()
    return mesh


def _joined(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """``trimesh.util.concatenate`` of meshes: a mesh (trimesh types it a Geometry)."""
    return cast(trimesh.Trimesh, trimesh.util.concatenate(parts))


def _arc(centre_z: float, radius: float, start: float, stop: float) -> np.ndarray:
    """Points (radius, height) of a circular arc about (0, ``centre_z``), angles in rad
    from the axis's downward direction."""
    t = np.linspace(start, stop, CAP_STEPS + 1)
    return np.stack((radius * np.sin(t), centre_z - radius * np.cos(t)), axis=1)


def rounded_tube(length: float, r0: float, r1: float) -> trimesh.Trimesh:
    """A tube from z = 0 (radius ``r0``) to z = ``length`` (``r1``), each end a half sphere
    of its radius: it encloses the segment from (0, 0, 0) to (0, 0, length)."""
    bottom = _arc(0.0, r0, 0.0, np.pi / 2)
    top = _arc(length, r1, np.pi / 2, np.pi)
    return revolve(np.vstack((bottom, top)))


def housing(radius: float, half_length: float) -> trimesh.Trimesh:
    """A joint's motor housing about z through the origin: a drum with chamfered edges
    and a hub of half its radius at each end."""
    c, hub = 0.15 * radius, 0.2 * half_length
    h = half_length
    return revolve(
        [
            (0, -h - hub),
            (0.5 * radius, -h - hub),
            (0.5 * radius, -h),
            (radius - c, -h),
            (radius, -h + c),
            (radius, h - c),
            (radius - c, h),
            (0.5 * radius, h),
            (0.5 * radius, h + hub),
            (0, h + hub),
        ]
    )


def grip(start: float, stop: float, radius: float, ridges: int = 4) -> trimesh.Trimesh:
    """A handle grip about z from ``start`` to ``stop`` (m), with ``ridges`` finger ridges."""
    z = np.linspace(start + 0.1 * (stop - start), stop - 0.1 * (stop - start), 4 * ridges + 1)
    u = (z - z[0]) / (z[-1] - z[0])
    r = radius * (0.92 + 0.08 * np.abs(np.sin(ridges * np.pi * u)))
    return revolve(
        np.vstack(
            (
                [0, start],
                [0.8 * radius, start],
                np.stack((r, z), axis=1),
                [0.8 * radius, stop],
                [0, stop],
            )
        )
    )


def flange(radius: float, height: float) -> trimesh.Trimesh:
    """An arm's base, from z = 0 to ``height``: a foot of ``radius`` under a chamfer."""
    return revolve(
        [(0, 0), (radius, 0), (radius, 0.5 * height), (0.75 * radius, height), (0, height)]
    )


def pedestal(radius: float, height: float) -> trimesh.Trimesh:
    """A pedestal from the floor to ``height`` (m): a column of 0.75 ``radius`` between a
    foot plate and a top plate of ``radius``, each 8 cm thick with a chamfer."""
    plate, column = 0.08, 0.75 * radius
    return revolve(
        [
            (0, 0),
            (radius, 0),
            (radius, plate - 0.02),
            (column, plate),
            (column, height - plate),
            (radius, height - plate + 0.02),
            (radius, height),
            (0, height),
        ]
    )


def desk(depth: float, width: float, height: float, top: float, leg: float) -> trimesh.Trimesh:
    """A desk standing on z = 0 centred on the z axis: a top ``depth`` (x) by ``width``
    (y) by ``top`` thick, its upper face at ``height``, on four square legs ``leg`` wide
    set in by a leg's width (all m). Five boxes, each closed, legs touching the top."""
    board = trimesh.creation.box(extents=(depth, width, top))
    board.apply_translation((0.0, 0.0, height - 0.5 * top))
    parts = [board]
    for sx in (-1, 1):
        for sy in (-1, 1):
            post = trimesh.creation.box(extents=(leg, leg, height - top))
            post.apply_translation(
                (
                    sx * (0.5 * depth - 1.5 * leg),
                    sy * (0.5 * width - 1.5 * leg),
                    0.5 * (height - top),
                )
            )
            parts.append(post)
    return _joined(parts)


def segments(dh: DHTable, j: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Link ``j``'s DH segments (start, end; m) in its body's frame: ``d`` along z, then
    ``a`` along the turned x axis; none for a link with neither."""
    x_axis = np.array([np.cos(dh.offset[j]), np.sin(dh.offset[j]), 0.0])
    corner = np.array([0.0, 0.0, dh.d[j]])
    out = [(np.zeros(3), corner)] if abs(dh.d[j]) > 1e-9 else []
    if abs(dh.a[j]) > 1e-9:
        out.append((corner, corner + dh.a[j] * x_axis))
    return out


def along(mesh: trimesh.Trimesh, start: ArrayLike, end: ArrayLike) -> trimesh.Trimesh:
    """``mesh``, built about z from the origin, turned and moved to run from ``start`` to ``end``."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    direction = (end - start) / np.linalg.norm(end - start)
    T = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], direction)
    T[:3, 3] = start
    return mesh.apply_transform(T)


def tool_radius(spec: dict) -> float:
    """The tool's radius (m): the collision capsule's, which ends at the tool point."""
    return 0.45 * spec["model"]["link_radius"]


def arm_meshes(spec: dict) -> dict[str, trimesh.Trimesh]:
    """Each visual mesh of one arm by name (see the module docstring), in its body's frame."""
    dh = DHTable.from_dict(spec["dh"])
    model = spec["model"]
    r = model["link_radius"]
    meshes = {"base": flange(2.2 * r, 1.2 * r)}
    for j in range(dh.n):
        radius, half_length = model["housing"][j]
        meshes[f"motor{j + 1}"] = housing(radius * r, half_length * r)
        parts = segments(dh, j)
        if j == dh.n - 1:
            start, end = parts[-1]
            length = float(np.linalg.norm(end - start))
            rt = tool_radius(spec)
            meshes["tool"] = along(rounded_tube(length - rt, rt, rt), start, end)
            if "grip" in model:
                g = model["grip"]
                meshes["grip"] = along(
                    grip(g["from"] * length, g["to"] * length, g["radius"]), start, end
                )
        elif parts:
            tubes = []
            for start, end in parts:
                length = float(np.linalg.norm(end - start))
                tubes.append(along(rounded_tube(length, r, model["taper"] * r), start, end))
            meshes[f"link{j + 1}"] = _joined(tubes)
    return meshes


def furniture_mesh(spec: dict) -> trimesh.Trimesh:
    """The arm's furniture (``model.furniture``: its kind, its sizes, and ``at``, where
    it stands (x, y; m) from the point under the arm's base), standing on the floor
    with its top where the base sits, in a frame on the floor under the base."""
    f = dict(spec["model"]["furniture"])
    kind, (x, y) = f.pop("kind"), f.pop("at")
    makers: dict[str, Callable[..., trimesh.Trimesh]] = {"desk": desk, "pedestal": pedestal}
    mesh = makers[kind](**f)
    return mesh.apply_translation((x, y, 0.0))


def mesh_files(specs: dict) -> dict[str, trimesh.Trimesh]:
    """Every mesh file of ``assets/meshes/`` by name, from the arms' specs (arm name: its
    JSON): each arm's parts (``arm_meshes``), then each arm's furniture."""
    files = {
        f"{arm}_{part}.stl": mesh
        for arm, spec in specs.items()
        for part, mesh in arm_meshes(spec).items()
    }
    for arm, spec in specs.items():
        files[f"{arm}_{spec['model']['furniture']['kind']}.stl"] = furniture_mesh(spec)
    return files


def stl(mesh: trimesh.Trimesh) -> bytes:
    """The mesh as binary STL: a header of zeros, so the same mesh gives the same bytes."""
    return cast(bytes, mesh.export(file_type="stl"))  # binary STL: bytes


def same_stl(path: Path, mesh: trimesh.Trimesh) -> bool:
    """Whether the STL at ``path`` (a ``Path``) holds ``mesh``'s triangles to 1 um (float32
    STL, so an ulp of difference in another NumPy's trigonometry does not count)."""
    if not path.exists():
        return False
    if path.read_bytes() == stl(mesh):
        return True
    committed = trimesh.load(path, file_type="stl", process=False)
    if not isinstance(committed, trimesh.Trimesh):  # an STL file holds one mesh
        return False
    return committed.triangles.shape == mesh.triangles.shape and bool(
        np.allclose(committed.triangles, mesh.triangles, atol=1e-6, rtol=0.0)
    )


__all__ = [
    "along",
    "arm_meshes",
    "desk",
    "flange",
    "furniture_mesh",
    "grip",
    "housing",
    "mesh_files",
    "pedestal",
    "revolve",
    "rounded_tube",
    "same_stl",
    "segments",
    "stl",
    "tool_radius",
]
