"""Torch ``Dataset`` over the C2G-Synth grasp shards, yielding :class:`GraspSample`.

A shard ``<root>/<split>/shard_<i:03d>_of_<n:03d>.npz`` (pickle-free) stores one grasp per row: ``object_id``,
``hand_model``, ``object_scale``, ``global_orient`` (K, 3), ``hand_pose`` (K, 45, absolute articulation),
``transl`` (K, 3) in the object frame (the centred mesh of ``build_recipe_mesh(recipe)``, scaled about the origin
by ``object_scale``; metres), plus metric columns that the dataset ignores.

What is recomputed on load, deterministically, and cached on disk (default ``~/.cache/c2g/dataset``, never the repo):

* per object: ``num_points`` seeded, area-weighted surface samples and their outward normals, seeded from
  ``(seed, object_id)`` exactly as ``c2g data export`` does (``objects/<object_id>-<key>.npz``);
* per shard: the GT contact map ``1 - tanh(100 d)`` of every grasp, ``d`` the distance from each object point to the
  nearest hand vertex (``contact/<split>/<shard>-<key>.npy``, float32, memory-mapped on read).

A shard may instead carry the contact map of each grasp itself, as a ``contact_map`` column (K, ``num_points``) on
the object's points of this dataset (same ``num_points`` and ``seed``): items then give that map, not the hand's.
``tools/self_training.py`` writes such shards (a sampled map with the refined hand that held on it as the grasp).

The cache keys hash everything the values depend on (recipe, scale, point count, seed, hand model, shard
parameters), so a changed shard or hand is never served stale data. Writes are atomic, so concurrent DataLoader
workers at worst repeat work. Hand vertices are re-posed per item (one LBS, a few milliseconds).
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch

from c2g_core.assets import DEFAULT_GRASPS_ROOT
from c2g_core.data.export import points_seed
from c2g_core.data.formats import DatasetFormatError, DatasetNotFoundError, atomic_save_npy, atomic_save_npz
from c2g_core.data.store import SplitBar, grasp_set_mask, list_shards, resolve_min_hold_rate, robust_mask
from c2g_core.data.store import min_grasps_per_object as split_min_grasps
from c2g_core.geometry.contact import compute_contact_map
from c2g_core.geometry.sampling import sample_surface_points
from c2g_core.hand.mano import default_hand
from c2g_core.hand.model import HandModel
from c2g_core.objects.catalog import DEFAULT_CATALOG_PATH, read_catalog
from c2g_core.objects.recipes import ObjectRecipe, build_recipe_mesh
from c2g_core.structs import GraspSample

logger = logging.getLogger(__name__)


"""Where the committed C2G-Synth shards live in a source checkout."""

CACHE_VERSION = 1
"""Bumped whenever the cached values would change for the same inputs."""

REQUIRED_SHARD_KEYS = ("object_id", "global_orient", "hand_pose", "transl")
SYNTH_COMMAND = "c2g data synth"



def default_cache_dir() -> Path:
    """``$C2G_CACHE_DIR/dataset`` if set, else ``$XDG_CACHE_HOME/c2g/dataset`` or ``~/.cache/c2g/dataset``."""
    if os.environ.get("C2G_CACHE_DIR"):
        return Path(os.environ["C2G_CACHE_DIR"]) / "dataset"
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "c2g" / "dataset"


def _digest(*parts: object) -> str:
    h = hashlib.sha1()
    for part in parts:
        if isinstance(part, np.ndarray):
            h.update(str((part.dtype.str, part.shape)).encode())
            h.update(np.ascontiguousarray(part).tobytes())
        else:
            h.update(repr(part).encode())
        h.update(b"\x00")
    return h.hexdigest()[:16]


def hand_fingerprint(hand: HandModel) -> str:
    """A short hash of the hand's geometry (template, blend shapes, skinning, mean), for cache keys."""
    arrays = [hand.v_template, hand.shapedirs, hand.posedirs, hand.j_regressor, hand.weights, hand.hands_mean]
    return _digest(hand.name, *(a.detach().cpu().numpy() for a in arrays))


@dataclasses.dataclass(frozen=True)
class _Shard:
    path: Path
    object_id: np.ndarray  # (K,) str
    object_scale: np.ndarray  # (K,) float32
    global_orient: np.ndarray  # (K, 3) float32
    hand_pose: np.ndarray  # (K, 45) float32
    transl: np.ndarray  # (K, 3) float32
    key: str
    contact_map: np.ndarray | None = None  # (K, N) float32: the shard's own maps, in place of the hands'

    def __len__(self) -> int:
        return int(self.object_id.shape[0])


