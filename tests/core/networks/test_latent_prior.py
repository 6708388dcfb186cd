"""The latent priors: the paper's N(0, I) and the posterior codes of training maps."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from safetensors.torch import save_file

from c2g_core.networks.latent_prior import TRAINING_CODES_FILE, TrainingCodes, load_training_codes, sample_codes


def test_the_standard_prior_is_the_seeded_normal_draw() -> None:
    z = sample_codes("standard", 5, 3, 8, None)
    np.testing.assert_array_equal(z, torch.randn(5, 8, generator=torch.Generator().manual_seed(3)).numpy())


def test_training_codes_draw_a_stored_posterior_per_code() -> None:
    mu = np.arange(12, dtype=np.float32).reshape(4, 3) * 10
    exact = TrainingCodes(mu=mu, std=np.zeros_like(mu))
    z = sample_codes("training-codes", 64, 7, 3, exact)
    assert z.shape == (64, 3)
    rows = {tuple(r) for r in z.tolist()}
    assert rows <= {tuple(r) for r in mu.tolist()} and len(rows) == 4  # every draw is one of the codes
    np.testing.assert_array_equal(z, sample_codes("training-codes", 64, 7, 3, exact))  # seeded
    noisy = TrainingCodes(mu=np.zeros((1, 3), np.float32), std=np.full((1, 3), 2.0, np.float32))
    spread = sample_codes("training-codes", 4000, 0, 3, noisy)
    np.testing.assert_allclose(spread.std(0), 2.0, rtol=0.05)  # μ_i + σ_i ε


def test_missing_codes_are_a_one_line_error_that_names_the_file() -> None:
    with pytest.raises(ValueError, match=TRAINING_CODES_FILE):
        sample_codes("training-codes", 2, 0, 3, None)


def test_codes_load_from_a_weights_folder(tmp_path) -> None:
    assert load_training_codes(tmp_path / TRAINING_CODES_FILE) is None
    save_file({"mu": torch.ones(2, 3), "std": torch.full((2, 3), 0.5)}, str(tmp_path / TRAINING_CODES_FILE))
    got = load_training_codes(tmp_path / TRAINING_CODES_FILE)
    assert got is not None and got.mu.shape == (2, 3) and float(got.std[0, 0]) == 0.5


def test_the_shipped_codes_match_the_shipped_contact_cvae() -> None:
    from c2g_core.pipeline import GraspEngine

    engine = GraspEngine.from_pretrained()
    codes = engine.training_codes
    assert codes is not None and codes.mu.shape[1] == engine.latent_dim and (codes.std > 0).all()
    z = engine.sample_latents(3, 0, "training-codes")
    assert z.shape == (3, engine.latent_dim) and not np.allclose(z, engine.sample_latents(3, 0))
