"""Reader for ContactPose (Brahmbhatt et al., ECCV 2020): MANO fits + thermal contact → :class:`GraspSample`.

On disk: ``<root>/full{P}_{intent}/{object}/`` holds ``annotations.json``, ``mano_fits_15.json`` and
``{object}.ply`` (object mesh in the object frame, metres, thermal contact in the vertex colours). The reader follows
the official ContactOpt / Contact2Grasp preprocessing:

* Filtering: grasps whose valid hands are exactly the right hand; the folders ``hands`` and ``palm_print`` and the
  objects ``bowl`` and ``binoculars`` are dropped. Split by object: ``TEST_OBJECTS`` = mug, toothpaste, flashlight,
  stapler; ``TRAIN_OBJECTS`` = the other 19 of Contact2Grasp's list (objects outside both lists are skipped).
* Hand: ``pose`` = 3 global axis-angle + 15 PCA coefficients with ``flat_hand_mean=False`` and the subject's betas;
  object-frame vertices ``oTh · inv(mTc) · MANO(pose, betas)`` (``oTh = I`` unless the hand is ``moving``, then
  ``inv(hTo)`` of frame ``frame_index``).
* Contact: red channel / 255; 0 means "not observed" and stays 0; the non-zero values go through
  :func:`fit_sigmoid` (min → 0.05, max → 0.95).

The sample's points are ``num_points`` mesh *vertices* drawn with ``numpy.random.default_rng(seed)`` (without
replacement when the mesh has enough vertices), as ContactOpt samples vertex indices, so each point carries its own
measured contact (no interpolation); normals are the area-weighted vertex normals. With the default seed every grasp
of one object uses the same vertices.

Frame and parameters: the object is moved to its bounding-box centre (c2g's object frame), the hand with it.
``hand_verts`` are the subject's hand (its betas). GraspSample carries no betas, so the parameters are c2g's
mean-shape ones: ``global_orient`` and the absolute articulation ``hand_pose`` are exact, and ``transl`` is the
least-squares translation of the mean-shape hand onto the subject's hand (exact when the betas are zero).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import re
from collections.abc import Callable
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
import torch
import trimesh

from c2g_core.data.formats import (
    DatasetFormatError,
    DatasetNotFoundError,
    quaternion_wxyz_to_matrix,
    rotation_to_axis_angle,
)
from c2g_core.geometry.normals import vertex_normals
from c2g_core.geometry.rotations import axis_angle_to_matrix
from c2g_core.hand.model import HandModel
from c2g_core.structs import GraspSample

logger = logging.getLogger(__name__)

CONTACTPOSE_OBJECTS = (
    "apple", "banana", "binoculars", "bowl", "camera", "cell_phone", "cup", "door_knob", "eyeglasses", "flashlight",
    "hammer", "headphones", "knife", "light_bulb", "mouse", "mug", "pan", "ps_controller", "scissors", "stapler",
    "toothbrush", "toothpaste", "utah_teapot", "water_bottle", "wine_glass",
)  # fmt: skip
"""The 25 ContactPose objects."""
EXCLUDED_FOLDERS = frozenset({"hands", "palm_print", "bowl", "binoculars"})
"""Object folders the official code drops (not objects, or absent from Contact2Grasp's list)."""
TEST_OBJECTS = ("mug", "toothpaste", "flashlight", "stapler")
"""Contact2Grasp's test objects (``TEST_OBJ_NAMES``; the paper says "cup", the code says mug)."""
TRAIN_OBJECTS = (
    "apple", "eyeglasses", "hammer", "cell_phone", "cup", "door_knob", "headphones", "knife", "mouse", "pan",
    "scissors", "toothbrush", "utah_teapot", "light_bulb", "wine_glass", "banana", "camera", "ps_controller",
    "water_bottle",
)  # fmt: skip
"""Contact2Grasp's 19 training objects."""
SIGMOID_A = 0.05
"""``fit_sigmoid`` maps the smallest observed contact to ``a`` and the largest to ``1 - a``."""

_GRASP_DIR = re.compile(r"^full(\d+)_(use|handoff)$")


def fit_sigmoid(raw: np.ndarray, a: float = SIGMOID_A) -> np.ndarray:
    """ContactOpt's ``fit_sigmoid``: a logistic through (min, a) and (max, 1 - a) over the non-zero values.

    Args:
        raw: Raw contact values in [0, 1]; 0 means "not observed".
        a: Target value of the smallest observed contact.

    Returns:
        Processed contact (float32): zeros stay 0, the others lie in [a, 1 - a].

    Raises:
        ValueError: No non-zero value, or all non-zero values are equal (the sigmoid is undefined).
    """
    raw = np.asarray(raw, dtype=np.float64)
    observed = raw > 0
    if not observed.any():
        raise ValueError("no observed (non-zero) contact value")
    x1, x2 = float(raw[observed].min()), float(raw[observed].max())
    if x2 <= x1:
        raise ValueError(f"all observed contact values equal {x1:.4g}; the sigmoid fit is undefined")
    y1, y2 = a, 1.0 - a
    l1, l2 = np.log((1 - y1) / y1), np.log((1 - y2) / y2)
    k = (l2 - l1) / (x1 - x2)
    mu = (x2 * l1 - x1 * l2) / (l1 - l2)
    out = np.where(observed, 1.0 / (1.0 + np.exp(-k * (raw - mu))), 0.0)
    return out.astype(np.float32)


def pose_to_matrix(pose: object, source: str) -> np.ndarray:
    """4×4 matrix of a ContactPose pose dict ``{"translation": [x, y, z], "rotation": [w, x, y, z]}``."""
    try:
        t = np.asarray(pose["translation"], dtype=np.float64)  # type: ignore[index]
        q = np.asarray(pose["rotation"], dtype=np.float64)  # type: ignore[index]
    except (TypeError, KeyError, ValueError) as err:
        raise DatasetFormatError(
            f"{source}: a pose must be {{'translation': [3], 'rotation': [4]}}, got {pose!r}"
        ) from err
    if t.shape != (3,) or q.shape != (4,) or not (np.isfinite(t).all() and np.isfinite(q).all()) or not q.any():
        raise DatasetFormatError(f"{source}: malformed pose {pose!r}")
    out = np.eye(4)
    out[:3, :3] = quaternion_wxyz_to_matrix(q)
    out[:3, 3] = t
    return out


def _read_json(path: Path) -> object:
    if not path.is_file():
        raise DatasetFormatError(f"{path}: missing (a ContactPose grasp folder needs it)")
    try:
        return json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise DatasetFormatError(f"{path}: not valid JSON ({err})") from err


@dataclasses.dataclass(frozen=True)
class ContactPoseGrasp:
    """One grasp folder ``full{participant}_{intent}/{object_name}``."""

    folder: Path
    participant: int
    intent: str
    object_name: str


def _valid_hands(annotations: object, path: Path) -> list[bool]:
    hands = annotations.get("hands") if isinstance(annotations, dict) else None
    if not isinstance(hands, list) or len(hands) != 2 or not all(isinstance(h, dict) and "valid" in h for h in hands):
        raise DatasetFormatError(f"{path}: 'hands' must be a list of 2 dicts (left, right) with 'valid'")
    return [bool(h["valid"]) for h in hands]


def list_contactpose_grasps(
    root: str | Path, split: Literal["train", "test", "all"] = "train"
) -> list[ContactPoseGrasp]:
    """List the right-hand-only grasps of a split, sorted by (participant, intent, object).

    Raises:
        DatasetNotFoundError: ``root`` has no ``full{P}_{intent}`` folders.
        DatasetFormatError: A grasp folder's ``annotations.json`` is missing or malformed.
    """
    if split not in ("train", "test", "all"):
        raise ValueError(f"split must be 'train', 'test' or 'all', got {split!r}")
    root = Path(root)
    if not root.is_dir():
        raise DatasetNotFoundError(f"{root}: ContactPose folder not found")
    keep = {"train": TRAIN_OBJECTS, "test": TEST_OBJECTS, "all": TRAIN_OBJECTS + TEST_OBJECTS}[split]
    session_dirs = [(m, d) for d in root.iterdir() if d.is_dir() and (m := _GRASP_DIR.match(d.name))]
    if not session_dirs:
        raise DatasetNotFoundError(
            f"{root}: no 'full<participant>_<use|handoff>' folders; give the ContactPose data root"
        )
    grasps = []
    for m, session in session_dirs:
        for obj_dir in sorted(p for p in session.iterdir() if p.is_dir()):
            name = obj_dir.name
            if name in EXCLUDED_FOLDERS:
                continue
            if name not in keep:
                if name not in CONTACTPOSE_OBJECTS:
                    logger.warning("%s: unknown ContactPose object %r skipped", obj_dir, name)
                continue
            ann_path = obj_dir / "annotations.json"
            if _valid_hands(_read_json(ann_path), ann_path) != [False, True]:
                continue
            grasps.append(ContactPoseGrasp(obj_dir, int(m.group(1)), m.group(2), name))
    grasps.sort(key=lambda g: (g.participant, g.intent, g.object_name))
    return grasps


def read_contact_ply(path: str | Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read ``{object}.ply`` as (vertices (V, 3) float64, faces (F, 3) int64, raw contact (V,) in [0, 1]).

    The vertex order of the file is kept (the colours belong to it); raw contact is the red channel / 255.

    Raises:
        DatasetFormatError: Missing file, unreadable PLY, no faces or no per-vertex colours.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetFormatError(f"{path}: missing (the object mesh with the contact map)")
    try:
        mesh = trimesh.load(str(path), process=False, force="mesh")
    except Exception as err:  # trimesh raises many error types on malformed files
        raise DatasetFormatError(f"{path}: cannot read the PLY ({type(err).__name__}: {err})") from err
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.vertices) == 0 or len(mesh.faces) == 0:
        raise DatasetFormatError(f"{path}: the PLY holds no triangle mesh")
    if getattr(mesh.visual, "kind", None) != "vertex":
        raise DatasetFormatError(f"{path}: the PLY has no per-vertex colours (the thermal contact map)")
    colors = np.asarray(mesh.visual.vertex_colors)
    if colors.shape[0] != len(mesh.vertices):
        raise DatasetFormatError(f"{path}: {colors.shape[0]} colours for {len(mesh.vertices)} vertices")
    vertices = np.array(mesh.vertices, dtype=np.float64)
    if not np.isfinite(vertices).all():
        raise DatasetFormatError(f"{path}: non-finite vertex coordinates")
    return vertices, np.array(mesh.faces, dtype=np.int64), colors[:, 0].astype(np.float64) / 255.0


class ManoFit(NamedTuple):
    """The right-hand entry of ``mano_fits_{N}.json``."""

    pose: np.ndarray
    """(3 + N,) global axis-angle + N PCA coefficients (flat_hand_mean=False)."""
    betas: np.ndarray
    """(10,) subject shape."""
    mTc: np.ndarray
    """(4, 4) camera→MANO pose."""


def read_mano_fit(path: str | Path) -> ManoFit:
    """Read and validate the right hand of a ``mano_fits_{N}.json``.

    Raises:
        DatasetFormatError: Missing file, invalid JSON, wrong layout or an invalid right-hand fit.
    """
    path = Path(path)
    data = _read_json(path)
    if not isinstance(data, list) or len(data) != 2 or not all(isinstance(d, dict) for d in data):
        raise DatasetFormatError(f"{path}: expected a list of 2 dicts (left, right)")
    right = data[1]
    missing = [k for k in ("valid", "pose", "betas", "mTc") if k not in right]
    if missing:
        raise DatasetFormatError(f"{path}: the right-hand fit lacks {missing}")
    if not right["valid"]:
        raise DatasetFormatError(f"{path}: the right-hand fit is marked invalid")
    try:
        pose = np.asarray(right["pose"], dtype=np.float64).ravel()
        betas = np.asarray(right["betas"], dtype=np.float64).ravel()
    except (TypeError, ValueError) as err:
        raise DatasetFormatError(f"{path}: 'pose'/'betas' are not numeric ({err})") from err
    if pose.shape[0] < 4 or betas.shape != (10,) or not (np.isfinite(pose).all() and np.isfinite(betas).all()):
        raise DatasetFormatError(f"{path}: 'pose' needs 3 + N values and 'betas' 10, got {pose.shape}, {betas.shape}")
    return ManoFit(pose=pose, betas=betas, mTc=pose_to_matrix(right["mTc"], f"{path} (mTc)"))


def _object_T_hand(folder: Path, frame_index: int) -> np.ndarray:
    """``oTh`` of the right hand: identity for a static hand, ``inv(hTo)`` of a frame for a moving one."""
    path = folder / "annotations.json"
    ann = _read_json(path)
    if _valid_hands(ann, path)[1] is not True:
        raise DatasetFormatError(f"{path}: the right hand is not valid")
    right = ann["hands"][1]  # type: ignore[index]
    if not right.get("moving", False):
        return np.eye(4)
    frames = ann.get("frames")  # type: ignore[union-attr]
    if not isinstance(frames, list) or not frames:
        raise DatasetFormatError(f"{path}: a moving hand needs 'frames' with 'hTo'")
    if not 0 <= frame_index < len(frames):
        raise DatasetFormatError(f"{path}: frame {frame_index} out of range ({len(frames)} frames)")
    hto = frames[frame_index].get("hTo") if isinstance(frames[frame_index], dict) else None
    if not isinstance(hto, list) or len(hto) != 2:
        raise DatasetFormatError(f"{path}: frame {frame_index} needs 'hTo' = [left pose, right pose]")
    return np.linalg.inv(pose_to_matrix(hto[1], f"{path} (frames[{frame_index}].hTo)"))


class ContactPoseRecord(NamedTuple):
    """One ContactPose sample with its provenance."""

    sample: GraspSample
    grasp: ContactPoseGrasp
    betas: np.ndarray
    """The subject's betas (`sample.hand_verts` use them; the parameters are mean-shape)."""
    point_ids: np.ndarray
    """Indices of the sampled mesh vertices."""


def _pose_hand(hand: HandModel, root_rot: np.ndarray, theta: np.ndarray, betas: np.ndarray | None):
    dtype = hand.v_template.dtype
    rot = axis_angle_to_matrix(torch.as_tensor(theta, dtype=dtype).reshape(15, 3))
    rotmats = torch.cat([torch.as_tensor(root_rot, dtype=dtype)[None], rot])[None]
    b = None if betas is None else torch.as_tensor(betas, dtype=dtype)[None]
    with torch.no_grad():
        out = hand.forward_rotmats(rotmats, betas=b)
    return out.vertices[0].double().numpy()


def read_contactpose_sample(
    grasp: ContactPoseGrasp | str | Path,
    hand: HandModel,
    *,
    num_points: int = 2048,
    seed: int = 0,
    mano_fits: str = "mano_fits_15.json",
    frame_index: int = 0,
) -> ContactPoseRecord:
    """Read one ContactPose grasp folder as a :class:`GraspSample` (see the module docstring).

    Args:
        grasp: A listed grasp, or the path of a ``full{P}_{intent}/{object}`` folder (used as given).
        hand: The user's MANO model loaded with ``flat_hand_mean=False`` (the fits' convention).
        num_points: Mesh vertices sampled as the point cloud.
        seed: Seed of the vertex draw.
        mano_fits: The fit file; ``mano_fits_15.json`` as in ContactOpt and Contact2Grasp.
        frame_index: Frame whose ``hTo`` places a moving hand.

    Raises:
        DatasetFormatError: A file of the folder is missing or malformed (the message names it).
        ValueError: ``hand`` uses ``flat_hand_mean=True`` or has too few PCA components.
    """
    if not isinstance(grasp, ContactPoseGrasp):
        folder = Path(grasp)
        m = _GRASP_DIR.match(folder.parent.name)
        grasp = ContactPoseGrasp(folder, int(m.group(1)) if m else -1, m.group(2) if m else "", folder.name)
    folder = grasp.folder
    if hand.flat_hand_mean:
        raise ValueError(
            f"ContactPose's MANO fits use flat_hand_mean=False, but the hand model '{hand.name}' is flat: load it "
            "with load_mano(path, flat_hand_mean=False)"
        )
    fit = read_mano_fit(folder / mano_fits)
    num_comps = fit.pose.shape[0] - 3
    if hand.hands_components.shape[0] < num_comps:
        raise ValueError(
            f"{folder / mano_fits}: {num_comps} PCA coefficients but the hand model has "
            f"{hand.hands_components.shape[0]} components; load it with num_pca_comps=45"
        )
    o_T_h = _object_T_hand(folder, frame_index)
    vertices, faces, raw = read_contact_ply(folder / f"{grasp.object_name}.ply")
    ply = folder / f"{grasp.object_name}.ply"
    try:
        contact = fit_sigmoid(raw)
    except ValueError as err:
        raise DatasetFormatError(f"{ply}: bad contact map ({err})") from err

    # Hand: MANO(pose, betas) in the MANO frame, then oTh · hTm (hTm = inv(mTc)) into the object frame.
    comps = hand.hands_components[:num_comps].double().numpy()
    theta = fit.pose[3:] @ comps + hand.hands_mean.double().numpy()  # absolute articulation (45,)
    r_glob = axis_angle_to_matrix(torch.as_tensor(fit.pose[:3])).numpy()
    o_T_m = o_T_h @ np.linalg.inv(fit.mTc)
    centre = 0.5 * (vertices.min(0) + vertices.max(0))
    hand_verts = _pose_hand(hand, r_glob, theta, fit.betas) @ o_T_m[:3, :3].T + o_T_m[:3, 3] - centre
    r_obj = o_T_m[:3, :3] @ r_glob
    transl = (hand_verts - _pose_hand(hand, r_obj, theta, None)).mean(0)  # mean-shape least squares

    rng = np.random.default_rng(seed)
    ids = rng.choice(len(vertices), num_points, replace=len(vertices) < num_points)
    obj = vertices - centre
    normals = vertex_normals(torch.as_tensor(obj)[None], torch.as_tensor(faces))[0].numpy()[ids]
    degenerate = np.linalg.norm(normals, axis=1) < 0.5
    if degenerate.any():  # vertices used by no face: point away from the centre
        radial = obj[ids][degenerate]
        normals[degenerate] = radial / np.maximum(np.linalg.norm(radial, axis=1, keepdims=True), 1e-12)
    sample = GraspSample(
        points=obj[ids].astype(np.float32),
        normals=normals.astype(np.float32),
        contact=contact[ids].astype(np.float32),
        global_orient=rotation_to_axis_angle(r_obj).astype(np.float32),
        hand_pose=theta.astype(np.float32),
        transl=transl.astype(np.float32),
        hand_verts=hand_verts.astype(np.float32),
    )
    return ContactPoseRecord(sample, grasp, fit.betas.astype(np.float32), ids)


class ContactPoseDataset(torch.utils.data.Dataset):
    """ContactPose as a torch ``Dataset`` of :class:`GraspSample` (Contact2Grasp's filtering and object split).

    Args:
        root: The ContactPose data folder holding ``full{P}_{intent}/`` (used as given).
        hand: The user's MANO model, ``load_mano(path, flat_hand_mean=False)``.
        split: ``"train"`` (19 objects), ``"test"`` (mug, toothpaste, flashlight, stapler) or ``"all"``.
        num_points: Mesh vertices per point cloud.
        seed: Seed of the vertex draw.
        mano_fits: The fit file name.
        transform: Optional ``GraspSample -> GraspSample`` applied to each item (e.g. augmentation).
    """

    def __init__(
        self,
        root: str | Path,
        hand: HandModel,
        split: Literal["train", "test", "all"] = "train",
        *,
        num_points: int = 2048,
        seed: int = 0,
        mano_fits: str = "mano_fits_15.json",
        transform: Callable[[GraspSample], GraspSample] | None = None,
    ) -> None:
        if hand.flat_hand_mean:
            raise ValueError(f"ContactPose needs a hand model with flat_hand_mean=False; '{hand.name}' is flat")
        self.grasps = list_contactpose_grasps(root, split)
        if not self.grasps:
            raise DatasetNotFoundError(f"{root}: no right-hand {split} grasps found")
        self.hand = hand
        self.num_points = num_points
        self.seed = seed
        self.mano_fits = mano_fits
        self.transform = transform

    def __len__(self) -> int:
        return len(self.grasps)

    def read(self, index: int) -> ContactPoseRecord:
        """The sample ``index`` with its provenance (no ``transform``)."""
        return read_contactpose_sample(
            self.grasps[index], self.hand, num_points=self.num_points, seed=self.seed, mano_fits=self.mano_fits
        )

    def __getitem__(self, index: int) -> GraspSample:
        sample = self.read(index).sample
        return self.transform(sample) if self.transform is not None else sample
