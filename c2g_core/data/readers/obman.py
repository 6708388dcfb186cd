"""Reader for ObMan (Hasson et al., CVPR 2019): meta pickles + ShapeNet meshes → :class:`GraspSample`.

On disk: ``<root>/<split>/meta/%08d.pkl`` (one dict per rendered image) and the user's
``<shapenet_root>/<class_id>/<sample_id>/models/model_normalized.obj``. The meta pickles are read **only** through a
restricted unpickler that resolves numpy array/scalar reconstruction and a few builtin containers; any other global
(e.g. ``os.system`` in a tampered file) is refused before anything runs.

Frames. ``verts_3d`` (hand) and ``affine_transform @ [v, 1]`` (object, ``v`` the ``model_normalized`` vertices) are
in Blender's world frame, metres. ``affine_transform`` includes ``obj_scale`` (its 3×3 block has column norms equal to
``obj_scale``; a block with unit columns is pre-multiplied by ``obj_scale``). The sample is written in one of:

* ``frame="object"`` (default): the object's own ShapeNet axes (the world frame rotated back by the rotation factor
  of ``affine_transform``), so every grasp of one ShapeNet model shares its frame, like C2G-Synth;
* ``frame="camera"``: ObMan's camera axes, ``cam_extr = diag(1, -1, -1)`` (the frame the ObMan baselines use).

Either way the origin is moved to the object's bounding-box centre (c2g's object frame) and the hand moves with it.

MANO parameters. The files hold no MANO global rotation or translation, so they are recovered by fitting: the
articulation is ``pca_pose @ hands_components`` (flat-hand-mean convention), the hand is posed with zero global
rotation and translation (``v0``, root joint ``J0``, betas 0), a Kabsch fit gives ``v ≈ R v0 + t_k``, and
``transl = t_k + R J0 - J0``. When the mean residual exceeds ``max_fit_residual`` the loader retries with
``hands_mean`` added and with the file's ``hand_pose``; if every variant fails it raises :class:`HandFitError`
naming the file and the residuals. ``hand_verts`` of the sample are the file's own vertices (moved into the frame);
the recovered parameters reproduce them within the reported residual.

GT contact is c2g's paper definition ``1 - tanh(100 d)`` at ``num_points`` seeded, area-weighted surface samples.
"""

from __future__ import annotations

import dataclasses
import io
import logging
from collections import OrderedDict
from collections.abc import Callable
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
import torch
import trimesh

from c2g_core.data.formats import (
    DatasetFormatError,
    DatasetNotFoundError,
    HandFitError,
    fit_rigid,
    polar_rotation,
    rotation_to_axis_angle,
)
from c2g_core.geometry.contact import compute_contact_map
from c2g_core.geometry.repair import clean_mesh
from c2g_core.geometry.rotations import axis_angle_to_matrix
from c2g_core.geometry.sampling import sample_surface_points
from c2g_core.hand.mano import RestrictedUnpickler, UnsafePickleError, numpy_reconstruct
from c2g_core.hand.model import HandModel
from c2g_core.structs import GraspSample

logger = logging.getLogger(__name__)

OBMAN_CAM_EXTR = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
"""Rotation of ObMan's camera extrinsic (no translation): flips y and z of the Blender world."""

REQUIRED_META_KEYS = ("verts_3d", "pca_pose", "affine_transform", "obj_scale", "class_id", "sample_id")
"""Meta keys the reader needs; the others (rendering, depth ranges, GraspIt metrics) are ignored."""

DEFAULT_MAX_FIT_RESIDUAL = 0.002
"""Largest accepted mean vertex residual of the MANO refit, metres."""

SPLITS = ("train", "val", "test")

_SAFE_BUILTINS = frozenset(
    {"dict", "list", "tuple", "set", "frozenset", "str", "bytes", "bytearray", "float", "int", "bool", "complex"}
)


class UnsafeDatasetPickleError(UnsafePickleError, DatasetFormatError):
    """A dataset pickle references a global outside the allowed list; nothing was executed."""


