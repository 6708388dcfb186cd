"""A batch that makes the loss NaN is skipped with a logged reason, the BN statistics are restored, and no checkpoint
on disk ever holds a NaN. (A NaN loss term injected into the model is covered by
tests/core/train/test_trainer.py::test_non_finite_steps_are_skipped_and_logged; a diverging refinement is reset and
flagged in tests/core/refine/test_partial.py::test_none_mode_and_nan_safety.)"""

from __future__ import annotations

import csv
import dataclasses
import logging

import numpy as np
import torch
from torch.utils.data import Dataset

from c2g_core import checkpoint as ckpt
from c2g_core.structs import GraspSample
from c2g_core.train.presets import CONTACT_PRESETS
from c2g_core.train.run import train
from c2g_core.train.synthetic import SyntheticGraspDataset
from tests.core.shared_hand import cached_default_hand


class PoisonedPoints(Dataset):
    """Wraps a dataset; the samples in ``bad`` get NaN (or inf) in some of their object points."""

    def __init__(self, base: Dataset, bad: set[int], value: float = float("nan")) -> None:
        self.base, self.bad, self.value = base, bad, value

    def __len__(self) -> int:
        return len(self.base)  # type: ignore[arg-type]

    def __getitem__(self, i: int) -> GraspSample:
        s = self.base[i]
        if i not in self.bad:
            return s
        points = np.array(s.points, copy=True)
        points[::7] = self.value  # every 7th point, so a random subsample always keeps some
        return s._replace(points=points)


def _finite(path) -> bool:
    c = ckpt.load_checkpoint(path)
    tensors = list(c.model_state.values())
    if c.optimizer_state is not None:
        tensors += [t for st in c.optimizer_state["state"].values() for t in st.values()]
    return all(bool(torch.isfinite(t).all()) for t in tensors if t.is_floating_point())


def test_nan_points_skip_the_step_and_never_reach_a_checkpoint(tmp_path, caplog) -> None:
    hand = cached_default_hand()
    clean = SyntheticGraspDataset(hand, 8, 192, ("mug", "duck"), 0)
    val = SyntheticGraspDataset(hand, 4, 192, ("mug",), 1)
    cfg = CONTACT_PRESETS["smoke"][1]
    cfg = dataclasses.replace(
        cfg,
        out=tmp_path / "run",
        trainer=dataclasses.replace(
            cfg.trainer, batch_size=2, epochs=10, max_steps=8, checkpoint_every=2, keep_checkpoints=100, val_every=100
        ),
    )
    for value in (float("nan"), float("inf")):
        out = tmp_path / f"run_{value}"
        with caplog.at_level(logging.WARNING, logger="c2g_core.train.trainer"):
            res = train(dataclasses.replace(cfg, out=out), PoisonedPoints(clean, {3}, value), val)
        rows = list(csv.DictReader((out / "train_log.csv").open()))
        skipped = [r for r in rows if r["skipped"]]
        # sample 3 is in one batch per epoch of 4 batches: 2 of the 8 steps see it
        assert res.step == 8 and res.skipped_steps == len(skipped) == 2, [r["skipped"] for r in rows]
        assert all("non-finite" in r["skipped"] for r in skipped)
        logged = [r.getMessage() for r in caplog.records if "skipped" in r.getMessage()]
        assert len(logged) >= 2 and all("non-finite" in m for m in logged)
        caplog.clear()
        written = sorted(out.rglob("*.safetensors"))
        assert len(written) >= 5  # step 2, 4, 6, 8 and the model
        assert all(_finite(p) for p in written), "a checkpoint holds NaN/inf"
        model = ckpt.load_model(out / "model.safetensors")
        bn = [b for name, b in model.named_buffers() if "running" in name]
        assert bn and all(bool(torch.isfinite(b).all()) for b in bn), "BatchNorm statistics were poisoned"
