"""Scene nodes of one viewer session: created once, then updated in place through their handle properties.

Layout: ``/object/mesh`` (neutral surface) and ``/object/contact`` (the sampled points, coloured by contact);
``/grasp/raw/<part>`` and ``/grasp/refined/<part>`` (the hand split into palm + five fingers, each sub-mesh
sharing all hand vertices, so one finger can be coloured on its own).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import viser

from c2g_core.geometry import ObjectMesh
from c2g_core.hand.topology import PART_NAMES
from c2g_viz.colors import OBJECT_RGB, RAW_HAND_RGB, REFINED_HAND_RGB, contact_to_rgb

TRANSLUCENT_OPACITY = 0.55


def split_faces_by_part(faces: np.ndarray, parts: np.ndarray, num_parts: int = len(PART_NAMES)) -> list[np.ndarray]:
    """Faces of each part (a face belongs to the part most of its vertices carry; ties go to the first vertex)."""
    fp = np.asarray(parts)[np.asarray(faces)]  # (F, 3)
    major = np.where(fp[:, 1] == fp[:, 2], fp[:, 1], fp[:, 0])
    return [np.ascontiguousarray(faces[major == p]) for p in range(num_parts)]


@dataclasses.dataclass
class HandNodes:
    """One hand drawn as per-part sub-meshes."""

    parts: list[viser.MeshHandle]

    def set_vertices(self, vertices: np.ndarray) -> None:
        v = np.asarray(vertices, dtype=np.float32)
        for h in self.parts:
            h.vertices = v

    def set_colors(self, colors: list[tuple[int, int, int]]) -> None:
        for h, c in zip(self.parts, colors):
            h.color = c

    def set_visible(self, visible: bool) -> None:
        for h in self.parts:
            h.visible = visible

    def set_opacity(self, opacity: float | None) -> None:
        for h in self.parts:
            h.opacity = opacity

    @property
    def vertices(self) -> np.ndarray:
        return np.asarray(self.parts[0].vertices)

    @property
    def colors(self) -> list[tuple[int, int, int]]:
        return [tuple(int(x) for x in h.color) for h in self.parts]  # type: ignore[misc]

    @property
    def visible(self) -> bool:
        return bool(self.parts[0].visible)


@dataclasses.dataclass
class SceneNodes:
    """Handles of every node a session draws."""

    object_mesh: viser.MeshHandle
    contact_points: viser.PointCloudHandle
    raw_hand: HandNodes
    refined_hand: HandNodes


def _add_object(scene: viser.SceneApi, obj: ObjectMesh) -> tuple[viser.MeshHandle, viser.PointCloudHandle]:
    size = float(np.asarray(obj.extents).max())
    mesh = scene.add_mesh_simple("/object/mesh", np.asarray(obj.vertices, np.float32), np.asarray(obj.faces),
                                 color=OBJECT_RGB, side="double")  # fmt: skip
    # Dots slightly outside the surface so the mesh does not hide them.
    dots = np.asarray(obj.points, np.float32) + 0.001 * np.asarray(obj.normals, np.float32)
    pc = scene.add_point_cloud("/object/contact", dots, colors=contact_to_rgb(np.zeros(len(dots))),
                               point_size=max(0.002, 0.022 * size), point_shape="circle",
                               precision="float32")  # fmt: skip
    return mesh, pc


def _add_hand(scene: viser.SceneApi, root: str, vertices: np.ndarray, part_faces: list[np.ndarray], rgb) -> HandNodes:
    v = np.asarray(vertices, np.float32)
    return HandNodes([
        scene.add_mesh_simple(f"{root}/{name}", v, f if len(f) else np.zeros((1, 3), np.int64), color=rgb)
        for name, f in zip(PART_NAMES, part_faces)
    ])  # fmt: skip


def create_scene(
    scene: viser.SceneApi, obj: ObjectMesh, hand_vertices: np.ndarray, part_faces: list[np.ndarray]
) -> SceneNodes:
    """Add every node once; later changes go through the returned handles."""
    mesh, pc = _add_object(scene, obj)
    raw = _add_hand(scene, "/grasp/raw", hand_vertices, part_faces, RAW_HAND_RGB)
    refined = _add_hand(scene, "/grasp/refined", hand_vertices, part_faces, REFINED_HAND_RGB)
    refined.set_visible(False)
    return SceneNodes(mesh, pc, raw, refined)


def replace_object(scene: viser.SceneApi, nodes: SceneNodes, obj: ObjectMesh) -> None:
    """Swap in a new object (its vertex and point counts may differ, so its two nodes are re-created)."""
    nodes.object_mesh.remove()
    nodes.contact_points.remove()
    nodes.object_mesh, nodes.contact_points = _add_object(scene, obj)


def show_contact(nodes: SceneNodes, contact: np.ndarray) -> None:
    """Colour the object's points by their contact values (N,) in [0, 1]."""
    nodes.contact_points.colors = contact_to_rgb(contact)
