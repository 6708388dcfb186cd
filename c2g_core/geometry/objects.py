"""Load an object mesh from a file or a bundled name into a centred, metric ``ObjectMesh``.

Frames and units:

* The *file frame* is the mesh's own coordinate frame. Its values are multiplied by ``scale``
  (the units factor: ``"mm"`` → 0.001, ``"cm"`` → 0.01, ``"m"`` → 1, or a given float) to get the
  *scaled file frame*, in metres.
* The *object frame* is the scaled file frame translated so that the centre of the mesh's
  axis-aligned bounding box is the origin. This follows Contact2Grasp's preprocessing, which centres
  each object at its bounding-box centre (not at the centroid or centre of mass).
* ``T_file_obj`` maps object-frame points to the scaled file frame: ``p_file_m = p_obj + c`` with
  ``c`` the bounding-box centre in metres, i.e. ``T_file_obj = [[I, c], [0, 1]]``. Points in the
  file's raw units are ``p_file_m / scale``.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import warnings
from pathlib import Path
from typing import Literal

import numpy as np
import trimesh
from jaxtyping import Float, Int

from c2g_core.assets import BUNDLED_OBJECTS_DIR
from c2g_core.errors import UserInputError
from c2g_core.geometry.repair import clean_mesh, decimate_mesh, repair_mesh
from c2g_core.geometry.sampling import sample_surface_points

logger = logging.getLogger(__name__)


"""Folder of the objects shipped with c2g (``<repo>/assets/objects``)."""

SUPPORTED_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb")
"""File types ``load_object`` reads (through trimesh)."""

_UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
_LARGE_EXTENT_M = 1.0
_SMALL_EXTENT_M = 0.01
_MERGE_TOL = 1e-8  # trimesh's vertex-merge tolerance (file units): smaller meshes collapse to a point

MAX_FACES = 200_000
"""Larger meshes are decimated to this many faces (bounds the memory and time of repair, SDFs and the viewer)."""


class ObjectLoadError(UserInputError):
    """Raised when an object file cannot be found, read or turned into a usable mesh."""


class ObjectScaleWarning(UserWarning):
    """Warned when an object's size suggests the wrong units (too large or tiny for a hand)."""


class ObjectRepairWarning(UserWarning):
    """Warned when the loaded geometry differs from the file's: holes capped, parts unioned or faces decimated."""


@dataclasses.dataclass(frozen=True)
class ObjectMesh:
    """A centred, metric, (ideally) watertight object mesh with surface samples.

    All geometry is in the object frame (see the module docstring), in metres.
    """

    name: str
    """Short name (the file stem)."""
    vertices: Float[np.ndarray, "num_verts 3"]
    """Vertices of the centred mesh, metres, float64."""
    faces: Int[np.ndarray, "num_faces 3"]
    """Triangle vertex indices, int64, wound so normals point outward."""
    points: Float[np.ndarray, "num_points 3"]
    """Area-weighted, seeded surface samples, metres, float32."""
    normals: Float[np.ndarray, "num_points 3"]
    """Outward unit normals of `points` (face normals), float32."""
    T_file_obj: Float[np.ndarray, "4 4"]
    """Maps object-frame points to the scaled file frame (metres): a pure translation by the
    bounding-box centre. Divide by `scale` for the file's raw units."""
    scale: float
    """Units factor applied to the file's coordinates to get metres."""
    source_path: str | None
    """Resolved path of the file that was loaded (None if built from arrays)."""
    watertight: bool
    """Whether `vertices`/`faces` form a closed, consistently wound volume."""
    repaired: bool
    """Whether holes were capped, bodies unioned, faces decimated or the convex hull was used."""

    @property
    def extents(self) -> Float[np.ndarray, "3"]:
        """Axis-aligned bounding-box size along x, y, z, metres."""
        return np.ptp(self.vertices, axis=0)

    def trimesh(self) -> trimesh.Trimesh:
        """Return the centred mesh as a new ``trimesh.Trimesh`` (object frame, metres)."""
        return trimesh.Trimesh(self.vertices.copy(), self.faces.copy(), process=False)


