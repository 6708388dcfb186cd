"""Simulation displacement (SD) of the object held by a static hand, in pybullet (the paper's SD metric).

The peer setting (obman_train / GraspTTA ``simulate.py``): a DIRECT client, 150
solver iterations, ``dt = 1/240 s``, 35 steps (≈0.146 s; a free object falls ≈10.4 cm). The
*hand* is a static exact concave triangle mesh (``GEOM_FORCE_CONCAVE_TRIMESH``, mass 0, friction
3, restitution 0). The *object* is a V-HACD decomposition (pybullet's embedded V-HACD), 1 kg,
friction 3, restitution 0.5, with its base (and centre of mass) at the vertex mean. SD is the
distance the base moved, in cm. Gravity is given in the object frame (default −z; the peer code's
+y is "down" in its camera frames).

Differences from the peer code, all switchable in ``SimConfig``:

* ``crop_hand_faces_m`` (default 1 cm) drops hand triangles none of whose vertices is within that
  distance of the object surface (or inside it). Contact cost is dominated by hull vertices against
  nearby concave triangles, so this speeds the test up several-fold and changes
  nothing while the object moves less than the crop distance; an object that slides further can
  miss far hand triangles, which only matters for displacements well above the 2 cm success bar.
  ``None`` keeps the whole hand.
* ``strict=True`` runs ``strict_steps`` (240, 1 s) under gravity along each of the six axis
  directions (±x, ±y, ±z of the object frame) and reports the worst (largest) displacement, in the
  spirit of DexGraspNet's validation. A static, non-squeezing hand rarely passes it.
* V-HACD runs once per object and parameter set and is cached on disk (``cache_dir``, default
  ``~/.cache/c2g/vhacd/<sha1>.obj``, written atomically). The embedded V-HACD clamps
  ``resolution`` to at least 10 000, so the peer's 1000 gives the same hulls as 10 000.

Determinism: Bullet uses no random numbers here; every call builds a fresh world in its own
client with ``deterministicOverlappingPairs`` on, so the same inputs give the same result.
pybullet is imported inside functions only, so importing ``c2g_core`` never imports it.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import functools
import logging
import os
import sys
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
import trimesh
from jaxtyping import Float, Int
from tqdm.auto import tqdm

from c2g_core.errors import MissingExtraError
from c2g_core.geometry.distance import signed_distance
from c2g_core.metrics.arrays import MeshLike, as_float64, as_int64, mesh_arrays, mesh_key
from c2g_core.workers import process_map

if TYPE_CHECKING:
    from types import ModuleType

logger = logging.getLogger(__name__)

DEFAULT_CACHE_DIR = "~/.cache/c2g/vhacd"
"""Default folder of the on-disk V-HACD cache (outside the repository)."""

AXIS_DIRECTIONS: tuple[tuple[float, float, float], ...] = (
    (1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
    (0.0, -1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, -1.0),
)  # fmt: skip
"""The six gravity directions of the strict test, object frame."""

_fd_lock = threading.RLock()


@dataclasses.dataclass(frozen=True)
class VhacdConfig:
    """Parameters of the V-HACD convex decomposition (the obman_train values)."""

    resolution: int = 1000
    """Voxel resolution; the embedded V-HACD clamps it to at least 10 000."""
    concavity: float = 0.001
    """Maximum allowed concavity."""
    plane_downsampling: int = 4
    """Granularity of the search for the best clipping plane."""
    convexhull_downsampling: int = 4
    """Precision of the convex-hull generation during clipping."""
    alpha: float = 0.05
    """Bias toward clipping along symmetry planes."""
    beta: float = 0.0
    """Bias toward clipping along revolution axes."""
    pca: int = 0
    """Normalise the mesh with PCA before decomposing (0 off)."""
    mode: int = 0
    """0 voxel-based, 1 tetrahedron-based."""
    max_vertices_per_hull: int = 64
    """Maximum number of vertices per convex hull (keeps contact cheap)."""
    min_volume_per_hull: float = 0.0001
    """Adaptive sampling of the generated hulls."""


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Settings of the simulation-displacement test (peer values unless noted)."""

    steps: int = 35
    """Simulation steps of the standard test (35 × 1/240 s ≈ 0.146 s)."""
    dt: float = 1.0 / 240.0
    """Fixed time step, seconds."""
    gravity_m_s2: float = 9.8
    """Gravity magnitude, m/s²."""
    gravity_dir: tuple[float, float, float] = (0.0, 0.0, -1.0)
    """Gravity direction in the object frame (normalised internally)."""
    hand_friction: float = 3.0
    """Lateral friction of the hand."""
    object_friction: float = 3.0
    """Lateral friction of the object."""
    object_restitution: float = 0.5
    """Restitution of the object."""
    hand_restitution: float = 0.0
    """Restitution of the hand."""
    solver_iterations: int = 150
    """Constraint-solver iterations per step."""
    object_mass_kg: float = 1.0
    """Object mass, kg."""
    strict: bool = False
    """Run `strict_steps` under gravity along each of the six axis directions and report the worst
    displacement (instead of `steps` along `gravity_dir`)."""
    strict_steps: int = 240
    """Steps of each direction of the strict test (1 s)."""
    crop_hand_faces_m: float | None = 0.01
    """Keep only hand triangles with a vertex within this distance of the object (or inside it),
    metres; None keeps all. A speed lever; see the module docstring."""
    failure_cm: float = 10.0
    """Displacement reported when the simulation fails (GraspTTA's 0.10 m), cm."""
    vhacd: VhacdConfig = VhacdConfig()
    """V-HACD decomposition parameters."""
    cache_dir: str | None = DEFAULT_CACHE_DIR
    """Folder of the on-disk V-HACD cache; None keeps decompositions in a per-process temporary folder."""


