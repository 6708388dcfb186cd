"""Offscreen frames without a browser or a display: pyrender through EGL, else OSMesa, else matplotlib.

PyOpenGL picks its platform from ``PYOPENGL_PLATFORM`` when it is first imported, so the backend is chosen once per
process: a user-set ``PYOPENGL_PLATFORM`` is tried first, then ``egl``, then ``osmesa``; when neither can create a
context the (flat-shaded, slower-looking but dependency-free) matplotlib renderer is used. The choice is logged.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import sys
import threading
from typing import Literal, Protocol, runtime_checkable

import numpy as np
import trimesh

log = logging.getLogger(__name__)

Backend = Literal["auto", "egl", "osmesa", "matplotlib"]
_RENDER_LOCK = threading.Lock()  # one GL context at a time per process
_PYRENDER_PLATFORM: str | None = None  # the platform PyOpenGL was initialised with in this process


@dataclasses.dataclass(frozen=True)
class FrameScene:
    """Everything drawn in one frame (object frame, metres; colours uint8 RGB)."""

    object_vertices: np.ndarray  # (Vo, 3)
    object_faces: np.ndarray  # (Fo, 3)
    object_rgb: np.ndarray  # (Vo, 3) per-vertex colours
    hand_vertices: np.ndarray | None  # (V, 3)
    hand_faces: np.ndarray | None  # (F, 3)
    hand_rgb: np.ndarray | None  # (V, 3)


@dataclasses.dataclass(frozen=True)
class Camera:
    """A look-at pinhole camera."""

    eye: np.ndarray
    target: np.ndarray
    up: np.ndarray
    yfov: float = np.pi / 4.0


VIEW_DIRECTION = np.array([0.9, -1.3, 0.8])
"""Direction from the object to the camera on load and on "Reset view" (object frame, +z up)."""
DEFAULT_FOV_RAD = 1.3
"""Vertical field of view assumed when the client has not reported its own."""
OBJECT_VIEW_SHARE = 0.5
"""Share of the view's height the object fills on load and on "Reset view"."""


def camera_distance(extents_m: np.ndarray, fov_rad: float, share: float = OBJECT_VIEW_SHARE) -> float:
    """Distance from the object's centre at which its bounding sphere spans ``share`` of a view of ``fov_rad``."""
    radius = 0.5 * float(np.linalg.norm(extents_m))
    return radius / (share * np.tan(0.5 * fov_rad))


def object_camera(
    object_extents_m: np.ndarray, others: np.ndarray, yfov: float = np.pi / 4, direction: np.ndarray | None = None
) -> Camera:  # fmt: skip
    """Looking at the (centred) object from ``direction`` (default :data:`VIEW_DIRECTION`, the explorer's view) so
    that it fills :data:`OBJECT_VIEW_SHARE` of the height, or farther back if ``others`` (e.g. every hand vertex of
    every frame) would not fit otherwise."""
    d = np.asarray(VIEW_DIRECTION if direction is None else direction, dtype=np.float64)
    d /= np.linalg.norm(d)
    pts = np.asarray(others, dtype=np.float64).reshape(-1, 3)
    dist = camera_distance(np.asarray(object_extents_m), yfov)
    half = 0.95 * yfov / 2.0  # every point within this angle of the view axis

    def fits(distance: float) -> bool:
        rel = pts - d * distance  # from the eye
        cos = -(rel @ d) / np.maximum(np.linalg.norm(rel, axis=1), 1e-9)
        return bool((cos >= np.cos(half)).all())

    if len(pts) and not fits(dist):
        lo, hi = dist, dist * 2.0
        while not fits(hi):
            lo, hi = hi, hi * 2.0
        for _ in range(30):  # bisect to the nearest distance that fits
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if fits(mid) else (mid, hi)
        dist = hi
    return Camera(eye=d * dist, target=np.zeros(3), up=np.array([0.0, 0.0, 1.0]), yfov=yfov)