def list_bundled_objects() -> list[str]:
    """Return the file names of the bundled objects, e.g. ``["bunny.obj", "mug.obj", ...]``."""
    if not BUNDLED_OBJECTS_DIR.is_dir():
        return []
    return sorted(p.name for p in BUNDLED_OBJECTS_DIR.iterdir() if p.suffix.lower() in SUPPORTED_SUFFIXES)


def resolve_object_path(path_or_name: str | Path) -> Path:
    """Resolve an existing file path or a bundled object name (``"mug"`` or ``"mug.obj"``).

    Args:
        path_or_name: A path to a mesh file, or the name of a bundled object with or without suffix.

    Returns:
        The resolved file path.

    Raises:
        ObjectLoadError: If it is neither an existing file nor a bundled object.
    """
    path = Path(path_or_name).expanduser()
    if path.is_file():
        return path.resolve()
    bundled = list_bundled_objects()
    name = str(path_or_name)
    for candidate in (name, *(name + s for s in SUPPORTED_SUFFIXES)):
        if candidate in bundled:
            return BUNDLED_OBJECTS_DIR / candidate
    raise ObjectLoadError(
        f"Object {name!r} is not an existing file and not a bundled object. "
        f"Give a path to a {'/'.join(SUPPORTED_SUFFIXES)} file, or one of the bundled objects: "
        f"{', '.join(bundled) if bundled else '(none found in ' + str(BUNDLED_OBJECTS_DIR) + ')'}."
    )


def _units_scale(units: Literal["m", "cm", "mm"] | float) -> float:
    if isinstance(units, str):
        if units not in _UNITS:
            raise ObjectLoadError(f"Unknown units {units!r}; use 'm', 'cm', 'mm' or a positive float.")
        return _UNITS[units]
    scale = float(units)
    if not np.isfinite(scale) or scale <= 0:
        raise ObjectLoadError(f"The units factor must be a positive finite number, got {units!r}.")
    return scale


def _read_mesh(path: Path) -> trimesh.Trimesh:
    """Read a mesh file with trimesh, concatenating scenes, without trimesh's processing."""
    suffix = path.suffix.lower()
    if suffix not in SUPPORTED_SUFFIXES:
        raise ObjectLoadError(
            f"{path}: unsupported file type {suffix!r}. Convert it to one of {', '.join(SUPPORTED_SUFFIXES)}."
        )
    kwargs = {"skip_materials": True} if suffix == ".obj" else {}
    try:
        loaded = trimesh.load(str(path), process=False, force="mesh", **kwargs)
    except Exception as err:  # trimesh raises many error types on malformed files
        raise ObjectLoadError(
            f"{path}: trimesh could not read this file ({type(err).__name__}: {err}). "
            "Check that it is a valid triangle mesh, or re-export it (e.g. from Blender/MeshLab)."
        ) from err
    if isinstance(loaded, trimesh.Scene):
        geoms = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh)]
        loaded = trimesh.util.concatenate(geoms) if geoms else None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise ObjectLoadError(
            f"{path}: the file holds no triangle faces (empty file, point cloud or lines). "
            "Give a surface mesh with faces."
        )
    return loaded


class ObjectScaleError(ObjectLoadError):
    """An object far too large or too small for a hand: most likely a file in other units."""


def require_hand_scale(obj: ObjectMesh, source: str, how: str = "pass --units {}") -> None:
    """Refuse an object whose largest extent is over 1 m or under 1 cm, naming the units that would fit.

    The command line calls this when the user did not give ``--units``, so a file in millimetres ends in one line
    ("looks like millimetres: pass --units mm") before any slow work, instead of grids sized for a 100 m object.

    Raises:
        ObjectScaleError: When the size is outside [1 cm, 1 m].
    """
    largest = float(np.max(obj.extents))
    if _SMALL_EXTENT_M <= largest <= _LARGE_EXTENT_M:
        return
    fits = sorted((u for u, s in _UNITS.items() if _SMALL_EXTENT_M <= largest * s <= _LARGE_EXTENT_M),
                  key=lambda u: abs(np.log(largest * _UNITS[u] / 0.1)))  # nearest to a 10 cm object first
    names = {"mm": "millimetres", "cm": "centimetres", "m": "metres"}
    hint = (f"looks like {names[fits[0]]}: {how.format(fits[0])}" if fits
            else "no unit of m, cm or mm gives a hand-sized object: check the file")  # fmt: skip
    raise ObjectScaleError(f"{source}: largest extent {largest:.4g} m read as metres; {hint} (or {how.format('m')} to "
                           "use it as it is)")  # fmt: skip