def _read_shard(path: Path) -> tuple[dict[str, np.ndarray], list[str]]:
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except Exception as err:  # zip/format errors, or an object array (pickle refused)
        raise DatasetFormatError(
            f"{path}: not a readable pickle-free .npz shard ({type(err).__name__}: {err})"
        ) from err
    missing = [k for k in REQUIRED_SHARD_KEYS if k not in data]
    if missing:
        raise DatasetFormatError(f"{path}: the shard lacks the arrays {missing} (has {sorted(data)})")
    k = data["object_id"].shape[0] if data["object_id"].ndim == 1 else -1
    shapes = {"global_orient": (k, 3), "hand_pose": (k, 45), "transl": (k, 3)}
    for name, shape in shapes.items():
        if data[name].shape != shape:
            raise DatasetFormatError(f"{path}: '{name}' has shape {data[name].shape}, expected {shape}")
        if not np.isfinite(data[name]).all():
            raise DatasetFormatError(f"{path}: '{name}' holds non-finite values")
    for name in ("object_scale", "hand_model"):
        if name in data and data[name].shape != (k,):
            raise DatasetFormatError(f"{path}: '{name}' has shape {data[name].shape}, expected ({k},)")
    models = sorted({str(m) for m in data["hand_model"]}) if "hand_model" in data else []
    return data, models