def _look_at(cam: Camera) -> np.ndarray:
    """Camera-to-world pose with the camera looking down its −z (OpenGL convention)."""
    f = cam.target - cam.eye
    f /= np.linalg.norm(f)
    r = np.cross(f, cam.up)
    if np.linalg.norm(r) < 1e-6:
        r = np.cross(f, np.array([0.0, 1.0, 0.0]))
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3] = r, u, -f, cam.eye
    return pose


@runtime_checkable
class FrameRenderer(Protocol):
    backend: str

    def render(self, scene: FrameScene, camera: Camera) -> np.ndarray:
        """Return an (H, W, 3) uint8 image."""
        ...

    def close(self) -> None: ...


class _PyrenderRenderer:
    def __init__(self, platform: str, width: int, height: int) -> None:
        global _PYRENDER_PLATFORM  # noqa: PLW0603 - PyOpenGL binds one platform per process
        if _PYRENDER_PLATFORM is not None and _PYRENDER_PLATFORM != platform:
            raise RuntimeError(f"PyOpenGL is already initialised for {_PYRENDER_PLATFORM!r} in this process")
        if _PYRENDER_PLATFORM is None:
            if any(m == "OpenGL" or m.startswith("OpenGL.") for m in sys.modules) and (
                os.environ.get("PYOPENGL_PLATFORM") != platform
            ):
                raise RuntimeError("PyOpenGL was imported before c2g_viz.render chose a platform")
            os.environ["PYOPENGL_PLATFORM"] = platform
        try:
            import pyrender  # noqa: PLC0415

            self._renderer = pyrender.OffscreenRenderer(width, height, point_size=max(2.0, width / 170.0))
        except Exception:
            if _PYRENDER_PLATFORM is None:  # forget the half-initialised modules so another platform can try
                for name in [m for m in sys.modules if m.split(".")[0] in ("OpenGL", "pyrender")]:
                    del sys.modules[name]
            raise
        _PYRENDER_PLATFORM = platform
        self._pyrender = pyrender
        self.backend = f"pyrender-{platform}"

    def render(self, scene: FrameScene, camera: Camera) -> np.ndarray:
        pr = self._pyrender
        s = pr.Scene(bg_color=[1.0, 1.0, 1.0, 1.0], ambient_light=[0.35, 0.35, 0.35])
        obj = trimesh.Trimesh(scene.object_vertices, scene.object_faces, vertex_colors=scene.object_rgb, process=False)
        s.add(pr.Mesh.from_trimesh(obj, smooth=True))
        if scene.hand_vertices is not None:
            hand = trimesh.Trimesh(scene.hand_vertices, scene.hand_faces, vertex_colors=scene.hand_rgb, process=False)
            s.add(pr.Mesh.from_trimesh(hand, smooth=True))
        pose = _look_at(camera)
        s.add(pr.PerspectiveCamera(yfov=camera.yfov, aspectRatio=self._renderer.viewport_width /
                                   self._renderer.viewport_height), pose=pose)  # fmt: skip
        s.add(pr.DirectionalLight(color=np.ones(3), intensity=3.0), pose=pose)
        color, _ = self._renderer.render(s)
        return np.ascontiguousarray(color[..., :3])

    def close(self) -> None:
        self._renderer.delete()


class _MatplotlibRenderer:
    """Flat-shaded fallback: object and hand triangles in one depth-sorted collection (painter's algorithm)."""

    backend = "matplotlib"

    def __init__(self, width: int, height: int) -> None:
        import matplotlib  # noqa: PLC0415

        matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt  # noqa: PLC0415

        self._plt = plt
        self._w, self._h = width, height

    def render(self, scene: FrameScene, camera: Camera) -> np.ndarray:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: PLC0415

        fig = self._plt.figure(figsize=(self._w / 100, self._h / 100), dpi=100)
        try:
            ax = fig.add_axes((0, 0, 1, 1), projection="3d")
            ax.set_proj_type("persp")
            tris, cols = [scene.object_vertices[scene.object_faces]], [scene.object_rgb[scene.object_faces].mean(1)]
            if scene.hand_vertices is not None:
                tris.append(scene.hand_vertices[scene.hand_faces])
                cols.append(scene.hand_rgb[scene.hand_faces].mean(1))
            tri = np.concatenate(tris)
            col = np.concatenate(cols) / 255.0
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
            view = camera.eye - camera.target
            view /= np.linalg.norm(view)
            shade = 0.45 + 0.55 * np.abs(n @ view)
            ax.add_collection3d(Poly3DCollection(tri, facecolors=np.clip(col * shade[:, None], 0, 1), linewidths=0))
            pts = tri.reshape(-1, 3)
            centre, half = camera.target, float(np.abs(pts - camera.target).max())
            for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
                setter(c - half, c + half)
            ax.set_box_aspect((1, 1, 1))
            elev = np.degrees(np.arcsin(view[2]))
            azim = np.degrees(np.arctan2(view[1], view[0]))
            ax.view_init(elev=elev, azim=azim)
            ax.set_axis_off()
            fig.canvas.draw()
            img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        finally:
            self._plt.close(fig)
        return img

    def close(self) -> None:
        pass