def _numpy_scalar():
    try:
        from numpy._core.multiarray import scalar  # noqa: PLC0415
    except ImportError:  # numpy < 2
        from numpy.core.multiarray import scalar  # type: ignore[no-redef]  # noqa: PLC0415
    return scalar


def _numpy_frombuffer():
    try:
        from numpy._core.numeric import _frombuffer  # noqa: PLC0415
    except ImportError:  # numpy < 2
        from numpy.core.numeric import _frombuffer  # type: ignore[no-redef]  # noqa: PLC0415
    return _frombuffer


def _data_global(module: str, name: str):
    """The globals a plain numpy/builtins pickle may use (a narrower list than MANO's: no chumpy, no scipy)."""
    if module in ("numpy.core.multiarray", "numpy._core.multiarray"):
        if name == "_reconstruct":
            return numpy_reconstruct()
        if name == "scalar":
            return _numpy_scalar()
    if module in ("numpy.core.numeric", "numpy._core.numeric") and name == "_frombuffer":
        return _numpy_frombuffer()
    if module == "numpy" and name == "ndarray":
        return np.ndarray
    if module == "numpy" and name == "dtype":
        return np.dtype
    if module == "_codecs" and name == "encode":  # protocol-2 bytes
        import _codecs  # noqa: PLC0415

        return _codecs.encode
    if module in ("builtins", "__builtin__") and name in _SAFE_BUILTINS:
        import builtins  # noqa: PLC0415

        return getattr(builtins, name)
    return None


class DataUnpickler(RestrictedUnpickler):
    """Unpickler for dataset files: numpy arrays and scalars, builtin containers, nothing else."""

    def __init__(self, file: io.BufferedIOBase, *, source: str) -> None:
        super().__init__(file, encoding="latin1")
        self.source = source

    def find_class(self, module: str, name: str):  # noqa: D102
        obj = _data_global(module, name)
        if obj is None:
            raise UnsafeDatasetPickleError(
                f"{self.source}: refusing to load global '{module}.{name}'. A dataset pickle only holds numpy arrays, "
                "numbers, strings and containers; this file is not one, or it was tampered with. Nothing was executed."
            )
        return obj