class C2GSynthDataset(torch.utils.data.Dataset):
    """The C2G-Synth grasps of one split as :class:`GraspSample` items (object frame, metres).

    Args:
        split: ``"train"``, ``"val"`` or ``"test"``.
        root: Folder holding ``<split>/shard_*_of_*.npz``.
        catalog: The object catalog JSON whose recipes regenerate the meshes.
        hand: The hand model the grasps were made for (``default_hand()`` when None); it must match the shards'
            ``hand_model`` column.
        num_points: Object surface samples per item.
        seed: Surface-sampling seed (equal seeds give equal points).
        cache_dir: Where points and contact maps are cached (default ``~/.cache/c2g/dataset``).
        transform: Optional ``GraspSample -> GraspSample`` applied to each item (e.g. augmentation).
        min_grasps_per_object: Leave out objects with fewer grasps (default: the split's grasp-set rule,
            :func:`~c2g_core.data.store.min_grasps_per_object`, 20 for val and test; 1 keeps every grasp).
        min_hold_rate: Leave out re-judged grasps whose robust hold rates (both tests) are below this; grasps of
            shards that were not re-judged stay. The object minimum counts the grasps that remain. Default
            ``"split"``: the split's grasp-set bar, :func:`~c2g_core.data.store.grasp_set_min_hold_rate`; None keeps
            every grasp.

    Raises:
        DatasetNotFoundError: The split folder is missing or holds no shard (the message says how to make it).
        DatasetFormatError: A shard is malformed, or names an object missing from the catalog.
        ValueError: The shards were made for another hand model.
    """

    def __init__(
        self,
        split: str,
        root: str | Path = DEFAULT_GRASPS_ROOT,
        catalog: str | Path = DEFAULT_CATALOG_PATH,
        hand: HandModel | None = None,
        num_points: int = 2048,
        seed: int = 0,
        cache_dir: str | Path | None = None,
        transform: Callable[[GraspSample], GraspSample] | None = None,
        min_grasps_per_object: int | None = None,
        min_hold_rate: SplitBar = "split",
    ) -> None:
        self.split = split
        self.split_dir = Path(root) / split
        shard_paths = list_shards(self.split_dir.parent, split)
        if not shard_paths:
            what = "does not exist" if not self.split_dir.is_dir() else "holds no shard_<i>_of_<n>.npz file"
            raise DatasetNotFoundError(
                f"C2G-Synth split '{split}': {self.split_dir} {what}. Make the grasps with `{SYNTH_COMMAND} "
                f"--split {split}` (see `{SYNTH_COMMAND} --help`), or pass root= the folder that holds {split}/."
            )
        self.hand = hand if hand is not None else default_hand()
        self.num_points = int(num_points)
        self.seed = int(seed)
        self.cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        self.transform = transform
        self._hand_key = hand_fingerprint(self.hand)

        recipes: dict[str, ObjectRecipe] = {}
        for split_recipes in read_catalog(catalog).values():
            recipes.update({r.object_id: r for r in split_recipes})
        self._recipes = recipes
        read = [(path, *_read_shard(path)) for path in shard_paths]
        min_hold_rate = resolve_min_hold_rate(min_hold_rate, split)
        robust = [robust_mask(data, min_hold_rate) for _, data, _ in read]
        min_grasps = split_min_grasps(split) if min_grasps_per_object is None else int(min_grasps_per_object)
        all_ids = np.concatenate([data["object_id"].astype(str)[ok] for (_, data, _), ok in zip(read, robust)])
        in_set = set(all_ids[grasp_set_mask(all_ids, min_grasps)[0]].tolist())
        if not in_set:
            raise DatasetNotFoundError(
                f"C2G-Synth split '{split}' under {self.split_dir.parent}: no object has {min_grasps} or more grasps "
                f"(the split's grasp-set rule); pass min_grasps_per_object=1 to use every grasp"
            )
        self.min_grasps_per_object = min_grasps
        self.min_hold_rate = min_hold_rate
        self._shards: list[_Shard] = []
        for (path, data, models), passes in zip(read, robust):
            if models and models != [self.hand.name]:
                raise ValueError(
                    f"{path}: the grasps were made for the hand model(s) {models}, but the dataset poses "
                    f"'{self.hand.name}'; pass the matching hand="
                )
            ids = data["object_id"].astype(str)
            unknown = sorted(set(ids) - set(recipes))
            if unknown:
                raise DatasetFormatError(f"{path}: objects {unknown[:5]} are not in the catalog {catalog}")
            keep = np.isin(ids, list(in_set)) & passes
            data = {k: v[keep] for k, v in data.items() if np.ndim(v) > 0 and len(v) == len(keep)}
            ids = ids[keep]
            k = ids.shape[0]
            scale = data.get("object_scale", np.ones(k)).astype(np.float32)
            go, hp, tr = (data[n].astype(np.float32) for n in ("global_orient", "hand_pose", "transl"))
            key = _digest(CACHE_VERSION, ids, scale, go, hp, tr, self._hand_key, self.num_points, self.seed,
                          sorted(repr(recipes[i]) for i in set(ids)))  # fmt: skip
            stored = data.get("contact_map")
            if stored is not None:
                stored = stored.astype(np.float32)
                if stored.shape != (k, self.num_points) or not np.isfinite(stored).all():
                    raise DatasetFormatError(
                        f"{path}: 'contact_map' has shape {stored.shape} (finite: {bool(np.isfinite(stored).all())}); "
                        f"this dataset reads {self.num_points} points per object: write the shard for "
                        f"{self.num_points} points, or read it with num_points={stored.shape[-1]}"
                    )
            self._shards.append(_Shard(path, ids, scale, go, hp, tr, key, stored))
        self._index = np.concatenate(
            [np.stack([np.full(len(s), i), np.arange(len(s))], axis=1) for i, s in enumerate(self._shards)]
        )
        self._objects: dict[tuple[str, float], tuple[np.ndarray, np.ndarray]] = {}
        self._contact: dict[int, np.ndarray] = {}
        self.stats = {"objects_sampled": 0, "shards_computed": 0}
        """Counters of the work actually done (not served from the cache), for tests and logs."""

    # ------------------------------------------------------------------ sizes
    def __len__(self) -> int:
        return int(self._index.shape[0])

    @property
    def shard_paths(self) -> list[Path]:
        return [s.path for s in self._shards]

    @property
    def shard_of_item(self) -> np.ndarray:
        """(len,) index into :attr:`shard_paths` of each item's shard."""
        return self._index[:, 0].copy()

    @property
    def object_ids(self) -> np.ndarray:
        """(len,) object id of every item, in item order."""
        return np.concatenate([s.object_id for s in self._shards])

    # ------------------------------------------------------------------ cached pieces
    def _object_cache_path(self, object_id: str, scale: float) -> Path:
        key = _digest(CACHE_VERSION, repr(self._recipes[object_id]), float(scale), self.num_points, self.seed)
        return self.cache_dir / "objects" / f"{object_id}-{key}.npz"

    def object_points(self, object_id: str, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """Seeded surface points and outward normals (N, 3) float32 of an object at ``scale`` (cached)."""
        mem_key = (object_id, float(scale))
        if mem_key in self._objects:
            return self._objects[mem_key]
        path = self._object_cache_path(object_id, scale)
        result = None
        if path.is_file():
            try:
                with np.load(path, allow_pickle=False) as z:
                    result = (z["points"], z["normals"])
            except Exception:  # a damaged cache entry is recomputed
                logger.warning("ignoring unreadable cache file %s", path)
        if result is None:
            mesh = build_recipe_mesh(self._recipes[object_id])
            vertices = np.asarray(mesh.vertices, dtype=np.float64) * float(scale)
            seed = points_seed(object_id, self.seed)  # the same points as `c2g data export`
            samples = sample_surface_points(vertices, np.asarray(mesh.faces), self.num_points, seed=seed)
            result = (samples.points.astype(np.float32), samples.normals.astype(np.float32))
            atomic_save_npz(path, points=result[0], normals=result[1])
            self.stats["objects_sampled"] += 1
        self._objects[mem_key] = result
        return result

    def _pose(self, shard: _Shard, rows: np.ndarray) -> torch.Tensor:
        dtype = self.hand.v_template.dtype
        f = lambda x: torch.as_tensor(x[rows], dtype=dtype)  # noqa: E731
        full = f(shard.hand_pose)  # absolute articulation → the model's own parameterisation
        with torch.no_grad():
            out = self.hand(f(shard.global_orient), self.hand.hand_pose_from_full(full), transl=f(shard.transl))
        return out.vertices

    def shard_contact(self, shard_index: int) -> np.ndarray:
        """GT contact maps (K, N) float32 of every grasp of a shard, computed once and cached on disk (the shard's
        own ``contact_map`` where it has one)."""
        if shard_index in self._contact:
            return self._contact[shard_index]
        shard = self._shards[shard_index]
        if shard.contact_map is not None:
            self._contact[shard_index] = shard.contact_map
            return shard.contact_map
        path = self.cache_dir / "contact" / self.split / f"{shard.path.stem}-{shard.key}.npy"
        contact = None
        if path.is_file():
            try:
                contact = np.load(path, mmap_mode="r", allow_pickle=False)
                if contact.shape != (len(shard), self.num_points):
                    contact = None
            except Exception:  # a damaged cache entry is recomputed
                contact = None
            if contact is None:
                logger.warning("ignoring unreadable cache file %s", path)
        if contact is None:
            contact = np.empty((len(shard), self.num_points), dtype=np.float32)
            for obj_key in sorted(set(zip(shard.object_id.tolist(), shard.object_scale.tolist()))):
                rows = np.nonzero((shard.object_id == obj_key[0]) & (shard.object_scale == obj_key[1]))[0]
                points = torch.from_numpy(self.object_points(*obj_key)[0])
                for lo in range(0, len(rows), 64):
                    chunk = rows[lo : lo + 64]
                    verts = self._pose(shard, chunk).float()
                    pts = points[None].expand(len(chunk), -1, -1)
                    contact[chunk] = compute_contact_map(pts, verts).numpy()
            atomic_save_npy(path, contact)
            self.stats["shards_computed"] += 1
            logger.info("cached the contact maps of %s in %s", shard.path.name, path)
        self._contact[shard_index] = contact
        return contact

    # ------------------------------------------------------------------ items
    def __getitem__(self, index: int) -> GraspSample:
        return self.__getitems__([index])[0]

    def __getitems__(self, indices: Sequence[int]) -> list[GraspSample]:
        """The items at ``indices``, posing the hands of each shard's rows in one hand-layer call (the
        ``DataLoader`` fetches a whole batch through this)."""
        where = [tuple(int(v) for v in self._index[i]) for i in indices]
        verts: dict[tuple[int, int], np.ndarray] = {}
        for shard_index in sorted({s for s, _ in where}):
            rows = np.array(sorted({r for s, r in where if s == shard_index}))
            posed = self._pose(self._shards[shard_index], rows).float().numpy()
            verts.update({(shard_index, int(r)): v for r, v in zip(rows, posed)})
        return [self._item(s, r, verts[(s, r)]) for s, r in where]

    def _item(self, shard_index: int, row: int, hand_verts: np.ndarray) -> GraspSample:
        shard = self._shards[shard_index]
        object_id, scale = str(shard.object_id[row]), float(shard.object_scale[row])
        points, normals = self.object_points(object_id, scale)
        contact = np.array(self.shard_contact(shard_index)[row], dtype=np.float32)
        sample = GraspSample(
            points=points.copy(),
            normals=normals.copy(),
            contact=contact,
            global_orient=shard.global_orient[row].copy(),
            hand_pose=shard.hand_pose[row].copy(),
            transl=shard.transl[row].copy(),
            hand_verts=hand_verts.copy(),
        )
        return self.transform(sample) if self.transform is not None else sample

    def object_id(self, index: int) -> str:
        """The catalog id of the object of item ``index``."""
        shard_index, row = (int(v) for v in self._index[index])
        return str(self._shards[shard_index].object_id[row])

    def object_scale(self, index: int) -> float:
        """The scale the object of item ``index`` was grasped at (with :meth:`object_id`, the key of
        :meth:`object_points`)."""
        shard_index, row = (int(v) for v in self._index[index])
        return float(self._shards[shard_index].object_scale[row])


def collate_grasp_samples(batch: Sequence[GraspSample]) -> GraspSample:
    """Stack :class:`GraspSample` items into one ``GraspSample`` of torch tensors with a leading batch axis.

    (``torch.utils.data.default_collate`` gives the same result for NamedTuples of arrays; this one is explicit and
    also accepts items that are already tensors.)
    """
    if not batch:
        raise ValueError("cannot collate an empty batch")
    fields = []
    for values in zip(*batch):
        fields.append(torch.stack([torch.as_tensor(np.asarray(v)) if not torch.is_tensor(v) else v for v in values]))
    return GraspSample(*fields)
