"""The shipped weights in assets/checkpoints: they load without any network access and run the whole pipeline."""

from __future__ import annotations

import socket

import numpy as np
import pytest

from c2g_core.geometry import load_object
from c2g_core.pipeline import CHECKPOINT_FILES, DEFAULT_CHECKPOINT_DIR, GraspEngine


@pytest.fixture(scope="module")
def engine():
    def refuse(*args, **kwargs):
        raise AssertionError("the shipped weights must load without network access")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(socket, "socket", refuse)
        mp.setattr(socket, "create_connection", refuse)
        return GraspEngine.from_pretrained()


def test_all_three_files_ship_within_the_size_budget() -> None:
    sizes = {k: (DEFAULT_CHECKPOINT_DIR / f).stat().st_size for k, f in CHECKPOINT_FILES.items()}
    assert set(sizes) == {"contact", "grasp", "param2mesh"}
    assert sum(p.stat().st_size for p in DEFAULT_CHECKPOINT_DIR.iterdir()) < 60 * 2**20


def test_shipped_pipeline_runs_on_the_mug(engine) -> None:
    assert engine.param2mesh is not None
    obj = load_object("mug")
    paper = engine.synthesize(obj, k=2, seed=0, mode="pap", steps=2, candidates=1)  # the networks' own hands
    assert ((paper.contact >= 0) & (paper.contact <= 1)).all() and paper.contact.max() > 0.5  # a real contact region
    res = engine.synthesize(obj, k=2, seed=0, mode="pap", steps=2)  # the default: ranked candidates
    for r in (paper, res):
        assert r.hand_verts.shape == (2, engine.hand.num_verts, 3) and np.isfinite(r.hand_verts).all()
        # the hands are near the object: the closest hand vertex of each is within 2 cm of the surface samples
        d = np.linalg.norm(r.hand_verts[:, :, None] - obj.points[None, None, ::8], axis=-1).min(axis=(1, 2))
        assert (d < 0.02).all(), d
    p2m = engine.predict_param2mesh(obj, 2, seed=0)
    assert np.isfinite(p2m.vertices).all()
