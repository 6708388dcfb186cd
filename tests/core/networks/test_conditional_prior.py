"""The learned conditional prior p(z | object): fitted to posterior codes, sampled per object, saved and loaded."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch
from safetensors.torch import save_file

from c2g_core.networks.conditional_prior import (
    CONDITIONAL_PRIOR_FILE,
    ConditionalPrior,
    ConditionalPriorConfig,
    FitConfig,
    fit_conditional_prior,
    load_conditional_prior,
    save_conditional_prior,
)
from c2g_core.networks.latent_prior import MissingPriorFileError, sample_codes


def _two_kinds_of_object(num_objects: int = 40, maps: int = 12, d: int = 4, f: int = 6):
    """Objects of two kinds (their features point two ways); the codes of a kind's maps sit at one of two places
    that depend on the kind, so p(z | object) is bimodal and differs between kinds."""
    rng = np.random.default_rng(0)
    kind = np.arange(num_objects) % 2
    axes = np.eye(f)[:2]
    feature = axes[kind] + 0.05 * rng.standard_normal((num_objects, f))
    centres = np.array([[[3, 0, 0, 0], [-3, 0, 0, 0]], [[0, 3, 0, 0], [0, -3, 0, 0]]], dtype=np.float64)
    index = np.repeat(np.arange(num_objects), maps)
    mode = rng.integers(0, 2, len(index))
    mu = centres[kind[index], mode] + 0.1 * rng.standard_normal((len(index), d))
    std = np.full_like(mu, 0.2)
    return mu.astype(np.float32), std.astype(np.float32), index, feature.astype(np.float32), centres


def test_the_fitted_prior_puts_each_kind_of_object_at_its_own_codes() -> None:
    mu, std, index, feature, centres = _two_kinds_of_object()
    config = ConditionalPriorConfig(feature_dim=feature.shape[1], latent_dim=mu.shape[1], hidden=32, components=4)
    model, log = fit_conditional_prior(mu, std, index, feature, config, FitConfig(steps=600, val_every=100, lr=3e-3))
    # held-out objects (never fitted) are far likelier under the fitted prior than under N(0, I)
    standard = 0.5 * math.log(2 * math.pi) + 0.5 * float((mu**2).mean())
    assert log["val_nll"][-1] < standard - 1.0
    g = torch.Generator().manual_seed(0)
    for k in (0, 1):
        z = model.sample(torch.nn.functional.normalize(torch.eye(feature.shape[1])[k], dim=0), 400, g).numpy()
        nearest = np.linalg.norm(z[:, None] - centres[k][None], axis=-1).min(1)
        assert np.mean(nearest < 1.0) > 0.9  # the draws land at this kind's codes
        assert np.mean(z[:, 0] > 0) == pytest.approx(0.5, abs=0.15) if k == 0 else np.mean(z[:, 1] > 0) == \
            pytest.approx(0.5, abs=0.15)  # both of its modes


def test_temperature_scales_the_spread_around_a_component() -> None:
    torch.manual_seed(0)
    model = ConditionalPrior(ConditionalPriorConfig(feature_dim=3, latent_dim=2, hidden=8, components=1,
                                                    temperature=1.0))  # fmt: skip
    f = torch.tensor([1.0, 0.0, 0.0])
    wide = model.sample(f, 4000, torch.Generator().manual_seed(1))
    model.config = dataclasses.replace(model.config, temperature=0.5)
    narrow = model.sample(f, 4000, torch.Generator().manual_seed(1))
    np.testing.assert_allclose((narrow.std(0) / wide.std(0)).numpy(), 0.5, rtol=1e-4)
    np.testing.assert_allclose(narrow.mean(0).numpy(), wide.mean(0).numpy(), atol=0.05)


def test_sample_codes_draws_learned_codes_deterministically(tmp_path) -> None:
    torch.manual_seed(0)
    model = ConditionalPrior(ConditionalPriorConfig(feature_dim=5, latent_dim=3, hidden=8, components=2))
    feature = np.arange(5, dtype=np.float32)
    a = sample_codes("learned", 6, 11, 3, None, feature, learned=model)
    np.testing.assert_array_equal(a, sample_codes("learned", 6, 11, 3, None, 7 * feature, learned=model))  # unit row
    assert a.shape == (6, 3) and a.dtype == np.float32
    assert not np.array_equal(a, sample_codes("learned", 6, 12, 3, None, feature, learned=model))
    with pytest.raises(MissingPriorFileError, match=CONDITIONAL_PRIOR_FILE):  # a user error: one line, with the fix
        sample_codes("learned", 2, 0, 3, None, feature)
    with pytest.raises(ValueError, match="feature"):
        sample_codes("learned", 2, 0, 3, None, None, learned=model)


def test_a_saved_prior_loads_with_its_config_and_other_files_are_refused(tmp_path) -> None:
    assert load_conditional_prior(tmp_path / CONDITIONAL_PRIOR_FILE) is None
    torch.manual_seed(0)
    model = ConditionalPrior(ConditionalPriorConfig(feature_dim=5, latent_dim=3, hidden=8, components=2,
                                                    temperature=0.9))  # fmt: skip
    save_conditional_prior(model, tmp_path / CONDITIONAL_PRIOR_FILE)
    got = load_conditional_prior(tmp_path / CONDITIONAL_PRIOR_FILE)
    assert got is not None and got.config == model.config
    f = torch.randn(4, 5)
    for a, b in zip(got(f), model(f)):
        torch.testing.assert_close(a, b)
    save_file({"mu": torch.ones(2, 3)}, str(tmp_path / "codes.safetensors"))
    with pytest.raises(ValueError, match="fit_conditional_prior"):
        load_conditional_prior(tmp_path / "codes.safetensors")


def test_an_engine_loads_the_prior_beside_its_weights_and_draws_for_the_object(tmp_path) -> None:
    from c2g_core.geometry import load_object
    from c2g_core.pipeline import DEFAULT_CHECKPOINT_DIR, GraspEngine

    for f in DEFAULT_CHECKPOINT_DIR.iterdir():
        if f.name != CONDITIONAL_PRIOR_FILE:
            (tmp_path / f.name).symlink_to(f.resolve())
    engine = GraspEngine.from_pretrained(tmp_path)
    with pytest.raises(ValueError, match=CONDITIONAL_PRIOR_FILE):
        engine.sample_latents(2, 0, "learned", load_object("mug"))
    torch.manual_seed(0)
    model = ConditionalPrior(ConditionalPriorConfig(feature_dim=engine.cvae.condition_encoder.global_dim,
                                                    latent_dim=engine.latent_dim, hidden=16, components=3))  # fmt: skip
    save_conditional_prior(model, tmp_path / CONDITIONAL_PRIOR_FILE)
    engine = GraspEngine.from_pretrained(tmp_path)
    mug = load_object("mug")
    z = engine.sample_latents(5, 4, "learned", mug)
    feature = torch.nn.functional.normalize(engine._prepare(mug).condition.global_feat[0].float(), dim=0)
    np.testing.assert_allclose(z, model.sample(feature, 5, torch.Generator().manual_seed(4)).numpy(), atol=1e-6)