def read_data_pickle(path: str | Path) -> object:
    """Load a data-only pickle (numpy arrays, numbers, strings, containers) without running any code.

    Raises:
        DatasetNotFoundError: The file does not exist.
        UnsafeDatasetPickleError: The pickle references any other global.
        DatasetFormatError: The file is truncated or not a pickle.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetNotFoundError(f"{path}: no such file")
    raw = path.read_bytes()
    try:
        return DataUnpickler(io.BytesIO(raw), source=str(path)).load()
    except UnsafeDatasetPickleError:
        raise
    except Exception as err:  # truncated or corrupt pickles raise many types
        raise DatasetFormatError(f"{path}: not a readable pickle ({type(err).__name__}: {err})") from err


@dataclasses.dataclass(frozen=True)
class ObManMeta:
    """The fields of one ObMan meta pickle that the reader uses (Blender world frame, metres)."""

    path: Path
    verts_3d: np.ndarray
    """(V, 3) float64 right-hand vertices."""
    pca_pose: np.ndarray
    """(45,) PCA coefficients of the flat-mean articulation."""
    hand_pose: np.ndarray | None
    """(45,) axis-angle articulation if the file has it."""
    affine_transform: np.ndarray
    """(4, 4) model_normalized → world, scale included."""
    obj_scale: float
    class_id: str
    sample_id: str
    obj_path: str | None
    side: str


def _array(meta: dict, key: str, shape: tuple[int, ...] | None, path: Path) -> np.ndarray:
    try:
        arr = np.asarray(meta[key], dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise DatasetFormatError(f"{path}: key '{key}' is not numeric ({err})") from err
    if shape is not None and arr.shape != shape:
        raise DatasetFormatError(f"{path}: key '{key}' has shape {arr.shape}, expected {shape}")
    if not np.isfinite(arr).all():
        raise DatasetFormatError(f"{path}: key '{key}' holds non-finite values")
    return arr


def read_obman_meta(path: str | Path) -> ObManMeta:
    """Read and validate one ``meta/%08d.pkl`` through the restricted unpickler.

    Raises:
        UnsafeDatasetPickleError: The pickle asks for a global outside the allowed list (nothing runs).
        DatasetFormatError: Not a dict, a required key is missing, or a value has the wrong shape or type.
    """
    path = Path(path)
    meta = read_data_pickle(path)
    if not isinstance(meta, dict):
        raise DatasetFormatError(f"{path}: an ObMan meta pickle holds a dict, this one holds {type(meta).__name__}")
    missing = [k for k in REQUIRED_META_KEYS if k not in meta]
    if missing:
        raise DatasetFormatError(f"{path}: ObMan meta lacks the keys {missing} (has {sorted(map(str, meta))})")
    verts = _array(meta, "verts_3d", None, path)
    if verts.ndim != 2 or verts.shape[1] != 3:
        raise DatasetFormatError(f"{path}: 'verts_3d' has shape {verts.shape}, expected (num_verts, 3)")
    hand_pose = _array(meta, "hand_pose", None, path).ravel() if "hand_pose" in meta else None
    if hand_pose is not None and hand_pose.shape[0] == 48:  # GraspIt's 48-D mano_pose: drop the global part
        hand_pose = hand_pose[3:]
    if hand_pose is not None and hand_pose.shape != (45,):
        raise DatasetFormatError(f"{path}: 'hand_pose' has {hand_pose.shape[0]} values, expected 45")
    scale = _array(meta, "obj_scale", None, path)
    if scale.size != 1 or not scale.ravel()[0] > 0:
        raise DatasetFormatError(f"{path}: 'obj_scale' must be one positive number, got {meta['obj_scale']!r}")
    for key in ("class_id", "sample_id"):
        if not isinstance(meta[key], str) or not meta[key]:
            raise DatasetFormatError(f"{path}: '{key}' must be a non-empty string, got {meta[key]!r}")
    obj_path = meta.get("obj_path")
    if obj_path is not None and not isinstance(obj_path, str):
        raise DatasetFormatError(f"{path}: 'obj_path' must be a string, got {type(obj_path).__name__}")
    return ObManMeta(
        path=path,
        verts_3d=verts,
        pca_pose=_array(meta, "pca_pose", None, path).ravel(),
        hand_pose=hand_pose,
        affine_transform=_array(meta, "affine_transform", (4, 4), path),
        obj_scale=float(scale.ravel()[0]),
        class_id=meta["class_id"],
        sample_id=meta["sample_id"],
        obj_path=obj_path,
        side=str(meta.get("side", "right")),
    )


def shapenet_model_paths(meta: ObManMeta, shapenet_root: str | Path) -> list[Path]:
    """Candidate mesh files of a sample under the user's ShapeNetCore.v2 root, best first.

    The authors' absolute ``obj_path`` (``/sequoia/.../ShapeNetCore.v2/<class>/<sample>/models/<file>``) is rewritten
    to ``<shapenet_root>/<class>/<sample>/models/<file>``; ``model_normalized.obj`` is the fallback.
    """
    root = Path(shapenet_root)
    models = root / meta.class_id / meta.sample_id / "models"
    candidates = []
    if meta.obj_path:
        parts = Path(meta.obj_path).parts
        tail = Path(*parts[-4:]) if len(parts) >= 4 else Path(parts[-1])
        rewritten = root / tail if len(parts) >= 4 else models / tail
        candidates += [rewritten.with_suffix(".obj"), rewritten]
    candidates.append(models / "model_normalized.obj")
    return list(dict.fromkeys(candidates))


def load_shapenet_mesh(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a ShapeNet model (``.obj``, or the obman ``model_normalized.pkl`` cache) as (vertices, faces).

    Vertices are merged and degenerate faces dropped; the winding is made consistent (ShapeNet's is not), so face
    normals point outward where the surface allows.

    Raises:
        DatasetFormatError: The file cannot be read or holds no faces.
    """
    path = Path(path)
    if path.suffix == ".pkl":
        data = read_data_pickle(path)
        if not isinstance(data, dict) or "vertices" not in data or "faces" not in data:
            raise DatasetFormatError(f"{path}: expected a dict with 'vertices' and 'faces'")
        mesh = trimesh.Trimesh(np.asarray(data["vertices"]), np.asarray(data["faces"]), process=False)
    else:
        try:
            mesh = trimesh.load(str(path), process=False, force="mesh", skip_materials=True)
        except Exception as err:  # trimesh raises many error types on malformed files
            raise DatasetFormatError(f"{path}: cannot read the mesh ({type(err).__name__}: {err})") from err
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise DatasetFormatError(f"{path}: the file holds no triangle faces")
    mesh = clean_mesh(mesh)
    if len(mesh.faces) == 0:
        raise DatasetFormatError(f"{path}: no valid faces after removing degenerate triangles")
    trimesh.repair.fix_winding(mesh)
    return np.array(mesh.vertices, dtype=np.float64), np.array(mesh.faces, dtype=np.int64)