def _check_size(name: str, extents_m: np.ndarray) -> None:
    largest = float(extents_m.max())
    if largest > _LARGE_EXTENT_M:
        warnings.warn(
            f"{name}: largest extent is {largest:.3g} m after scaling, too large for a hand. "
            "If the file is in millimetres or centimetres, give its units (--units mm on the command line, "
            "units='mm' in Python).",
            ObjectScaleWarning,
            stacklevel=3,
        )
    elif largest < _SMALL_EXTENT_M:
        warnings.warn(
            f"{name}: largest extent is {largest * 1000:.3g} mm after scaling, tiny for a hand. "
            "Check the units (a file in metres needs units='m'; or pass a scale factor).",
            ObjectScaleWarning,
            stacklevel=3,
        )


def make_object_mesh(
    mesh: trimesh.Trimesh,
    name: str,
    *,
    scale: float = 1.0,
    num_points: int = 2048,
    seed: int = 0,
    source_path: str | None = None,
    max_faces: int = MAX_FACES,
) -> ObjectMesh:
    """Clean, repair, scale, centre and sample a mesh given in file units.

    Args:
        mesh: Mesh in the file frame and units (not modified).
        name: Object name for the result and messages.
        scale: Units factor to metres.
        num_points: Number of surface samples.
        seed: Sampling seed.
        source_path: Recorded in the result.
        max_faces: Meshes with more faces are decimated to this many (with an ``ObjectRepairWarning``).

    Returns:
        The ``ObjectMesh``.

    Raises:
        ObjectLoadError: If nothing usable is left after cleaning, or the repair fails.
    """
    label = source_path or name
    raw_vertices = np.asarray(mesh.vertices, dtype=np.float64)
    non_finite = ~np.isfinite(raw_vertices).all(axis=1) if len(raw_vertices) else np.zeros(0, dtype=bool)
    faces_in = np.asarray(mesh.faces, dtype=np.int64)
    bad_faces = int(non_finite[faces_in].any(axis=1).sum()) if len(faces_in) and non_finite.any() else 0
    cleaned = clean_mesh(mesh)
    if len(cleaned.faces) == 0:
        raw = np.asarray(mesh.vertices, dtype=np.float64)
        raw = raw[np.all(np.isfinite(raw), axis=1)]
        size = float(np.ptp(raw, axis=0).max()) if len(raw) else 0.0
        if 0.0 < size < 100 * _MERGE_TOL:
            raise ObjectLoadError(
                f"{label}: the mesh is only {size:.3g} file units across, below the vertex-merge tolerance "
                f"({_MERGE_TOL:g}), so every triangle collapses. Re-export it in larger units (e.g. millimetres) "
                "and pass units='mm'."
            )
        raise ObjectLoadError(
            f"{label}: no valid faces after removing non-finite and degenerate triangles. Check the file's vertex data."
        )
    num_faces_in = len(cleaned.faces)
    scaled = np.asarray(cleaned.vertices, dtype=np.float64) * scale
    extents = np.ptp(scaled, axis=0)
    if not (np.isfinite(scaled).all() and np.isfinite(extents).all()):
        raise ObjectLoadError(f"{label}: the coordinates overflow to infinity (after scaling by {scale:g}).")
    _check_size(label, extents)
    try:  # third-party geometry code (trimesh, qhull, manifold3d) raises many error types on hostile input
        cleaned, decimation = decimate_mesh(trimesh.Trimesh(scaled, cleaned.faces, process=False), max_faces)
        result = repair_mesh(cleaned, name=label)
    except Exception as err:
        raise ObjectLoadError(
            f"{label}: could not repair the mesh ({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"
            "). Check it, or close it in Blender/MeshLab."
        ) from err
    changes = [s for s in result.steps if s != "convex hull"]  # the convex-hull fallback warns by itself
    if non_finite.any():
        changes.insert(0, f"dropped {int(non_finite.sum())} vertices with NaN or infinite coordinates and the "
                          f"{bad_faces} faces that use them")  # fmt: skip
    if decimation is not None:
        changes.insert(0, f"decimated {num_faces_in} to {len(cleaned.faces)} faces ({decimation})")
    if changes:
        warnings.warn(
            f"{label}: the loaded geometry differs from the file: {'; '.join(changes)}.",
            ObjectRepairWarning,
            stacklevel=2,
        )
    vertices = np.array(result.mesh.vertices, dtype=np.float64)  # plain ndarray, not TrackedArray
    faces = np.array(result.mesh.faces, dtype=np.int64)
    centre = 0.5 * (vertices.min(axis=0) + vertices.max(axis=0))  # bounding-box centre, metres
    vertices = vertices - centre
    T_file_obj = np.eye(4)
    T_file_obj[:3, 3] = centre
    try:
        samples = sample_surface_points(vertices, faces, num_points, seed=seed)
    except ValueError as err:
        raise ObjectLoadError(f"{label}: cannot sample the surface ({err}).") from err
    points = samples.points.astype(np.float32)
    normals = samples.normals.astype(np.float32)
    for arr in (vertices, faces, points, normals, T_file_obj):
        arr.setflags(write=False)  # the load cache shares these arrays
    return ObjectMesh(
        name=name,
        vertices=vertices,
        faces=faces,
        points=points,
        normals=normals,
        T_file_obj=T_file_obj,
        scale=float(scale),
        source_path=source_path,
        watertight=result.watertight,
        repaired=result.repaired or decimation is not None,
    )


