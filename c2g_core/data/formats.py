"""Shared pieces of the dataset readers: errors, atomic cache writes, rigid fits and pose conversions (numpy).

MANO-form parameters: a hand posed with global axis-angle ``R`` and translation ``T`` has vertices
``R (v0 - J0) + J0 + T``, where ``v0`` is the hand posed with zero global rotation and zero translation and ``J0``
its root joint (MANO rotates about the wrist joint). So a rigid map ``x -> R_x x + t_x`` applied to such a hand gives
the MANO form ``(R_x R, R_x (J0 + T) + t_x - J0)`` — see :func:`compose_rigid_with_hand`.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
from jaxtyping import Float

from c2g_core.atomic import atomic_open
from c2g_core.errors import UserInputError


class DatasetFormatError(UserInputError):
    """A dataset file is malformed, partial or inconsistent; the message names the file."""


class DatasetNotFoundError(UserInputError, FileNotFoundError):
    """A dataset folder or split does not exist or holds no data; the message names the path."""


class HandFitError(DatasetFormatError):
    """The MANO refit of a dataset's hand vertices left a large residual (wrong model or convention)."""


def atomic_save_npz(path: str | Path, **arrays: np.ndarray) -> Path:
    """Write a pickle-free, uncompressed ``.npz`` atomically (temporary file in the same folder, then rename)."""
    path = Path(path)
    with atomic_open(path) as f:
        np.savez(f, **{k: np.asarray(v) for k, v in arrays.items()})
    return path


def atomic_save_npy(path: str | Path, array: np.ndarray) -> Path:
    """Write one array as ``.npy`` atomically (readable with ``mmap_mode``; never pickled)."""
    path = Path(path)
    with atomic_open(path) as f:
        np.save(f, np.asarray(array), allow_pickle=False)
    return path


class RigidFit(NamedTuple):
    """Least-squares rigid map ``target ≈ source @ R.T + t`` (no scale)."""

    R: Float[np.ndarray, "3 3"]
    t: Float[np.ndarray, "3"]
    residual: float
    """Mean Euclidean distance between the mapped source and the target, in the points' units."""


def fit_rigid(source: Float[np.ndarray, "n 3"], target: Float[np.ndarray, "n 3"]) -> RigidFit:
    """Kabsch/Procrustes fit of a proper rotation and a translation mapping ``source`` onto ``target``.

    Args:
        source: Points to move, e.g. a hand posed with zero global rotation.
        target: Corresponding points (same order).

    Returns:
        The rotation (det +1), translation and mean residual.
    """
    src = np.asarray(source, dtype=np.float64)
    dst = np.asarray(target, dtype=np.float64)
    c_src, c_dst = src.mean(0), dst.mean(0)
    h = (src - c_src).T @ (dst - c_dst)  # (3, 3) cross-covariance
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    rot = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    t = c_dst - rot @ c_src
    residual = float(np.linalg.norm(src @ rot.T + t - dst, axis=1).mean())
    return RigidFit(R=rot, t=t, residual=residual)


def polar_rotation(m: Float[np.ndarray, "3 3"]) -> Float[np.ndarray, "3 3"]:
    """The rotation factor of ``m = R S`` (``S`` symmetric positive), i.e. the closest rotation to ``m``."""
    u, _, vt = np.linalg.svd(np.asarray(m, dtype=np.float64))
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    return u @ np.diag([1.0, 1.0, d]) @ vt


def quaternion_wxyz_to_matrix(q: Float[np.ndarray, "4"]) -> Float[np.ndarray, "3 3"]:
    """Rotation matrix of a scalar-first quaternion (normalised first), transforms3d's ``quat2mat``."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def rotation_to_axis_angle(rot: Float[np.ndarray, "3 3"]) -> Float[np.ndarray, "3"]:
    """Axis-angle of a rotation matrix (numpy front end of ``c2g_core.geometry.rotations``)."""
    import torch  # noqa: PLC0415

    from c2g_core.geometry.rotations import matrix_to_axis_angle  # noqa: PLC0415

    return matrix_to_axis_angle(torch.as_tensor(np.asarray(rot, dtype=np.float64))).numpy()


def compose_rigid_with_hand(
    R_x: Float[np.ndarray, "3 3"],
    t_x: Float[np.ndarray, "3"],
    R_hand: Float[np.ndarray, "3 3"],
    transl: Float[np.ndarray, "3"],
    root: Float[np.ndarray, "3"],
) -> tuple[Float[np.ndarray, "3 3"], Float[np.ndarray, "3"]]:
    """MANO-form ``(R, T)`` of the hand ``(R_hand, transl)`` after the rigid map ``x -> R_x x + t_x``.

    Args:
        R_x: Rotation of the map.
        t_x: Translation of the map.
        R_hand: The hand's global rotation (about its root joint).
        transl: The hand's translation.
        root: Root joint ``J0`` of the hand posed with zero global rotation and translation.

    Returns:
        The global rotation and translation of the mapped hand.
    """
    root = np.asarray(root, dtype=np.float64)
    return R_x @ R_hand, R_x @ (root + transl) + t_x - root