class ObManRecord(NamedTuple):
    """One ObMan sample with its provenance."""

    sample: GraspSample
    meta_path: Path
    mesh_path: Path
    fit_residual: float
    """Mean vertex residual of the MANO refit, metres."""
    convention: str
    """Which articulation fitted: `"pca"`, `"pca+mean"`, `"hand_pose"` or `"hand_pose+mean"`."""


def _world_to_frame(meta: ObManMeta, frame: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, t, R_f): object vertices map to the world by ``v @ M.T + t``; ``R_f`` rotates the world into ``frame``."""
    m = meta.affine_transform[:3, :3].copy()
    cols = np.linalg.norm(m, axis=0)
    if np.allclose(cols, 1.0, rtol=1e-3) and abs(meta.obj_scale - 1.0) > 1e-3:
        m = m * meta.obj_scale  # a scale-free affine: apply obj_scale first (as some obman forks do)
    if np.linalg.det(m) <= 0:
        raise DatasetFormatError(f"{meta.path}: 'affine_transform' is singular or mirrors the object")
    if frame == "object":
        r_f = polar_rotation(m).T
    elif frame == "camera":
        r_f = OBMAN_CAM_EXTR
    else:
        raise ValueError(f"frame must be 'object' or 'camera', got {frame!r}")
    return m, meta.affine_transform[:3, 3], r_f


def fit_mano_to_vertices(
    hand: HandModel, verts: np.ndarray, articulation: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """Recover MANO's global rotation and translation of ``verts`` for a known absolute articulation.

    Args:
        hand: The hand model the vertices came from.
        verts: (V, 3) posed hand vertices, metres.
        articulation: (45,) absolute axis-angle articulation (no ``hands_mean`` is added).

    Returns:
        ``(global_orient (3,), transl (3,), mean residual in metres)``, betas 0.
    """
    dtype = hand.v_template.dtype
    aa = torch.cat([torch.zeros(3, dtype=dtype), torch.as_tensor(articulation, dtype=dtype)]).reshape(16, 3)
    with torch.no_grad():
        out = hand.forward_rotmats(axis_angle_to_matrix(aa)[None])
    v0 = out.vertices[0].double().numpy()
    j0 = out.joints[0, 0].double().numpy()
    fit = fit_rigid(v0, verts)
    transl = fit.t + fit.R @ j0 - j0
    return rotation_to_axis_angle(fit.R), transl, fit.residual


def read_obman_sample(
    meta_path: str | Path,
    shapenet_root: str | Path,
    hand: HandModel,
    *,
    num_points: int = 2048,
    seed: int = 0,
    frame: Literal["object", "camera"] = "object",
    max_fit_residual: float = DEFAULT_MAX_FIT_RESIDUAL,
    hands_mean: np.ndarray | None = None,
    mesh_loader: Callable[[Path], tuple[np.ndarray, np.ndarray]] = load_shapenet_mesh,
) -> ObManRecord:
    """Read one ObMan sample as a :class:`GraspSample` (see the module docstring for frames and the refit).

    Args:
        meta_path: A ``meta/%08d.pkl`` file.
        shapenet_root: The user's ``ShapeNetCore.v2`` folder.
        hand: The user's MANO model (``load_mano(path, flat_hand_mean=True)``); its vertex count must match.
        num_points: Object surface samples.
        seed: Sampling seed (equal seeds give equal points).
        frame: ``"object"`` (the ShapeNet model's axes) or ``"camera"`` (ObMan's camera axes).
        max_fit_residual: Largest accepted mean refit residual, metres.
        hands_mean: MANO's ``hands_mean`` for the retry, when ``hand`` was loaded with ``flat_hand_mean=True``.
        mesh_loader: Reads a mesh file as (vertices, faces); lets a dataset cache meshes.

    Raises:
        DatasetFormatError: Malformed meta pickle or mesh (the message names the file).
        UnsafeDatasetPickleError: The meta pickle is not data-only (nothing is executed).
        DatasetNotFoundError: The ShapeNet model is missing.
        HandFitError: No articulation convention reproduces ``verts_3d`` within ``max_fit_residual``.
    """
    meta = read_obman_meta(meta_path)
    if meta.side != "right":
        raise DatasetFormatError(f"{meta.path}: side is {meta.side!r}; c2g reads right hands only")
    if meta.verts_3d.shape[0] != hand.num_verts:
        raise DatasetFormatError(
            f"{meta.path}: 'verts_3d' has {meta.verts_3d.shape[0]} vertices but the hand model '{hand.name}' has "
            f"{hand.num_verts}. ObMan needs the MANO model it was made with: load_mano('MANO_RIGHT.pkl', "
            "flat_hand_mean=True)."
        )
    mesh_path = next((p for p in shapenet_model_paths(meta, shapenet_root) if p.is_file()), None)
    if mesh_path is None:
        tried = ", ".join(str(p) for p in shapenet_model_paths(meta, shapenet_root))
        raise DatasetNotFoundError(
            f"{meta.path}: ShapeNet model {meta.class_id}/{meta.sample_id} not found (tried {tried})"
        )
    v_model, faces = mesh_loader(mesh_path)

    m, t, r_f = _world_to_frame(meta, frame)
    obj = (v_model @ m.T + t) @ r_f.T  # (Vo, 3) frame axes, world origin
    centre = 0.5 * (obj.min(0) + obj.max(0))
    obj = obj - centre
    hand_verts = meta.verts_3d @ r_f.T - centre

    # MANO refit: try the conventions in order until one reproduces the vertices.
    k = hand.hands_components.shape[0]
    comps = hand.hands_components.double().numpy()
    mean = hand.hands_mean.double().numpy() if not hand.flat_hand_mean else hands_mean
    variants: list[tuple[str, np.ndarray]] = [("pca", meta.pca_pose[:k] @ comps)]
    if meta.hand_pose is not None:
        variants.append(("hand_pose", meta.hand_pose))
    if mean is not None and np.any(np.asarray(mean) != 0):
        variants += [(name + "+mean", theta + np.asarray(mean, dtype=np.float64)) for name, theta in list(variants)]
    residuals: dict[str, float] = {}
    chosen = None
    for name, theta in variants:
        global_orient, transl, residual = fit_mano_to_vertices(hand, hand_verts, theta)
        residuals[name] = residual
        if residual <= max_fit_residual:
            chosen = (name, theta, global_orient, transl, residual)
            break
    if chosen is None:
        listed = ", ".join(f"{n}: {r * 1000:.2f} mm" for n, r in residuals.items())
        raise HandFitError(
            f"{meta.path}: the MANO refit of 'verts_3d' fails (mean residual {listed}; limit "
            f"{max_fit_residual * 1000:.2f} mm). The hand model '{hand.name}' is not the MANO model of this data, "
            "or the pose convention differs."
        )
    name, theta, global_orient, transl, residual = chosen

    samples = sample_surface_points(obj, faces, num_points, seed=seed)
    points = samples.points.astype(np.float32)
    verts32 = hand_verts.astype(np.float32)
    contact = compute_contact_map(torch.from_numpy(points)[None], torch.from_numpy(verts32)[None])[0].numpy()
    sample = GraspSample(
        points=points,
        normals=samples.normals.astype(np.float32),
        contact=contact.astype(np.float32),
        global_orient=global_orient.astype(np.float32),
        hand_pose=np.asarray(theta, dtype=np.float32),
        transl=transl.astype(np.float32),
        hand_verts=verts32,
    )
    return ObManRecord(sample, meta.path, mesh_path, residual, name)


class ObManDataset(torch.utils.data.Dataset):
    """ObMan as a torch ``Dataset`` of :class:`GraspSample` (one per meta pickle, sorted by file name).

    Args:
        root: The ObMan folder holding ``train/``, ``val/``, ``test/`` (used as given).
        shapenet_root: The user's ``ShapeNetCore.v2`` folder.
        hand: The user's MANO model (``load_mano(path, flat_hand_mean=True)``).
        split: ``"train"``, ``"val"`` or ``"test"``.
        num_points: Object surface samples per item.
        seed: Sampling seed.
        frame: ``"object"`` or ``"camera"`` (see the module docstring).
        max_fit_residual: Largest accepted mean MANO refit residual, metres.
        hands_mean: MANO's ``hands_mean`` for the refit retry when ``hand`` is flat.
        transform: Optional ``GraspSample -> GraspSample`` applied to each item (e.g. augmentation).
        mesh_cache_size: ShapeNet meshes kept in memory (many images share one model).
    """

    def __init__(
        self,
        root: str | Path,
        shapenet_root: str | Path,
        hand: HandModel,
        split: str = "train",
        *,
        num_points: int = 2048,
        seed: int = 0,
        frame: Literal["object", "camera"] = "object",
        max_fit_residual: float = DEFAULT_MAX_FIT_RESIDUAL,
        hands_mean: np.ndarray | None = None,
        transform: Callable[[GraspSample], GraspSample] | None = None,
        mesh_cache_size: int = 64,
    ) -> None:
        if split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
        self.meta_dir = Path(root) / split / "meta"
        if not self.meta_dir.is_dir():
            raise DatasetNotFoundError(
                f"{self.meta_dir}: no ObMan meta folder. Give the unzipped 'obman' folder that holds "
                "train/, val/ and test/ (ObMan is distributed by its authors on request)."
            )
        self.meta_paths = sorted(self.meta_dir.glob("*.pkl"))
        if not self.meta_paths:
            raise DatasetNotFoundError(f"{self.meta_dir}: no meta pickles (*.pkl)")
        self.shapenet_root = Path(shapenet_root)
        if not self.shapenet_root.is_dir():
            raise DatasetNotFoundError(f"{self.shapenet_root}: ShapeNetCore.v2 folder not found")
        self.hand = hand
        self.num_points = num_points
        self.seed = seed
        self.frame = frame
        self.max_fit_residual = max_fit_residual
        self.hands_mean = hands_mean
        self.transform = transform
        self._mesh_cache: OrderedDict[Path, tuple[np.ndarray, np.ndarray]] = OrderedDict()
        self._mesh_cache_size = mesh_cache_size

    def __len__(self) -> int:
        return len(self.meta_paths)

    def _load_mesh(self, path: Path) -> tuple[np.ndarray, np.ndarray]:
        if path in self._mesh_cache:
            self._mesh_cache.move_to_end(path)
            return self._mesh_cache[path]
        mesh = load_shapenet_mesh(path)
        self._mesh_cache[path] = mesh
        while len(self._mesh_cache) > self._mesh_cache_size:
            self._mesh_cache.popitem(last=False)
        return mesh

    def read(self, index: int) -> ObManRecord:
        """The sample ``index`` with its provenance and refit residual (no ``transform``)."""
        return read_obman_sample(
            self.meta_paths[index], self.shapenet_root, self.hand, num_points=self.num_points, seed=self.seed,
            frame=self.frame, max_fit_residual=self.max_fit_residual, hands_mean=self.hands_mean,
            mesh_loader=self._load_mesh,
        )  # fmt: skip

    def __getitem__(self, index: int) -> GraspSample:
        sample = self.read(index).sample
        return self.transform(sample) if self.transform is not None else sample
