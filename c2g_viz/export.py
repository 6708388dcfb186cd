"""What the "Export" folder and ``c2g-viz --export-gif`` produce: the A → B interpolation GIF and grasp files."""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile

import imageio.v3 as iio
import numpy as np
import trimesh

from c2g_core.geometry import ObjectMesh
from c2g_core.pipeline import GraspEngine
from c2g_viz.colors import RAW_HAND_RGB, PointToVertexMap, contact_to_rgb
from c2g_viz.render import Backend, FrameScene, render_frames


@dataclasses.dataclass(frozen=True)
class InterpolationFrames:
    """Contact maps and GraspNet hands along the A → B path."""

    alphas: np.ndarray  # (T,)
    latents: np.ndarray  # (T, latent_dim)
    contact: np.ndarray  # (T, N)
    hand_vertices: np.ndarray  # (T, V, 3)


def interpolation_frames(
    engine: GraspEngine, obj: ObjectMesh, z_a: np.ndarray, z_b: np.ndarray, num_frames: int,
    method: str = "linear", chunk: int = 8,
) -> InterpolationFrames:  # fmt: skip
    """Decode ``num_frames`` latents between ``z_a`` and ``z_b`` and predict a hand for each (batched)."""
    alphas = np.linspace(0.0, 1.0, num_frames)
    zs = engine.interpolate(z_a, z_b, alphas, method=method)  # type: ignore[arg-type]
    contact, verts = [], []
    for i in range(0, len(zs), chunk):
        c = engine.decode_contact(obj, zs[i : i + chunk])
        contact.append(c)
        verts.append(engine.predict_grasp(obj, c).vertices)
    return InterpolationFrames(alphas, zs, np.concatenate(contact), np.concatenate(verts))


def frame_scenes(
    obj: ObjectMesh, contact: np.ndarray, hand_vertices: np.ndarray | None, hand_faces: np.ndarray,
    hand_rgb=RAW_HAND_RGB,
) -> list[FrameScene]:  # fmt: skip
    """One :class:`FrameScene` per contact map: the heat map on the object's surface, as the explorer draws it (each
    vertex takes its nearest point's value), and the hand."""
    to_vertices = PointToVertexMap(obj.vertices, obj.points)
    scenes = []
    for t, c in enumerate(np.atleast_2d(contact)):
        hv = None if hand_vertices is None else hand_vertices[t]
        scenes.append(FrameScene(
            object_vertices=np.asarray(obj.vertices), object_faces=np.asarray(obj.faces),
            object_rgb=contact_to_rgb(to_vertices(c)), hand_vertices=hv, hand_faces=hand_faces,
            hand_rgb=None if hv is None else np.tile(np.array(hand_rgb, np.uint8), (len(hv), 1)),
        ))  # fmt: skip
    return scenes


def gif_bytes(frames: list[np.ndarray], duration_ms: int = 80) -> bytes:
    """Encode frames as a looping GIF."""
    return iio.imwrite("<bytes>", np.stack(frames), extension=".gif", duration=duration_ms, loop=0)


def interpolation_gif(
    engine: GraspEngine, obj: ObjectMesh, z_a: np.ndarray, z_b: np.ndarray, num_frames: int = 24, size: int = 512,
    method: str = "linear", backend: Backend = "auto", bounce: bool = False,
) -> tuple[bytes, str]:  # fmt: skip
    """The A → B interpolation as GIF bytes (``bounce`` plays it back to A); also returns the renderer used."""
    fr = interpolation_frames(engine, obj, z_a, z_b, num_frames, method)
    scenes = frame_scenes(obj, fr.contact, fr.hand_vertices, engine.hand.faces.numpy())
    frames, used = render_frames(scenes, size, backend)
    bar = max(2, size // 96)
    for f, a in zip(frames, fr.alphas):  # an α progress bar along the bottom edge
        f[-bar:, : max(1, int(round(a * f.shape[1])))] = (60, 60, 70)
    if bounce and len(frames) > 2:
        frames = frames + frames[-2:0:-1]
    return gif_bytes(frames), used


def grasp_archive(
    obj: ObjectMesh, hand_vertices: np.ndarray, hand_faces: np.ndarray, params: dict[str, np.ndarray],
    contact: np.ndarray, extra: dict[str, np.ndarray] | None = None, info: dict | None = None,
) -> bytes:  # fmt: skip
    """A zip with ``hand.ply`` (the hand), ``scene.glb`` (object with its contact heat map + hand) and ``grasp.npz``.

    The npz follows the ``grasps.npz`` layout of ``c2g generate`` with K = 1.
    """
    hand = trimesh.Trimesh(hand_vertices, hand_faces, process=False)
    hand.visual.vertex_colors = np.tile(np.array([*RAW_HAND_RGB, 255], np.uint8), (len(hand_vertices), 1))
    heat = contact_to_rgb(PointToVertexMap(obj.vertices, obj.points)(contact))
    obj_mesh = trimesh.Trimesh(np.asarray(obj.vertices), np.asarray(obj.faces), vertex_colors=heat, process=False)
    scene = trimesh.Scene({"object": obj_mesh, "hand": hand})
    arrays = {
        "hand_verts": hand_vertices[None].astype(np.float32), "hand_faces": hand_faces.astype(np.int64),
        "global_orient": params["global_orient"].reshape(1, 3).astype(np.float32),
        "hand_pose": params["hand_pose"].reshape(1, 45).astype(np.float32),
        "transl": params["transl"].reshape(1, 3).astype(np.float32),
        "contact": contact.reshape(1, -1).astype(np.float32), "points": np.asarray(obj.points, np.float32),
        **(extra or {}),
    }  # fmt: skip
    npz = io.BytesIO()
    np.savez(npz, **arrays)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("hand.ply", hand.export(file_type="ply"))
        zf.writestr("scene.glb", scene.export(file_type="glb"))
        zf.writestr("grasp.npz", npz.getvalue())
        zf.writestr("info.json", json.dumps({"object": obj.name, **(info or {})}, indent=2))
    return buf.getvalue()