@functools.lru_cache(maxsize=32)
def _load_cached(
    path: str, mtime_ns: int, scale: float, num_points: int, seed: int
) -> tuple[ObjectMesh, tuple[tuple[str, type[Warning]], ...]]:
    """Load once per key; also return the warnings raised, so cache hits can repeat them."""
    del mtime_ns  # part of the cache key only
    p = Path(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        obj = make_object_mesh(
            _read_mesh(p), name=p.stem, scale=scale, num_points=num_points, seed=seed, source_path=path
        )
    return obj, tuple((str(w.message), w.category) for w in caught)


def load_object(
    path_or_name: str | Path,
    units: Literal["m", "cm", "mm"] | float = "m",
    num_points: int = 2048,
    seed: int = 0,
) -> ObjectMesh:
    """Load a mesh file or bundled object as a centred, metric, watertight ``ObjectMesh``.

    Reads ``.obj .ply .stl .off .glb`` through trimesh (scenes are concatenated), merges vertices
    split at texture seams, drops non-finite/degenerate/duplicate faces, repairs holes and
    overlapping parts (see ``c2g_core.geometry.repair``), scales to metres, centres at the
    bounding-box centre and samples ``num_points`` surface points with outward normals.
    Warns (``ObjectScaleWarning``) when the largest extent is over 1 m or under 1 cm.

    Args:
        path_or_name: Path to a mesh file, or a bundled object name (``"mug"`` or ``"mug.obj"``;
            see ``list_bundled_objects``).
        units: Units of the file (``"m"``, ``"cm"``, ``"mm"``) or a factor to metres.
        num_points: Number of area-weighted surface samples.
        seed: Sampling seed; the same seed gives the same samples.

    Returns:
        The loaded object (results are cached per file, modification time and arguments).

    Raises:
        ObjectLoadError: If the file is missing, unreadable, empty or has no valid faces.
    """
    path = resolve_object_path(path_or_name)
    scale = _units_scale(units)
    try:
        mtime_ns = path.stat().st_mtime_ns
    except OSError as err:
        raise ObjectLoadError(f"{path}: cannot access the file ({err}).") from err
    obj, caught = _load_cached(str(path), mtime_ns, scale, int(num_points), int(seed))
    for message, category in caught:
        warnings.warn(message, category, stacklevel=2)
    return obj