@dataclasses.dataclass(frozen=True)
class PreparedObject:
    """An object ready for simulation: its V-HACD file and base position (object frame, metres)."""

    vhacd_path: str
    """OBJ of the convex hulls, vertices relative to `centre`."""
    centre: tuple[float, float, float]
    """Vertex mean of the object mesh: base position and centre of mass."""
    vertices: Float[np.ndarray, "num_verts 3"]
    """The original object vertices (for hand cropping)."""
    faces: Int[np.ndarray, "num_faces 3"]
    """The original object faces."""


# ----------------------------------------------------------------------------- pybullet plumbing
def _flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (no-op where libc cannot be loaded)."""
    with contextlib.suppress(Exception):
        ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def _silence_fds(fds: tuple[int, ...] = (1,)) -> Iterator[None]:
    """Redirect file descriptors (default: stdout) to /dev/null; C code writes to them directly."""
    with _fd_lock:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(fd) for fd in fds]
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            for fd in fds:
                os.dup2(devnull, fd)
            yield
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            _flush_c_stdio()  # C code buffers its output; flush it while it still goes to /dev/null
            for fd, copy in zip(fds, saved):
                os.dup2(copy, fd)
                os.close(copy)
            os.close(devnull)


def _pybullet() -> ModuleType:
    """Import pybullet (it prints a build banner to stderr from C, so silence it)."""
    if sys.modules.get("pybullet") is not None:
        return sys.modules["pybullet"]
    try:
        with _silence_fds((1, 2)):
            import pybullet  # noqa: PLC0415 (lazy by design: importing c2g_core never imports pybullet)
    except ImportError as err:
        raise MissingExtraError(
            "the simulation (--simulate, --rank-by simulation, c2g check, c2g eval, c2g data synth) needs pybullet, "
            "which is not installed: pip install -e '.[sim]' (or pybullet==3.2.7)"
        ) from err
    return pybullet


@functools.cache
def _session_tmp_dir_handle() -> tempfile.TemporaryDirectory[str]:
    return tempfile.TemporaryDirectory(prefix="c2g_vhacd_")


def _session_tmp_dir() -> Path:
    """A temporary folder for uncached decompositions, removed when the interpreter exits."""
    return Path(_session_tmp_dir_handle().name)


MIN_THICKNESS_M = 1e-5
"""An object whose vertices lie within this RMS distance of a plane (a sheet, a triangle) is not decomposed."""


def _vhacd_file(vertices: np.ndarray, faces: np.ndarray, centre: np.ndarray, cfg: SimConfig) -> str:
    """Decompose the centred object with V-HACD, using the on-disk cache; return the OBJ path."""
    vc = cfg.vhacd
    key = mesh_key(vertices, faces, f"vhacd:{dataclasses.astuple(vc)!r}")
    if cfg.cache_dir is not None:
        folder = Path(cfg.cache_dir).expanduser()
    else:
        folder = _session_tmp_dir()
    target = folder / f"{key}.obj"
    if target.is_file() and target.stat().st_size > 0:
        logger.debug("V-HACD cache hit: %s", target)
        return str(target)
    folder.mkdir(parents=True, exist_ok=True)
    p = _pybullet()
    fd, src = tempfile.mkstemp(suffix=".in.obj", dir=folder)
    os.close(fd)
    out = f"{src[:-7]}.out.obj"
    log = f"{src[:-7]}.log"
    try:
        trimesh.Trimesh(vertices - centre, faces, process=False).export(src)
        with _silence_fds():
            p.vhacd(
                src, out, log,
                concavity=vc.concavity, alpha=vc.alpha, beta=vc.beta, resolution=vc.resolution,
                planeDownsampling=vc.plane_downsampling, convexhullDownsampling=vc.convexhull_downsampling,
                pca=vc.pca, mode=vc.mode, maxNumVerticesPerCH=vc.max_vertices_per_hull,
                minVolumePerCH=vc.min_volume_per_hull,
            )  # fmt: skip
        if not os.path.isfile(out) or os.path.getsize(out) == 0:
            raise RuntimeError("V-HACD produced no output")
        os.replace(out, target)  # atomic on one file system
        logger.info("V-HACD decomposition cached: %s", target)
    finally:
        for leftover in (src, out, log):
            with contextlib.suppress(FileNotFoundError):
                os.remove(leftover)
    return str(target)


def prepare_object(obj: MeshLike | PreparedObject, cfg: SimConfig = SimConfig()) -> PreparedObject:
    """Decompose an object with V-HACD (cached on disk) and record its base position.

    Args:
        obj: The object in its own frame, metres (``ObjectMesh`` or ``(vertices, faces)``), or an
            already prepared object (returned as is).
        cfg: Simulation settings (V-HACD parameters and cache folder).

    Returns:
        The prepared object.
    """
    if isinstance(obj, PreparedObject):
        return obj
    vertices, faces = mesh_arrays(obj)
    centre = vertices.mean(axis=0)
    # V-HACD voxelises the volume; on a flat or collinear mesh it never returns, so refuse one here
    thickness = float(np.linalg.svd(vertices - centre, compute_uv=False)[-1]) / np.sqrt(len(vertices))
    if len(vertices) < 4 or thickness < MIN_THICKNESS_M:
        raise ValueError(f"the object encloses no volume (its thinnest extent is {1e3 * thickness:.3g} mm): V-HACD "
                         "cannot decompose it, so it cannot be simulated")  # fmt: skip
    path = _vhacd_file(vertices, faces, centre, cfg)
    return PreparedObject(vhacd_path=path, centre=tuple(float(c) for c in centre), vertices=vertices, faces=faces)


def crop_hand_faces(
    obj_vertices: Float[np.ndarray, "num_obj_verts 3"],
    obj_faces: Int[np.ndarray, "num_obj_faces 3"],
    hand_verts: Float[np.ndarray, "*batch num_verts 3"],
    hand_faces: Int[np.ndarray, "num_faces 3"],
    max_dist_m: float,
) -> list[Int[np.ndarray, "num_kept 3"]]:
    """Keep the hand triangles with a vertex within ``max_dist_m`` of the object (or inside it).

    Args:
        obj_vertices: Object vertices, metres.
        obj_faces: Object faces.
        hand_verts: Posed hand vertices of one or several hands, same frame.
        hand_faces: Hand faces.
        max_dist_m: Distance bound, metres.

    Returns:
        One face array per hand (a list of length 1 for ``(V, 3)`` input).
    """
    hv = as_float64(hand_verts)
    hv3 = hv.reshape(-1, hv.shape[-2], 3)
    hf = as_int64(hand_faces)
    sdf, _, _ = signed_distance(hv3.reshape(-1, 3), as_float64(obj_vertices), as_int64(obj_faces))
    near = sdf.reshape(hv3.shape[0], -1) <= max_dist_m  # (K, V): inside or close
    return [hf[near[k][hf].any(axis=1)] for k in range(hv3.shape[0])]


class _MeshLists(threading.local):
    """The Python lists a hand mesh is handed to pybullet in, reused from call to call (one set per thread).

    pybullet 3.2.7's ``createCollisionShape(vertices=..., indices=...)`` keeps a reference to the sequences it is
    given and never releases it: the outer vertex list, every ``[x, y, z]`` list in it and the index list (not the
    numbers in them). Fresh lists per simulation leaked about 0.7 MB each, enough for a synthesis worker to grow
    past 12 GB over a few tens of thousands of runs. Filling the same list objects in place leaks nothing and hands
    pybullet the very same numbers."""

    def __init__(self) -> None:
        self.rows: list[list[float]] = []
        self.vertices: list[list[float]] = []
        self.indices: list[int] = []

    def fill(self, vertices: np.ndarray, faces: np.ndarray) -> tuple[list[list[float]], list[int]]:
        for _ in range(len(vertices) - len(self.rows)):
            self.rows.append([0.0, 0.0, 0.0])
        for row, xyz in zip(self.rows, vertices.tolist()):
            row[:] = xyz
        self.vertices[:] = self.rows[: len(vertices)]
        self.indices[:] = faces.reshape(-1).tolist()
        return self.vertices, self.indices


_mesh_lists = _MeshLists()


def _simulate(
    prepared: PreparedObject,
    hand_verts: np.ndarray,
    hand_faces: np.ndarray,
    cfg: SimConfig,
    start_shift_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    start_quat_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
) -> float:
    """Run the test in a fresh DIRECT client; return the displacement in metres (worst case if strict).

    ``start_shift_m`` and ``start_quat_xyzw`` move the object's start pose (a translation of its centre and a
    rotation about it); the displacement is measured from that start.
    """
    p = _pybullet()
    cid = p.connect(p.DIRECT)
    try:
        p.resetSimulation(physicsClientId=cid)
        p.setPhysicsEngineParameter(
            enableFileCaching=0, numSolverIterations=cfg.solver_iterations, fixedTimeStep=cfg.dt,
            deterministicOverlappingPairs=1, physicsClientId=cid,
        )  # fmt: skip
        if len(hand_faces):
            vertices, indices = _mesh_lists.fill(hand_verts, hand_faces)
            hand_shape = p.createCollisionShape(
                p.GEOM_MESH, vertices=vertices, indices=indices,
                flags=p.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=cid,
            )  # fmt: skip
            hand_body = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=hand_shape, physicsClientId=cid)
            p.changeDynamics(
                hand_body, -1, lateralFriction=cfg.hand_friction, restitution=cfg.hand_restitution,
                physicsClientId=cid,
            )  # fmt: skip
        obj_shape = p.createCollisionShape(p.GEOM_MESH, fileName=prepared.vhacd_path, physicsClientId=cid)
        if obj_shape < 0:
            raise RuntimeError(f"pybullet could not load {prepared.vhacd_path}")
        start = np.asarray(prepared.centre, dtype=np.float64) + np.asarray(start_shift_m, dtype=np.float64)
        obj_body = p.createMultiBody(
            baseMass=cfg.object_mass_kg, baseCollisionShapeIndex=obj_shape, basePosition=start.tolist(),
            baseOrientation=list(start_quat_xyzw), physicsClientId=cid,
        )  # fmt: skip
        p.changeDynamics(
            obj_body, -1, lateralFriction=cfg.object_friction, restitution=cfg.object_restitution,
            physicsClientId=cid,
        )  # fmt: skip
        if cfg.strict:
            directions, steps = AXIS_DIRECTIONS, cfg.strict_steps
        else:
            directions, steps = (cfg.gravity_dir,), cfg.steps
        state = p.saveState(physicsClientId=cid) if len(directions) > 1 else None
        worst = 0.0
        for i, direction in enumerate(directions):
            if state is not None and i > 0:
                p.restoreState(stateId=state, physicsClientId=cid)
            d = np.asarray(direction, dtype=np.float64)
            g = cfg.gravity_m_s2 * d / np.linalg.norm(d)
            p.setGravity(*g.tolist(), physicsClientId=cid)
            for _ in range(steps):
                p.stepSimulation(physicsClientId=cid)
            pos, _ = p.getBasePositionAndOrientation(obj_body, physicsClientId=cid)
            disp = float(np.linalg.norm(np.asarray(pos) - start))
            if not np.isfinite(disp):
                raise RuntimeError("non-finite object position")
            worst = max(worst, disp)
        return worst
    finally:
        p.disconnect(physicsClientId=cid)


def simulate_prepared(
    prepared: PreparedObject,
    hand_verts: np.ndarray,
    faces: np.ndarray,
    cfg: SimConfig,
    start_shift_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
    start_quat_xyzw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
) -> float:
    """Simulate one grasp of a prepared object (hand faces as given, no cropping) and return the displacement, cm.

    Args:
        prepared: The object, from :func:`prepare_object`.
        hand_verts: Posed hand vertices in the object frame, metres.
        faces: The hand faces to collide with (already cropped, if wanted).
        cfg: Simulation settings (its ``crop_hand_faces_m`` and ``vhacd`` are not used here).
        start_shift_m: Translation of the object's start position, metres.
        start_quat_xyzw: Rotation of the object about its centre at the start (pybullet's x, y, z, w order).

    Returns:
        The displacement from the start, cm; ``cfg.failure_cm`` (logged) when pybullet fails.
    """
    try:
        return 100.0 * _simulate(prepared, hand_verts, faces, cfg, start_shift_m, start_quat_xyzw)
    except MissingExtraError:  # not a bad mesh: the user must install the extra
        raise
    except Exception as err:  # pybullet raises plain errors on bad meshes
        logger.warning("simulation failed (%s: %s); reporting %.3g cm", type(err).__name__, err, cfg.failure_cm)
        return float(cfg.failure_cm)


def simulation_displacement(
    obj_vertices: Float[np.ndarray, "num_obj_verts 3"] | PreparedObject,
    obj_faces: Int[np.ndarray, "num_obj_faces 3"] | None,
    hand_verts: Float[np.ndarray, "num_verts 3"] | torch.Tensor,
    hand_faces: Int[np.ndarray, "num_faces 3"] | torch.Tensor,
    cfg: SimConfig = SimConfig(),
) -> float:
    """Simulate one grasp and return how far the object moved, cm.

    Args:
        obj_vertices: Object vertices in the object frame, metres (or a ``PreparedObject``, in
            which case ``obj_faces`` is ignored and may be None).
        obj_faces: Object faces (outward winding).
        hand_verts: Posed hand vertices in the object frame, metres.
        hand_faces: Hand faces (closed or open; the hand is a static concave trimesh).
        cfg: Simulation settings.

    Returns:
        The displacement of the object's base in cm (worst of six directions if ``cfg.strict``);
        ``cfg.failure_cm`` if V-HACD or the simulation fails (logged).
    """
    hv = as_float64(hand_verts)
    hf = as_int64(hand_faces)
    try:
        if isinstance(obj_vertices, PreparedObject):
            prepared = obj_vertices
        else:
            if obj_faces is None:
                raise ValueError("obj_faces is required unless a PreparedObject is given")
            prepared = prepare_object((obj_vertices, obj_faces), cfg)
    except MissingExtraError:  # not a bad mesh: the user must install the extra
        raise
    except Exception as err:
        logger.warning("V-HACD failed (%s: %s); reporting %.3g cm", type(err).__name__, err, cfg.failure_cm)
        return float(cfg.failure_cm)
    if cfg.crop_hand_faces_m is not None:
        hf = crop_hand_faces(prepared.vertices, prepared.faces, hv, hf, cfg.crop_hand_faces_m)[0]
    return simulate_prepared(prepared, hv, hf, cfg)


def _worker(args: tuple[PreparedObject, np.ndarray, np.ndarray, SimConfig]) -> float:
    """Pool entry point (module level, so it pickles under ``spawn``)."""
    return simulate_prepared(*args)


def simulation_displacements(
    obj: MeshLike | PreparedObject,
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
    hand_faces: Int[np.ndarray, "num_faces 3"] | torch.Tensor,
    cfg: SimConfig = SimConfig(),
    workers: int = 0,
    progress: bool = False,
) -> Float[np.ndarray, " num_grasps"]:
    """Simulate several grasps of one object (one V-HACD), optionally in worker processes.

    Args:
        obj: The object (``ObjectMesh``, ``(vertices, faces)`` in metres, or ``PreparedObject``).
        hand_verts: Posed hand vertices of ``num_grasps`` hands in the object frame, metres.
        hand_faces: Hand faces shared by all hands.
        cfg: Simulation settings.
        workers: Number of worker processes (``spawn`` start method); 0 or 1 runs in this process.
        progress: Show a tqdm progress bar.

    Returns:
        Displacements in cm, ``cfg.failure_cm`` for failed grasps (logged).
    """
    hv = as_float64(hand_verts)
    if hv.ndim != 3 or hv.shape[-1] != 3:
        raise ValueError(f"hand_verts must be (num_grasps, num_verts, 3), got {hv.shape}")
    hf = as_int64(hand_faces)
    k = hv.shape[0]
    try:
        prepared = prepare_object(obj, cfg)
    except MissingExtraError:  # not a bad mesh: the user must install the extra
        raise
    except Exception as err:
        logger.warning("V-HACD failed (%s: %s); reporting %.3g cm", type(err).__name__, err, cfg.failure_cm)
        return np.full(k, float(cfg.failure_cm))
    if cfg.crop_hand_faces_m is not None and k:
        faces = crop_hand_faces(prepared.vertices, prepared.faces, hv, hf, cfg.crop_hand_faces_m)
    else:
        faces = [hf] * k
    jobs: list[Any] = [(prepared, hv[i], faces[i], cfg) for i in range(k)]
    if workers <= 1 or k <= 1:
        return np.array([simulate_prepared(*j) for j in tqdm(jobs, disable=not progress, desc="SD")], dtype=np.float64)
    it = process_map(_worker, jobs, min(workers, k), chunksize=max(1, k // (4 * workers)))
    out = list(tqdm(it, total=k, disable=not progress, desc="SD"))
    return np.array(out, dtype=np.float64)
