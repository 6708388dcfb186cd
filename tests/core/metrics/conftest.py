"""Shared hand-made cases for the metric tests: spheres, boxes and a default hand against the mug."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from c2g_core.geometry import ObjectMesh, load_object
from c2g_core.hand import HandModel, default_hand


def sphere(radius: float = 0.03, centre: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """An outward-wound icosphere as ``(vertices, faces)``, metres."""
    m = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    return np.asarray(m.vertices) + np.asarray(centre), np.asarray(m.faces, dtype=np.int64)


def box(extents: tuple[float, float, float], centre: tuple[float, float, float], max_edge: float | None = None):
    """An outward-wound box as ``(vertices, faces)``, optionally subdivided to edges <= ``max_edge``."""
    m = trimesh.creation.box(extents=extents)
    v, f = np.asarray(m.vertices), np.asarray(m.faces, dtype=np.int64)
    if max_edge is not None:
        v, f = trimesh.remesh.subdivide_to_size(v, f, max_edge=max_edge)
    return np.asarray(v) + np.asarray(centre), np.asarray(f, dtype=np.int64)


@pytest.fixture(scope="session")
def hand() -> HandModel:
    return default_hand()


@pytest.fixture(scope="session")
def mug() -> ObjectMesh:
    return load_object("mug")


@pytest.fixture(scope="session")
def mug_hands(hand: HandModel, mug: ObjectMesh) -> np.ndarray:
    """See ``posed_mug_hands``."""
    return posed_mug_hands(hand, mug)


def posed_mug_hands(hand: HandModel, mug: ObjectMesh) -> np.ndarray:
    """Mildly flexed default hands, palm facing +x, pushed 0–30 mm into the mug's −x side: (4, 1610, 3)."""
    pushes = np.array([-0.003, 0.004, 0.012, 0.03])
    k = len(pushes)
    go = torch.tensor([[0.0, 0.0, np.pi / 2]] * k)
    pose = 0.2 * torch.ones(k, 45) * torch.tensor([0.0, 0.0, 1.0]).repeat(15)  # mild flexion
    v = hand(go, pose).vertices.detach().numpy().astype(np.float64)
    out = []
    for i in range(k):
        x = v[i] - v[i].mean(axis=0)
        x[:, 0] += mug.vertices[:, 0].min() - x[:, 0].max() + pushes[i]
        out.append(x)
    return np.stack(out)