def open_renderer(width: int, height: int, backend: Backend = "auto") -> FrameRenderer:
    """Create an offscreen renderer, falling back from EGL to OSMesa to matplotlib (logged) for ``"auto"``."""
    if backend == "matplotlib":
        return _MatplotlibRenderer(width, height)
    if backend in ("egl", "osmesa"):
        return _PyrenderRenderer(backend, width, height)
    order = [_PYRENDER_PLATFORM] if _PYRENDER_PLATFORM else []
    user = os.environ.get("PYOPENGL_PLATFORM")
    order += [p for p in (user, "egl", "osmesa") if p and p not in order]
    for platform in order:
        try:
            r = _PyrenderRenderer(platform, width, height)
            log.debug("offscreen renderer: %s", r.backend)
            return r
        except Exception as err:  # missing libEGL/libOSMesa, no device, pyrender not installed ...
            log.warning("offscreen rendering with pyrender/%s is unavailable (%s: %s); trying the next renderer",
                        platform, type(err).__name__, err)  # fmt: skip
    log.warning("falling back to the matplotlib renderer (flat shading); install pyrender and libEGL for better GIFs")
    return _MatplotlibRenderer(width, height)


HAND_VIEW_AZIMUTH_OFFSET_RAD = np.deg2rad(35.0)
"""How far round from straight at the hands the offscreen camera looks (a three-quarter view of hand and object)."""


def hand_facing_direction(hand_vertices: np.ndarray) -> np.ndarray:
    """A view direction from the object towards the side its hands are on: the azimuth of the hands' mean position
    turned by :data:`HAND_VIEW_AZIMUTH_OFFSET_RAD`, at :data:`VIEW_DIRECTION`'s elevation; the explorer's view when
    the hands sit right above or below the object's centre."""
    base = np.asarray(VIEW_DIRECTION, dtype=np.float64)
    c = np.asarray(hand_vertices, dtype=np.float64).reshape(-1, 3).mean(axis=0)
    if np.hypot(c[0], c[1]) < 1e-3:
        return base
    azimuth = np.arctan2(c[1], c[0]) - HAND_VIEW_AZIMUTH_OFFSET_RAD
    horizontal = np.hypot(base[0], base[1])
    return np.array([horizontal * np.cos(azimuth), horizontal * np.sin(azimuth), base[2]])


def render_frames(scenes: list[FrameScene], size: int, backend: Backend = "auto") -> tuple[list[np.ndarray], str]:
    """Render ``scenes`` with one camera from the side the hands are on (:func:`hand_facing_direction`; the
    explorer's view without hands), pulled back until every hand fits; return the frames and the backend used."""
    hands = [s.hand_vertices for s in scenes if s.hand_vertices is not None]
    extents = np.ptp(np.asarray(scenes[0].object_vertices), axis=0)
    every = np.concatenate(hands) if hands else np.zeros((0, 3))
    cam = object_camera(extents, every, direction=hand_facing_direction(every) if hands else None)
    with _RENDER_LOCK:
        r = open_renderer(size, size, backend)
        try:
            return [r.render(s, cam) for s in scenes], r.backend
        finally:
            r.close()
