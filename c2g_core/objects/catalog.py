"""The C2G-Synth object catalog: recipes split by object into train, val and test.

``build_catalog`` draws procedural seeds per category (disjoint between splits), a random
subset of the pybullet_data random_urdfs blobs and the named pybullet_data objects, builds
every mesh once to drop invalid ones and to measure it, and returns one ``CatalogEntry``
per object. ``write_catalog`` stores the result as a small JSON file (recipes, split,
extents, volume, face count); ``read_catalog`` reads it back as recipes per split.

Rebuild the shipped catalog with::

    c2g data catalog --out assets/data/objects.json
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

from c2g_core.assets import DEFAULT_CATALOG_PATH
from c2g_core.objects.procedural import PROCEDURAL_CATEGORIES
from c2g_core.objects.recipes import (
    PYBULLET_NAMED,
    ObjectMeshError,
    ObjectRecipe,
    blob_recipe,
    build_recipe_mesh,
    named_recipe,
    procedural_recipe,
)

logger = logging.getLogger(__name__)

SPLITS: tuple[str, ...] = ("train", "val", "test")
"""Split names, in file order."""

CATALOG_VERSION = 1
"""Version of the JSON layout written by ``write_catalog``."""


"""Where the shipped catalog lives in a source checkout."""

_NUM_BLOBS = 1000
_SEED_RANGE = 100_000


@dataclasses.dataclass(frozen=True)
class CatalogConfig:
    """How many objects of each kind go into each split."""

    procedural_per_category: tuple[int, int, int] = (25, 1, 2)
    """Procedural objects per category for (train, val, test)."""
    blobs: tuple[int, int, int] = (148, 15, 8)
    """random_urdfs blobs for (train, val, test)."""
    test_named: tuple[str, ...] = ("mug", "duck")
    """Named pybullet objects held out for test (showcase); the rest go to train."""
    max_blob_faces: int = 3000
    """Blobs with more faces than this are skipped."""
    train_extension: tuple[tuple[str, int], ...] = (
        ("bowl", 10), ("cellphone", 10), ("remote", 10), ("wineglass", 10), ("flashlight", 10),
        ("banana", 10), ("mug", 10), ("hammer", 10), ("knife", 10), ("blob", 40),
    )  # fmt: skip
    """Extra train objects, `(category or "blob", count)`, drawn after the objects above from a random stream of
    their own and appended to train, so the objects above, their order and their shards are the same with or
    without them. The shipped extension adds objects of the categories the physics filter passes most often (see
    docs/dataset_card.md, "Per category")."""


@dataclasses.dataclass(frozen=True)
class CatalogEntry:
    """One object of the catalog with its split and measured geometry."""

    recipe: ObjectRecipe
    """How to regenerate the mesh."""
    split: str
    """`"train"`, `"val"` or `"test"`."""
    extents: tuple[float, float, float]
    """Bounding-box extents in metres."""
    volume: float
    """Enclosed volume in cubic metres."""
    num_faces: int
    """Triangle count."""


def _measure(recipe: ObjectRecipe, split: str) -> CatalogEntry:
    """Build the mesh of ``recipe`` and return its catalog entry (raises ``ObjectMeshError``)."""
    mesh = build_recipe_mesh(recipe)
    extents = tuple(round(float(e), 6) for e in mesh.extents)
    return CatalogEntry(recipe, split, extents, round(float(mesh.volume), 9), len(mesh.faces))  # type: ignore[arg-type]


def build_catalog_entries(seed: int = 0, config: CatalogConfig = CatalogConfig()) -> list[CatalogEntry]:
    """Draw the catalog, build every mesh, and return the valid objects with their split.

    The split is by object: every object (a procedural (category, seed) pair, a blob or a
    named mesh) is in exactly one split. Procedural seeds are drawn without replacement per
    category, so val and test seeds never occur in train. Blobs that fail validation or
    exceed ``config.max_blob_faces`` are replaced by the next candidate. The objects of
    ``config.train_extension`` come last in train and do not change the others.

    Args:
        seed: Seed of the draw; the same seed and config give the same catalog.
        config: Counts per split.

    Returns:
        Entries in split order (train, val, test).
    """
    rng = np.random.default_rng(seed)
    planned: list[tuple[ObjectRecipe, str]] = []
    for category in PROCEDURAL_CATEGORIES:
        counts = config.procedural_per_category
        seeds = rng.choice(_SEED_RANGE, size=sum(counts), replace=False)
        bounds = np.cumsum((0, *counts))
        for split, lo, hi in zip(SPLITS, bounds[:-1], bounds[1:]):
            planned += [(procedural_recipe(category, int(s)), split) for s in seeds[lo:hi]]
    named_names = [n.name for n in PYBULLET_NAMED]
    unknown = set(config.test_named) - set(named_names)
    if unknown:
        raise KeyError(f"unknown test_named objects {sorted(unknown)}")
    planned += [(named_recipe(n), "train") for n in named_names if n not in config.test_named]
    planned += [(named_recipe(n), "test") for n in config.test_named]

    entries: list[CatalogEntry] = []
    for recipe, split in tqdm(planned, desc="catalog objects", leave=False):
        entries.append(_measure(recipe, split))  # procedural and named objects must be valid

    blob_order = iter(rng.permutation(_NUM_BLOBS))  # the extension's blobs continue it after the base draw
    extra_blobs = sum(count for kind, count in config.train_extension if kind == "blob")
    with tqdm(total=sum(config.blobs) + extra_blobs, desc="catalog blobs", leave=False) as bar:
        for split, count in zip(SPLITS, config.blobs):
            entries += _take_blobs(blob_order, split, count, config, bar)
        entries += _extension_procedural(seed, config, entries)
        entries += _take_blobs(blob_order, "train", extra_blobs, config, bar)
    order = {s: i for i, s in enumerate(SPLITS)}
    return sorted(entries, key=lambda e: order[e.split])  # stable: the extension ends the train split


def _take_blobs(order: Iterator, split: str, count: int, config: CatalogConfig, bar: tqdm) -> list[CatalogEntry]:
    """The next ``count`` valid blobs of the permutation ``order`` (invalid or too detailed ones are skipped)."""
    out: list[CatalogEntry] = []
    while len(out) < count:
        index = next(order, None)
        if index is None:
            raise RuntimeError("not enough valid random_urdfs blobs for the requested counts")
        recipe = blob_recipe(int(index))
        try:
            entry = _measure(recipe, split)
        except ObjectMeshError as err:
            logger.debug("skipping %s: %s", recipe.object_id, err)
            continue
        if entry.num_faces > config.max_blob_faces:
            logger.debug("skipping %s: %d faces", recipe.object_id, entry.num_faces)
            continue
        out.append(entry)
        bar.update()
    return out


def _extension_procedural(seed: int, config: CatalogConfig, base: Sequence[CatalogEntry]) -> list[CatalogEntry]:
    """The procedural objects of ``config.train_extension``: fresh seeds per category, none used by ``base``."""
    rng = np.random.default_rng([seed, 1])  # a stream of its own: the base draw does not depend on the extension
    used = {(e.recipe.category, e.recipe.seed) for e in base if e.recipe.source == "procedural"}
    out: list[CatalogEntry] = []
    for category, count in config.train_extension:
        if category == "blob":
            continue
        if category not in PROCEDURAL_CATEGORIES:
            raise KeyError(f"train_extension: unknown category {category!r} (procedural categories or 'blob')")
        fresh = [int(s) for s in rng.permutation(_SEED_RANGE) if (category, int(s)) not in used][:count]
        out += [_measure(procedural_recipe(category, s), "train") for s in fresh]
    return out


def object_kind(recipe: ObjectRecipe) -> str:
    """The kind of an object as the dataset card's tables name it: its procedural category, ``blob`` for a
    random_urdfs blob, or ``pb_<name>`` for a named pybullet mesh."""
    if recipe.source == "procedural":
        return recipe.category
    return "blob" if "random_urdfs" in (recipe.path or "") else f"pb_{recipe.category}"


def build_catalog(seed: int = 0, config: CatalogConfig = CatalogConfig()) -> dict[str, list[ObjectRecipe]]:
    """Return the catalog recipes per split (see ``build_catalog_entries``)."""
    return group_by_split(build_catalog_entries(seed, config))


def group_by_split(entries: Sequence[CatalogEntry]) -> dict[str, list[ObjectRecipe]]:
    """Group entries into ``{"train": [...], "val": [...], "test": [...]}`` recipes."""
    return {s: [e.recipe for e in entries if e.split == s] for s in SPLITS}


def write_catalog(
    path: str | Path = DEFAULT_CATALOG_PATH, seed: int = 0, config: CatalogConfig = CatalogConfig()
) -> list[CatalogEntry]:
    """Build the catalog and write it as JSON.

    Args:
        path: Output file, usually ``assets/data/objects.json``.
        seed: Seed of the draw.
        config: Counts per split.

    Returns:
        The written entries.
    """
    start = time.perf_counter()
    entries = build_catalog_entries(seed, config)
    elapsed = time.perf_counter() - start
    write_entries(path, entries, seed=seed)
    logger.info("wrote %d objects to %s (built in %.1f s)", len(entries), path, elapsed)
    return entries


def write_entries(path: str | Path, entries: Sequence[CatalogEntry], seed: int = 0) -> None:
    """Write entries as the catalog JSON, one object per line."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = []
    for e in entries:
        record = {"split": e.split, **dataclasses.asdict(e.recipe), "extents": list(e.extents)}
        record.update(volume=e.volume, num_faces=e.num_faces)
        lines.append(json.dumps(record, separators=(", ", ": ")))
    counts = {s: sum(e.split == s for e in entries) for s in SPLITS}
    header = json.dumps({"version": CATALOG_VERSION, "seed": seed, "units": "metres", "counts": counts})
    path.write_text(header[:-1] + ', "objects": [\n' + ",\n".join(lines) + "\n]}\n")


def read_catalog_entries(path: str | Path = DEFAULT_CATALOG_PATH) -> list[CatalogEntry]:
    """Read every entry (recipe, split, extents, volume, faces) of a catalog JSON."""
    data = json.loads(Path(path).read_text())
    if data.get("version") != CATALOG_VERSION:
        raise ValueError(f"{path}: unsupported catalog version {data.get('version')!r}")
    fields = [f.name for f in dataclasses.fields(ObjectRecipe)]
    entries = []
    for rec in data["objects"]:
        recipe = ObjectRecipe(**{k: rec[k] for k in fields})
        entries.append(
            CatalogEntry(recipe, rec["split"], tuple(rec["extents"]), rec["volume"], rec["num_faces"])  # type: ignore[arg-type]
        )
    return entries


def read_catalog(path: str | Path = DEFAULT_CATALOG_PATH) -> dict[str, list[ObjectRecipe]]:
    """Read a catalog JSON as ``{"train": [...], "val": [...], "test": [...]}`` recipes."""
    return group_by_split(read_catalog_entries(path))
