"""Scene nodes of one viewer session: created once, then updated in place through their handle properties.

Layout: ``/object/mesh`` (the surface, coloured by the contact map carried from the sampled points to its vertices)
and ``/object/contact`` (the sampled points themselves, hidden unless asked for);
``/grasp/raw/<part>`` and ``/grasp/refined/<part>`` (the hand split into palm + five fingers, each sub-mesh
sharing all hand vertices, so one finger can be coloured on its own); ``/grasp/compare`` (the global optimisation of
"Compare") and ``/grasp/result`` (a grasp of a ``--grasps`` folder).
"""

from __future__ import annotations

import dataclasses
import io

import numpy as np
import trimesh
import viser

from c2g_core.geometry import ObjectMesh
from c2g_core.hand.topology import PART_NAMES
from c2g_viz.colors import RAW_HAND_RGB, REFINED_HAND_RGB, PointToVertexMap, contact_to_rgb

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

    object_mesh: viser.GlbHandle
    contact_points: viser.PointCloudHandle
    raw_hand: HandNodes
    refined_hand: HandNodes
    object_heat: "ObjectHeat"
    compare_hand: viser.MeshHandle


@dataclasses.dataclass(frozen=True)
class ObjectHeat:
    """Builds the object's GLB with the contact map on its vertices (each vertex takes its nearest point's value)."""

    vertices: np.ndarray  # (V, 3) float32
    faces: np.ndarray  # (F, 3)
    to_vertices: PointToVertexMap

    @classmethod
    def of(cls, obj: ObjectMesh) -> "ObjectHeat":
        return cls(np.asarray(obj.vertices, np.float32), np.asarray(obj.faces), PointToVertexMap(obj.vertices,
                                                                                                 obj.points))

    def vertex_rgb(self, contact: np.ndarray) -> np.ndarray:
        """(V, 3) uint8 colours of the surface for the point contact map (N,)."""
        return contact_to_rgb(self.to_vertices(contact))

    def glb(self, contact: np.ndarray) -> bytes:
        mesh = trimesh.Trimesh(self.vertices, self.faces, vertex_colors=self.vertex_rgb(contact), process=False)
        buf = io.BytesIO()
        mesh.export(buf, file_type="glb")
        return buf.getvalue()


def point_size_m(obj: ObjectMesh) -> float:
    """Diameter of the contact dots: half the mean spacing of the object's points, so they never cover it."""
    return 0.5 * float(np.sqrt(float(obj.trimesh().area) / max(1, len(obj.points))))


def _add_object(scene: viser.SceneApi, obj: ObjectMesh, show_points: bool = False):
    heat = ObjectHeat.of(obj)
    zero = np.zeros(len(obj.points))
    mesh = scene.add_mesh_trimesh("/object/mesh", trimesh.Trimesh(heat.vertices, heat.faces,
                                                                  vertex_colors=heat.vertex_rgb(zero), process=False))
    # Dots slightly outside the surface so the mesh does not hide them.
    dots = np.asarray(obj.points, np.float32) + 0.001 * np.asarray(obj.normals, np.float32)
    pc = scene.add_point_cloud("/object/contact", dots, colors=contact_to_rgb(zero), point_size=point_size_m(obj),
                               point_shape="circle", precision="float32", visible=show_points)  # fmt: skip
    return mesh, pc, heat


def _add_hand(scene: viser.SceneApi, root: str, vertices: np.ndarray, part_faces: list[np.ndarray], rgb) -> HandNodes:
    v = np.asarray(vertices, np.float32)
    return HandNodes([
        scene.add_mesh_simple(f"{root}/{name}", v, f if len(f) else np.zeros((1, 3), np.int64), color=rgb)
        for name, f in zip(PART_NAMES, part_faces)
    ])  # fmt: skip


COMPARE_HAND_RGB = (185, 150, 225)
"""The global optimisation of "Compare" (lilac)."""
RESULT_HAND_RGB = (110, 200, 130)
"""A grasp read from a `c2g generate` folder."""


def add_result_hand(scene: viser.SceneApi, vertices: np.ndarray, faces: np.ndarray) -> viser.MeshHandle:
    """The ``--grasps`` hand (its own faces: the folder's hand may not be the engine's)."""
    return scene.add_mesh_simple("/grasp/result", np.asarray(vertices, np.float32), np.asarray(faces),
                                 color=RESULT_HAND_RGB)  # fmt: skip


def create_scene(
    scene: viser.SceneApi, obj: ObjectMesh, hand_vertices: np.ndarray, part_faces: list[np.ndarray]
) -> SceneNodes:
    """Add every node once; later changes go through the returned handles."""
    mesh, pc, heat = _add_object(scene, obj)
    raw = _add_hand(scene, "/grasp/raw", hand_vertices, part_faces, RAW_HAND_RGB)
    refined = _add_hand(scene, "/grasp/refined", hand_vertices, part_faces, REFINED_HAND_RGB)
    refined.set_visible(False)
    compare = scene.add_mesh_simple("/grasp/compare", np.asarray(hand_vertices, np.float32),
                                    np.concatenate(part_faces), color=COMPARE_HAND_RGB, visible=False)  # fmt: skip
    return SceneNodes(mesh, pc, raw, refined, heat, compare)


def replace_object(scene: viser.SceneApi, nodes: SceneNodes, obj: ObjectMesh) -> None:
    """Swap in a new object (its vertex and point counts may differ, so its two nodes are re-created)."""
    show_points = bool(nodes.contact_points.visible)
    nodes.object_mesh.remove()
    nodes.contact_points.remove()
    nodes.object_mesh, nodes.contact_points, nodes.object_heat = _add_object(scene, obj, show_points)


def show_contact(nodes: SceneNodes, contact: np.ndarray) -> None:
    """Colour the object's surface and its points by the contact values (N,) in [0, 1]."""
    nodes.object_mesh.glb_data = nodes.object_heat.glb(contact)
    nodes.contact_points.colors = contact_to_rgb(contact)
